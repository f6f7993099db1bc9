"""Benchmark: the share of wall time spent in physics, in the core engine with its bag and in a sweep run.

Two rows, each a physics time against the wall time of the same run, with every
``pybullet.stepSimulation`` call timed (the plant's ``pb`` module is wrapped for the run; the
wrapper costs two ``perf_counter`` calls per physics step):

* core engine with the bag (``run_core`` as ``pjm run`` calls it, regulation, default Ts; the bag is
  written by the writer process, :mod:`pjm_sim.engines.bag_process`): physics / wall time of the loop
  (issue 25: >= 0.6);
* one sweep run without a bag (:func:`pjm_sim.sweep.runner.run_task`, in this process: process start
  excluded; configuration, simulator set-up, the run and its analysis from the in-memory series
  included): physics / the run's wall time (issue 25: >= 0.6).

The rest is the plant wrapper (state reads, kinematics, Jacobian), the controller, the reference,
handing the rows over, and in a sweep run the set-up and the analysis. ``--profile N`` prints the N
most expensive functions of a cProfiled core run (own time). Not a test.

    .venv/bin/python benchmarks/bench_core.py [--duration S] [--profile N] [--json]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from _rows import Row, emit

import pjm_sim.plant.simulator as plant
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig
from pjm_sim.sweep.runner import run_task
from pjm_sim.sweep.spec import expand, parse_spec

__all__ = ['TimedPybullet', 'main', 'rows']


class TimedPybullet:
    """``pybullet`` with ``stepSimulation`` timed: a stand-in for the plant's ``pb`` module.

    Attributes:
        calls: stepSimulation calls so far.
        seconds: Wall time inside them so far [s].
    """

    def __init__(self, module: ModuleType) -> None:
        self._module = module
        self.calls = 0
        self.seconds = 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._module, name)

    def stepSimulation(self, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self._module.stepSimulation(**kwargs)
        finally:
            self.seconds += time.perf_counter() - t0
            self.calls += 1


def _config(duration: float) -> RunConfig:
    base = RunConfig()
    return RunConfig(base.sim, base.controller, base.scenario.replace(duration=duration), base.recorder)


class _Timed:
    """stepSimulation timed while the block runs."""

    def __enter__(self) -> TimedPybullet:
        self.timed = TimedPybullet(plant.pb)
        self.original, plant.pb = plant.pb, self.timed
        return self.timed

    def __exit__(self, *exc: object) -> None:
        plant.pb = self.original


def timed_run(*, duration: float) -> dict[str, float]:
    """One core-engine run with its bag, stepSimulation timed: wall time, physics time, steps."""
    config = _config(duration)
    meta = metadata_for(config, engine='core', init='paper')
    with _Timed() as timed, tempfile.TemporaryDirectory() as tmp:
        result = run_core(config, Path(tmp) / 'bag', metadata=meta)
    return {'wall_s': result.wall_time_s, 'sim_s': result.sim_time_s, 'steps': result.steps,
            'physics_s': timed.seconds, 'physics_calls': timed.calls}


def timed_sweep_run(*, duration: float) -> dict[str, float]:
    """One sweep run (regulation, no bag kept) in this process, stepSimulation timed."""
    task = expand(parse_spec({'duration': duration, 'grid': {'mu': [1.0]}}))[0]
    with _Timed() as timed:
        t0 = time.perf_counter()
        row = run_task(task)
        wall = time.perf_counter() - t0
    if row['error']:
        raise SystemExit(f'the sweep run failed: {row["error"]}')
    return {'wall_s': wall, 'physics_s': timed.seconds, 'steps': row['steps']}


def profile(*, duration: float, top: int) -> str:
    """The ``top`` functions by cumulative time of one cProfiled core-engine run."""
    config = _config(duration)
    meta = metadata_for(config, engine='core', init='paper')
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        prof.enable()
        run_core(config, Path(tmp) / 'bag', metadata=meta)
        prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats('tottime').print_stats(top)
    return out.getvalue()


def rows(*, duration: float = 10.0) -> list[Row]:
    """The physics share of the core engine with its bag and of a sweep run (budgets >= 0.6)."""
    timed_run(duration=1.0)  # warm-up: imports, typestore, URDF cache
    r = timed_run(duration=duration)
    rtf = r['sim_s'] / r['wall_s']
    per_step = r['wall_s'] / r['steps'] * 1e6
    physics = r['physics_s'] / r['steps'] * 1e6
    timed_sweep_run(duration=1.0)
    w = timed_sweep_run(duration=duration)
    return [Row('core engine with bag, physics time (stepSimulation)', r['physics_s'], 's', 'wall time of the loop',
                r['wall_s'], 0.6, higher_is_better=True,
                note=f"real-time factor {rtf:.1f} at Ts = {RunConfig().sim.sample_time:g} s; "
                     f"{per_step:.0f} us per step of which {physics:.0f} us physics "
                     f"({r['physics_calls'] / r['steps']:.0f} substeps), {r['steps']} steps"),
            Row('sweep run (no bag kept), physics time', w['physics_s'], 's', "the run's wall time", w['wall_s'],
                0.6, higher_is_better=True,
                note=f"one {duration:g} s regulation run through run_task ({w['steps']} steps): set-up, run and "
                     f"analysis from the in-memory series")]


def main() -> None:
    """Print the rows (and, with ``--profile``, the profile)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='sim time of the run [s]')
    parser.add_argument('--profile', type=int, default=0, metavar='N', help='print the top N functions')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    emit(rows(duration=args.duration), as_json=args.json)
    if args.profile and not args.json:
        print(profile(duration=args.duration, top=args.profile))


if __name__ == '__main__':
    main()
