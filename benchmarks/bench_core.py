"""Benchmark: the core engine's real-time factor and the share of its wall time spent in physics.

Row 3 of issue 13. Runs ``run_core`` (regulation, default Ts, bag recorded as ``pjm run`` does)
with every ``pybullet.stepSimulation`` call timed (the plant's ``pb`` module is wrapped for the
run; the wrapper costs two ``perf_counter`` calls per physics step). Physics share = time inside
``stepSimulation`` / wall time of the loop; the rest is the plant wrapper (state reads,
kinematics, Jacobian), the controller, the reference and the recording. ``--profile N`` prints
the N most expensive functions of a second, cProfiled run (cumulative time). Not a test.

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

import pjm_sim.plant as plant
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig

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


def timed_run(*, duration: float) -> dict[str, float]:
    """One core-engine run with stepSimulation timed: wall time, physics time, steps."""
    config = _config(duration)
    meta = metadata_for(config, engine='core', init='paper')
    timed = TimedPybullet(plant.pb)
    original, plant.pb = plant.pb, timed
    try:
        with tempfile.TemporaryDirectory() as tmp:
            result = run_core(config, Path(tmp) / 'bag', metadata=meta)
    finally:
        plant.pb = original
    return {'wall_s': result.wall_time_s, 'sim_s': result.sim_time_s, 'steps': result.steps,
            'physics_s': timed.seconds, 'physics_calls': timed.calls}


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
    """Row 3: physics share of the core engine's wall time (budget >= 75%)."""
    timed_run(duration=1.0)  # warm-up: imports, typestore, URDF cache
    r = timed_run(duration=duration)
    rtf = r['sim_s'] / r['wall_s']
    per_step = r['wall_s'] / r['steps'] * 1e6
    physics = r['physics_s'] / r['steps'] * 1e6
    return [Row('core engine, physics time (stepSimulation)', r['physics_s'], 's', 'wall time of the loop',
                r['wall_s'], 0.75, higher_is_better=True,
                note=f"real-time factor {rtf:.1f} at Ts = {RunConfig().sim.sample_time:g} s; "
                     f"{per_step:.0f} us per step of which {physics:.0f} us physics "
                     f"({r['physics_calls'] / r['steps']:.0f} substeps), {r['steps']} steps")]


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
