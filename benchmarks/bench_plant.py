"""Throughput of the PyBullet plant :class:`pjm_sim.plant.Simulator`.

Measures, at the configured sample time and substeps (defaults: Ts = 0.01 s, 4 substeps):

* ``step()`` calls per wall-clock second and the real-time factor (simulated seconds per wall
  second);
* the time of ``substeps`` bare ``stepSimulation`` calls on the same model and client, and the
  ratio ``step() / bare``, which shows the wrapper's overhead (command validation and clipping,
  the per-substep limit check, forward kinematics and the Jacobian);
* the time of ``reset()`` (world rebuild).

Each figure is the median over ``--repeats`` runs of ``--steps`` calls, timed with
``time.perf_counter``; the runs of ``step()`` and of the bare calls alternate, so that a load that
changes while the benchmark runs weighs on both. Run from the package root::

    .venv/bin/python benchmarks/bench_plant.py            # table
    .venv/bin/python benchmarks/bench_plant.py --json     # one JSON dict
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rows import Row, emit, median_time

from pjm_sim.plant import Simulator
from pjm_sim.run_config import SimParams

__all__ = ['main', 'rows', 'run']


def run(
    *, steps: int = 500, repeats: int = 7, sample_time: float = 0.01, substeps: int = 4
) -> dict[str, Any]:
    """Run the benchmark and return its figures.

    Args:
        steps: Calls per timed run.
        repeats: Timed runs; the median is reported.
        sample_time: ``SimParams.sample_time`` [s].
        substeps: ``SimParams.substeps``.

    Returns:
        A dict of the figures (times in microseconds).
    """
    with Simulator(SimParams(sample_time=sample_time, substeps=substeps)) as sim:
        rng = np.random.default_rng(0)
        # Every joint moving: one sine period per run (zero mean), so from q0 no joint moves more
        # than 2 * 0.2 * steps * Ts / (2 pi) (0.32 rad for 500 steps) and none reaches a limit.
        amplitude = 0.2 * np.minimum(sim.velocity_limits, 1.0)
        phase = rng.uniform(0.0, 2.0 * np.pi, sim.n_joints)
        commands = [amplitude * np.sin(2.0 * np.pi * k / steps + phase) for k in range(steps)]
        counter = iter(range(10**12))

        def do_step() -> None:
            sim.step(commands[next(counter) % steps])

        def do_step_with_jacobian() -> None:
            sim.step(commands[next(counter) % steps]).jacobian  # noqa: B018 - consumed on purpose

        cid, idx = sim.physics_client, list(sim.joint_indices)
        forces = sim.max_forces.tolist()

        def bare() -> None:
            for _ in range(substeps):
                pb.stepSimulation(physicsClientId=cid)

        def bare_run(sign: float, calls: int) -> float:
            # Bare physics on the same world and motors: every joint moving at 0.05 (rad or m)/s, the sign
            # flipped between runs so that no joint reaches a limit while the wrapper's limit logic is bypassed.
            pb.setJointMotorControlArray(body, idx, pb.VELOCITY_CONTROL, targetVelocities=[0.05 * sign] * len(idx),
                                         forces=forces, physicsClientId=cid)
            return median_time(bare, calls, 1)

        sim.reset()
        body = sim.body_id
        for _ in range(50):  # warm-up
            do_step()
        bare_run(-1.0, steps // 2)  # warm-up (half length: the runs that follow stay centred)
        # step() and its baseline in turns, one run each per repeat: a load that changes during the
        # benchmark (a shared machine) weighs on both alike. Each step() run is one period of its
        # zero-mean commands, so the joints return to where the bare runs left them.
        step_times, bare_times = [], []
        for r in range(repeats):
            step_times.append(median_time(do_step, steps, 1))
            bare_times.append(bare_run(1.0 if r % 2 == 0 else -1.0, steps))
        t_step, t_bare = statistics.median(step_times), statistics.median(bare_times)
        sim.reset()
        t_step_jac = median_time(do_step_with_jacobian, steps, repeats)
        t_reset = median_time(sim.reset, max(steps // 20, 5), repeats)
        n_joints = sim.n_joints

    return {
        'model': 'youbot (bundled)',
        'n_joints': n_joints,
        'sample_time_s': sample_time,
        'substeps': substeps,
        'steps_per_run': steps,
        'repeats': repeats,
        'step_us': t_step * 1e6,
        'steps_per_s': 1.0 / t_step,
        'real_time_factor': sample_time / t_step,
        'bare_substeps_us': t_bare * 1e6,
        'step_over_bare': t_step / t_bare,
        'step_with_jacobian_us': t_step_jac * 1e6,
        'reset_us': t_reset * 1e6,
        'python': platform.python_version(),
        'machine': platform.machine(),
    }


def rows() -> list[Row]:
    """The plant rows of ``make bench``."""
    r = run()
    jac = r['step_with_jacobian_us'] - r['step_us']
    return [Row('simulator step() (Jacobian not read)', r['step_us'], 'us',
                f"{r['substeps']} x bare stepSimulation", r['bare_substeps_us'], 1.25,
                note=f"reading SimState.jacobian adds {jac:.0f} us per step ({r['step_with_jacobian_us']:.0f} us)")]


def main(argv: list[str] | None = None) -> int:
    """Print the rows (``--json``: as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args(argv)
    emit(rows(), as_json=args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
