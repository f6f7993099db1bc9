"""Benchmark: the `pjm run` engines -- the in-process node graph against the ROS-free core loop.

Runs the same regulation scenario (default 5 s of sim time) on both engines, in the same run, and
reports the core engine's real-time factor and the ros engine's slowdown against it, once per
executor the ros engine can spin its graph with (:data:`pjm_sim.engines.ros.EXECUTORS`; the row is
the default one, ``events``). Not a test.

    .venv/bin/python benchmarks/bench_engines.py [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from _rows import Row, emit

from pjm_sim.engines import local_dds_environment, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig


def rows(*, duration: float = 5.0) -> list[Row]:
    """Run both engines on the same scenario."""
    local_dds_environment()
    from pjm_sim.engines.ros import EXECUTORS, run_ros

    base = RunConfig()
    config = RunConfig(base.sim, base.controller, base.scenario.replace(duration=duration), base.recorder)
    meta = metadata_for(config, engine='bench', init='paper')
    with tempfile.TemporaryDirectory() as tmp:
        core = run_core(config, Path(tmp) / 'core', metadata=meta)
        ros = {kind: run_ros(config, Path(tmp) / kind, metadata=meta, executor_kind=kind) for kind in EXECUTORS}
    core_us = core.wall_time_s / core.steps * 1e6
    ros_us = {kind: r.wall_time_s / r.steps * 1e6 for kind, r in ros.items()}
    others = ', '.join(f'{kind} executor {us:.0f} us ({us / core_us:.1f}x)' for kind, us in ros_us.items()
                       if kind != 'events')
    return [Row('ros engine (EventsExecutor), wall time per step', ros_us['events'], 'us', 'core engine', core_us,
                3.0, note=f'core real-time factor {core.sim_time_s / core.wall_time_s:.1f}, '
                          f"ros {ros['events'].sim_time_s / ros['events'].wall_time_s:.1f}; {others}")]


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=5.0, help='sim time per engine [s]')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    emit(rows(duration=args.duration), as_json=args.json)


if __name__ == '__main__':
    main()
