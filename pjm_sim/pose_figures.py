"""Figures and report.md lines of a task-pose run (empty for a position run).

* ``orientation_errors_<scenario>_<init>.png`` -- e_o = Log(R R_goal^T) per world axis, in degrees, with the
  +-``orientation_tolerance_rad`` band and the settling instants (the orientation analogue of Figs. 5-7 b);
* ``pose_estimation_<scenario>_<init>.png`` -- ||epsilon(k)|| of the 6 x n estimate and of its position and
  orientation blocks (the analogue of Fig. 1 for six rows).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

from pjm_sim.figures import FigureStatus
from pjm_sim.pose_metrics import orientation_errors, pose_estimation_errors
from pjm_sim.run_data import RunData

__all__ = ['markdown_lines', 'orientation_errors_figure', 'pose_estimation_figure', 'write_pose_figures']


def orientation_errors_figure(data: RunData, report: Mapping[str, Any]) -> plt.Figure | str:
    """e_o per axis (deg) with the tolerance band and the settling instants, or why it cannot be drawn."""
    if data.pose is None:
        return 'not a task-pose run'
    e = orientation_errors(data.pose)
    if e is None:
        return 'the bag has neither /pjm/orientation_error nor /pjm/reference_pose'
    tol = math.degrees(report['orientation_tolerance_rad'])
    settle = report['orientation_settling_time_s']
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, (ax, axis) in enumerate(zip(axs, 'xyz')):
        ax.plot(data.t, [math.degrees(v) for v in e[:, i]], label=f'e_o {axis}')
        ax.axhspan(-tol, tol, color='tab:green', alpha=0.15, label=f'+-{tol:g} deg tolerance')
        if settle[axis] is not None:
            ax.axvline(settle[axis], color='tab:red', linestyle=':', label=f'settled at {settle[axis]:.2f} s')
        ax.set_ylabel(f'{axis} [deg]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[0].set_title(f"orientation error e_o = Log(R R_goal^T) ({report['scenario']}, {report['init']})")
    axs[-1].set_xlabel('time [s]')
    return fig


def pose_estimation_figure(data: RunData, report: Mapping[str, Any]) -> plt.Figure | str:
    """||epsilon|| of the 6 x n estimate and per block, or why it cannot be drawn."""
    eps = pose_estimation_errors(data.pose) if data.pose is not None else None
    if eps is None:
        return 'the bag lacks the 6 x n /pjm/jacobian or /pjm/true_jacobian'
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, series in eps.items():
        ax.plot(data.t, series, label=f'||epsilon|| {name} rows' if name != 'all' else '||epsilon|| (6 x n)')
    ax.set_xlabel('time [s]')
    ax.set_ylabel('||J* - J_hat||_F')
    ax.set_title(f"estimation error of the pose Jacobian ({report['scenario']}, {report['init']})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    return fig


def write_pose_figures(data: RunData, report: Mapping[str, Any], out_dir: Path) -> dict[str, FigureStatus]:
    """Write the task-pose figures into ``out_dir``; ``{}`` for a position run."""
    if data.pose is None:
        return {}
    out_dir.mkdir(parents=True, exist_ok=True)
    tag = f"{report['scenario']}_{report['init']}"
    status: dict[str, FigureStatus] = {}
    for stem, caption, build in (
            ('orientation_errors', 'orientation error e_o per axis (task pose)', orientation_errors_figure),
            ('pose_estimation', '||epsilon|| of the 6 x n estimate and per block (task pose)', pose_estimation_figure)):
        name = f'{stem}_{tag}.png'
        result = build(data, report)
        if isinstance(result, str):
            status[name] = FigureStatus(caption, False, result)
            continue
        result.tight_layout()
        result.savefig(out_dir / name, dpi=110)
        plt.close(result)
        status[name] = FigureStatus(caption, True)
    return status


def _deg(value: float | None) -> str:
    return 'never' if value is None else f'{math.degrees(value):.3g} deg'


def markdown_lines(report: Mapping[str, Any]) -> list[str]:
    """The report.md section of a task-pose run (``[]`` without the orientation keys)."""
    if 'orientation_settling_time_s' not in report:
        return []
    settle = report['orientation_settling_time_s']
    final = report['final_abs_orientation_error_rad']
    rms = report['orientation_rms_error_rad']
    eps = report.get('pose_estimation_error_final') or {}
    rows = ['## Orientation (task pose)', '',
            f"Settling band +-{_deg(report['orientation_tolerance_rad'])}; e_o = Log(R R_goal^T), world frame.", '',
            '| axis | settling time | final abs error | RMS (report window) |', '|---|---|---|---|']
    for axis in 'xyz':
        s = settle[axis]
        rows.append(f"| {axis} | {'never' if s is None else f'{s:.3g} s'} | {_deg(final[axis])} | {_deg(rms[axis])} |")
    if eps:
        rows += ['', 'Final ||epsilon|| of the 6 x n estimate: '
                 + ', '.join(f'{k} {v:.3g}' if v is not None else f'{k} n/a' for k, v in eps.items())]
    return [*rows, '']
