"""What null-space excitation buys and costs: the README table of issue 11, re-runnable.

``python -m pjm_sim.excitation_table [--duration S] [--out DIR]`` runs every row with the core
engine twice, ``excitation: none`` and ``nullspace`` (its defaults), from the bags alone, and prints
the Markdown table: ||epsilon|| final and min, when it first fell below 0.16, the task errors, and
the RMS error over the time the excitation acted, for both runs over that same window.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pjm_control.param_spec import read_ros_yaml
from pjm_sim.analysis import RunData, analyse
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig

__all__ = ['ROWS', 'Row', 'main', 'markdown_table', 'run_row']

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@dataclass(frozen=True)
class Row:
    """One row of the table: a scenario, optionally on the robot of a parameter file.

    Attributes:
        label: As printed.
        scenario: The scenario.
        params: A parameter file (relative to config/), or '' for the youBot defaults.
    """

    label: str
    scenario: str
    params: str = ''


ROWS = (Row('regulation', 'regulation'), Row('disturbance', 'disturbance'), Row('circle', 'circle'),
        Row('identify', 'identify'), Row('KUKA iiwa, regulation', 'regulation', 'robots/kuka_iiwa.yaml'),
        Row('KUKA iiwa, identify', 'identify', 'robots/kuka_iiwa.yaml'))
"""The README's rows."""


def _config(row: Row, excitation: str, duration: float | None) -> RunConfig:
    sections = read_ros_yaml(CONFIG / row.params) if row.params else {}
    ctrl = {**sections.get('pjm_controller', {}), 'excitation': excitation}
    config = RunConfig.from_sections({**sections, 'pjm_controller': ctrl}, scenario=row.scenario)
    if duration is not None:
        config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=duration),
                           config.recorder)
    return config


def run_row(row: Row, *, out: Path, duration: float | None = None) -> dict[str, tuple[RunData, dict[str, Any]]]:
    """Run ``row`` with excitation off and on into ``out``; excitation -> (data, report)."""
    result = {}
    for excitation in ('none', 'nullspace'):
        config = _config(row, excitation, duration)
        bag = out / f'{row.label.replace(" ", "_").replace(",", "")}-{excitation}'
        run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'))
        result[excitation] = analyse(bag)
    return result


def _window_rms(data: RunData, window: list[float] | None) -> str:
    if window is None:
        return '-'
    inside = (data.t >= window[0]) & (data.t <= window[1])
    rms = np.sqrt(np.mean(data.error[inside] ** 2, axis=0))
    return ' / '.join(f'{1e3 * v:.2f}' for v in rms)


def _settling(report: dict[str, Any]) -> str:
    return ' / '.join('never' if v is None else f'{v:.2f}' for v in report['settling_time_s'].values())


def _row_lines(row: Row, runs: dict[str, tuple[RunData, dict[str, Any]]]) -> list[str]:
    window = runs['nullspace'][1]['excitation_window_s']
    lines = []
    for excitation, (data, rep) in runs.items():
        below = rep['estimation_error_first_below_0_16_s']
        lines.append(
            f"| {row.label} | {excitation} | {rep['estimation_error_final']:.3f} | {rep['estimation_error_min']:.3f} | "
            f"{'never' if below is None else f'{below:.2f}'} | {_settling(rep)} | "
            f"{1e3 * max(rep['final_abs_error_m'].values()):.3g} | {_window_rms(data, window)} | "
            f"{rep['prediction_residual_rms_m_s']:.4f} |")
    return lines


def markdown_table(results: Sequence[tuple[Row, dict[str, tuple[RunData, dict[str, Any]]]]]) -> str:
    """The README table of ``results`` (rows with their two runs)."""
    lines = ['| run | excitation | ‖ε‖ final | ‖ε‖ min | first ‖ε‖ < 0.16 [s] | settling x / y / z [s] | '
             'final max abs error [mm] | RMS error x / y / z while exciting [mm] | residual RMS [m/s] |',
             '|---|---|---|---|---|---|---|---|---|']
    for row, runs in results:
        lines += _row_lines(row, runs)
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run every row and print the table."""
    parser = argparse.ArgumentParser(prog='python -m pjm_sim.excitation_table', description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, help='sim time of every run, s (default: each scenario\'s)')
    parser.add_argument('--out', type=Path, help='keep the bags in this new folder (default: a temporary one)')
    parser.add_argument('--rows', nargs='*', help='labels of the rows to run (default: all)')
    args = parser.parse_args(argv)
    rows = [r for r in ROWS if not args.rows or r.label in args.rows]
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        results = [(row, run_row(row, out=out, duration=args.duration)) for row in rows]
        print(markdown_table(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
