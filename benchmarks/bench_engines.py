"""Benchmark: the `pjm run` engines -- ROS-free core loop against the in-process node graph.

Runs the same regulation scenario (default 5 s of sim time) on both engines and prints steps per
wall second and their ratio, measured in the same run.

    .venv/bin/python benchmarks/bench_engines.py [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from pjm_sim.engines import local_dds_environment, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig


def main() -> None:
    """Run both engines and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=5.0)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    local_dds_environment()
    from pjm_sim.engines.ros import run_ros

    base = RunConfig()
    config = RunConfig(base.sim, base.controller, base.scenario.replace(duration=args.duration), base.recorder)
    meta = metadata_for(config, engine='bench', init='paper')
    with tempfile.TemporaryDirectory() as tmp:
        core = run_core(config, Path(tmp) / 'core', metadata=meta)
        ros = run_ros(config, Path(tmp) / 'ros', metadata=meta)
    out = {'core_steps_per_s': core.steps / core.wall_time_s, 'ros_steps_per_s': ros.steps / ros.wall_time_s,
           'core_real_time_factor': core.sim_time_s / core.wall_time_s,
           'ros_real_time_factor': ros.sim_time_s / ros.wall_time_s}
    out['core_over_ros'] = out['core_steps_per_s'] / out['ros_steps_per_s']
    if args.json:
        print(json.dumps(out))
        return
    print('| engine | steps/s | real-time factor |')
    print('|---|---|---|')
    print(f"| core | {out['core_steps_per_s']:.0f} | {out['core_real_time_factor']:.1f} |")
    print(f"| ros (in-process graph) | {out['ros_steps_per_s']:.0f} | {out['ros_real_time_factor']:.1f} |")
    print(f"core / ros: {out['core_over_ros']:.1f}x")


if __name__ == '__main__':
    main()
