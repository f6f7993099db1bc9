"""Figures of a run, analogues of the paper's Figs. 1, 3, 5-7, A1 and A2 (matplotlib, Agg).

File names and titles name the run: the scenario picks the paper's figure (regulation Fig. 5,
disturbance Fig. 6, circle Fig. 7) and every name ends in ``_<scenario>_<init>``, e.g.
``fig6b_errors_disturbance_paper.png``. ``identify`` has no figure of its own in the paper: its
position, error and velocity figures are named by what they show (``position_identify_paper.png``).
Where the action is short or the result small, a figure adds zoom panels chosen from the data
(:mod:`pjm_sim.figure_panels`); doc/figures.md lists every figure. Each figure is built by a function returning the
matplotlib figure (so tests can inspect it) and saved by :func:`write_figures`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from pjm_sim.analysis import EPSILON_LIMIT, RunData, estimation_series, reference_step_times, rms_window
from pjm_sim.figure_panels import steady_panel, velocity_figure

__all__ = [
    'FIGURE_KINDS',
    'FigureStatus',
    'OWN_FIGURES',
    'errors_figure',
    'estimation_figure',
    'figure_names',
    'path_3d_figure',
    'path_xy_figure',
    'relative_error',
    'scenario_figure_number',
    'write_figures',
]

AXES = ('x', 'y', 'z')
SCENARIO_FIGURE = {'regulation': '5', 'disturbance': '6', 'circle': '7', 'identify': '5'}
OWN_FIGURES = frozenset({'identify'})
"""Scenarios without a paper figure of their own: their Fig. 5-7 analogues are named by kind only."""
FIGURE_KINDS = ('estimation', 'memberships', 'position', 'errors', 'prismatic', 'revolute', 'path_xy',
                'path_3d', 'gains', 'fren_input')
"""The figures of a run, in report order."""


@dataclass(frozen=True)
class FigureStatus:
    """What became of one figure.

    Attributes:
        caption: What the figure shows and which paper figure it stands for.
        written: The file exists.
        note: Why it is missing, or a caveat about a written figure ('' when none).
    """

    caption: str
    written: bool
    note: str = ''


def scenario_figure_number(scenario: str) -> str:
    """The paper's figure of ``scenario``: '5', '6', '7', or '5-7' for a bag of unknown scenario."""
    return SCENARIO_FIGURE.get(scenario, '5-7')


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9-]+', '-', text).strip('-') or 'unknown'


def figure_names(scenario: str, init: str) -> dict[str, str]:
    """Figure kind (:data:`FIGURE_KINDS`) -> file name for a run of ``scenario`` with ``init``."""
    n = scenario_figure_number(scenario).replace('-', 'to')
    own = {kind: kind for kind in ('position', 'errors', 'prismatic', 'revolute')} if scenario in OWN_FIGURES else {
        'position': f'fig{n}a_position', 'errors': f'fig{n}b_errors', 'prismatic': f'fig{n}c_prismatic',
        'revolute': f'fig{n}d_revolute'}
    stems = {'estimation': 'fig1_estimation', 'memberships': 'fig3_memberships', **own, 'path_xy': 'path_xy',
             'path_3d': 'fig7e_path_3d' if scenario == 'circle' else 'path_3d',
             'gains': 'figA1_gains', 'fren_input': 'figA2_fren_input'}
    suffix = f'_{_slug(scenario)}_{_slug(init)}.png'
    return {kind: stems[kind] + suffix for kind in FIGURE_KINDS}


def _analogue(scenario: str, letter: str) -> str:
    """'Fig. 5a analogue: ' for a paper scenario, 'Identify run (no paper figure): ' for one of
    :data:`OWN_FIGURES`."""
    if scenario in OWN_FIGURES:
        return f'{scenario.capitalize()} run (no paper figure): '
    return f'Fig. {scenario_figure_number(scenario)}{letter} analogue: '


def _captions(scenario: str) -> dict[str, str]:
    def fig(letter: str) -> str:
        return _analogue(scenario, letter).replace(' analogue', '')

    return {
        'estimation': 'Fig. 1: ||I - P_k||, ||epsilon|| and the relative error ||epsilon|| / ||J*|| against time',
        'memberships': 'Fig. 3: membership functions per axis',
        'position': f'{fig("a")}end-effector position and reference per axis',
        'errors': f'{fig("b")}control errors, tolerance band and settling instants; the steady state zoomed',
        'prismatic': f'{fig("c")}prismatic joint velocities',
        'revolute': f'{fig("d")}revolute joint velocities',
        'path_xy': 'End-effector path in the x-y plane, start and goal(s)',
        'path_3d': 'Fig. 7e: end-effector path in 3-D' if scenario == 'circle' else 'End-effector path in 3-D',
        'gains': 'Fig. A1: adaptive gains K_s',
        'fren_input': 'Fig. A2: FREN input s(k)',
    }


def _tag(report: Mapping[str, Any]) -> str:
    return f"{report['scenario']}, J_hat(0) {report['init']}"


def _save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _per_axis(t: np.ndarray, series: np.ndarray, labels: str, title: str, ylabel: str,
              ref: np.ndarray | None = None, ref_label: str = 'reference',
              decorate: Callable[[Axes, int], None] | None = None,
              steady: tuple[float, float] | None = None) -> plt.Figure:
    """Three rows x, y, z; with ``steady`` a second column zooms each onto that window (fig.axes[3:])."""
    fig = plt.figure(figsize=(12, 7) if steady else (8, 7))
    grid = fig.add_gridspec(3, 2 if steady else 1, width_ratios=[1.5, 1] if steady else [1])
    axs = [fig.add_subplot(grid[0, 0])]
    axs += [fig.add_subplot(grid[i, 0], sharex=axs[0]) for i in (1, 2)]
    for i, ax in enumerate(axs):
        ax.plot(t, series[:, i], label=f'{labels} {AXES[i]}')
        if ref is not None:
            ax.plot(t, ref[:, i], '--', label=f'{ref_label} {AXES[i]}')
        if decorate is not None:
            decorate(ax, i)
        ax.set_ylabel(f'{AXES[i]} [{ylabel}]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[-1].set_xlabel('time [s]')
    axs[0].set_title(title)
    if steady is not None:
        zooms = [fig.add_subplot(grid[i, 1]) for i in range(3)]
        heading = f'steady state, t in [{steady[0]:.3g}, {steady[1]:.3g}] s (the report\'s RMS window)'
        for i, ax in enumerate(zooms):
            axs[i].axvspan(*steady, color='tab:gray', alpha=0.1, zorder=0)
            steady_panel(ax, t, series[:, i], steady, axis_name=AXES[i], heading=heading if i == 0 else '')
        zooms[-1].set_xlabel('time [s]')
    return fig


def errors_figure(data: RunData, report: Mapping[str, Any]) -> plt.Figure:
    """Fig. 5-7 (b): e per axis with the +-tolerance band, the settling instants and the goal change."""
    tol = report['settling_tolerance_m']
    settle = report['settling_time_s']
    t_step = report['reference_step_time_s']

    def decorate(ax: Axes, i: int) -> None:
        ax.axhspan(-tol, tol, color='tab:green', alpha=0.15, label=f'+-{tol:g} m tolerance')
        if t_step and t_step > data.t[0]:
            ax.axvline(t_step, color='tab:gray', linestyle='--', label=f'goal moved at {t_step:g} s')
        s = settle[AXES[i]]
        if s is None:
            ax.text(0.99, 0.05, 'never settled', transform=ax.transAxes, ha='right', color='tab:red')
        else:
            ax.axvline(s, color='tab:red', linestyle=':', label=f'settled at {s:.2f} s')

    steady = rms_window(data.t, t_step) if data.t.size > 1 else None
    return _per_axis(data.t, data.error, 'e',
                     f"{_analogue(report['scenario'], 'b')}control error e = chi - chi_d ({_tag(report)})",
                     'm', decorate=decorate, steady=steady)


def _velocities(data: RunData, idx: Sequence[int], title: str, unit: str) -> plt.Figure:
    labels = [f'omega_{j + 1} ({data.joint_names[j]})' for j in idx]
    return velocity_figure(data.t, data.omega[:, list(idx)], labels, title=title, unit=unit,
                           limit=data.config.controller.omega_sat)


def _reference_pieces(data: RunData) -> list[tuple[float, np.ndarray]]:
    """The reference split at its jumps: (start time, rows) per piece."""
    starts = [int(np.searchsorted(data.t, s)) for s in reference_step_times(data)]
    bounds = sorted(set(starts)) + [len(data.t)]
    return [(float(data.t[a]), data.reference[a:b]) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _draw_path(ax: Axes, data: RunData, dims: int) -> None:
    """End-effector path, its start and end, and the reference: goals as markers, motion as a line.

    Goals are large hollow rings drawn below the start and end dots, so a path that ends on its
    goal shows both (the end inside the ring).
    """
    def cols(rows: np.ndarray) -> list[np.ndarray]:
        return [rows[..., i] for i in range(dims)]

    ax.plot(*cols(data.ee), label='end effector', zorder=3)
    ax.plot(*cols(data.ee[:1]), 'o', color='tab:green', markersize=8, markeredgecolor='k', zorder=6,
            label=f'start ({data.t[0]:g} s)')
    ax.plot(*cols(data.ee[-1:]), 's', color='tab:blue', markersize=6, markeredgecolor='white', zorder=6,
            label=f'end ({data.t[-1]:g} s)')
    pieces = _reference_pieces(data)
    goals = sum(1 for _, rows in pieces if np.ptp(rows, axis=0).max() <= 1e-9)
    k = 0
    for start, rows in pieces:
        if np.ptp(rows, axis=0).max() <= 1e-9:
            k += 1
            label = 'goal' if goals == 1 else f'goal {k} (from {start:g} s)'
            ax.plot(*cols(rows[:1]), 'o', markersize=17, fillstyle='none', markeredgewidth=2.5,
                    color=f'C{2 + k}', zorder=4, label=label)
        else:
            ax.plot(*cols(rows), '--', color='tab:orange', linewidth=2.5, alpha=0.8, label='reference', zorder=2)


def path_xy_figure(data: RunData, report: Mapping[str, Any]) -> plt.Figure:
    """The end-effector path in the x-y plane with start, end and goal markers."""
    fig, ax = plt.subplots(figsize=(6, 6))
    _draw_path(ax, data, 2)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title(f'End-effector path, x-y plane ({_tag(report)})')
    ax.axis('equal')
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def path_3d_figure(data: RunData, report: Mapping[str, Any]) -> plt.Figure:
    """The end-effector path in 3-D, equal aspect (a metre is a metre on every axis)."""
    fig = plt.figure(figsize=(7, 6))
    ax3 = fig.add_subplot(projection='3d', computed_zorder=False)  # the markers' zorder holds in 3-D too
    _draw_path(ax3, data, 3)
    points = np.vstack([data.ee, data.reference])
    lo, hi = points.min(axis=0), points.max(axis=0)
    half = max(float((hi - lo).max()) / 2.0, 1e-3) * 1.05
    for centre, set_lim in zip((lo + hi) / 2.0, (ax3.set_xlim, ax3.set_ylim, ax3.set_zlim)):
        set_lim(centre - half, centre + half)
    ax3.set_box_aspect((1.0, 1.0, 1.0))
    ax3.set_xlabel('x [m]')
    ax3.set_ylabel('y [m]')
    ax3.set_zlabel('z [m]')
    fig_no = ' (Fig. 7e)' if report['scenario'] == 'circle' else ''
    ax3.set_title(f'End-effector path, 3-D{fig_no} ({_tag(report)})')
    ax3.legend()
    return fig


def relative_error(J_true: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """||epsilon(k)||_F / ||J*(k)||_F per step from J* (K, 3, n) and ||epsilon(k)||_F (K,); NaN where J* is zero."""
    size = np.linalg.norm(J_true, axis=(1, 2))
    return np.divide(eps, size, out=np.full_like(eps, np.nan), where=size > 0.0)


def estimation_figure(data: RunData, report: Mapping[str, Any], *,
                      est: tuple[np.ndarray, np.ndarray] | None = None) -> plt.Figure:
    """Fig. 1: ||I - P_k|| and ||epsilon|| above, the relative error ||epsilon|| / ||J*|| below.

    Args:
        data: The aligned run; it must carry /pjm/jacobian and /pjm/true_jacobian.
        report: Its report dictionary (scenario and init name the figure).
        est: :func:`pjm_sim.analysis.estimation_series` of ``data``, if already computed.

    Raises:
        ValueError: ``data`` lacks one of the two Jacobians.
    """
    est = est if est is not None else estimation_series(data)
    if est is None:
        raise ValueError('the estimation figure needs /pjm/jacobian and /pjm/true_jacobian in the bag')
    t = data.t
    fig, (ax, rel_ax) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=[1.3, 1])
    ax.plot(t, est[1], label='||I - P_k||_2')
    ax.plot(t, est[0], label='||epsilon(k)||_F = ||J* - J_hat||_F')
    ax.axhline(EPSILON_LIMIT, color='k', linestyle='--', linewidth=0.8,
               label=f'paper: lim ||epsilon|| = {EPSILON_LIMIT:g} (eq. 41)')
    ax.set_ylabel('norm [-] / [m/rad]')
    ax.set_title(f'Fig. 1 analogue: estimation quality ({_tag(report)})')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if data.J_true is not None:
        rel = relative_error(data.J_true, est[0])
        final = rel[-1]
        rel_ax.plot(t, 100.0 * rel, color='tab:red',
                    label=f'||epsilon||_F / ||J*||_F (final {100.0 * final:.3g} %)' if np.isfinite(final)
                    else '||epsilon||_F / ||J*||_F')
        rel_ax.set_ylim(bottom=0.0)
        rel_ax.legend(fontsize=8)
    rel_ax.set_ylabel('relative error [%]')
    rel_ax.set_xlabel('time [s]')
    rel_ax.grid(True, alpha=0.3)
    return fig


def write_figures(data: RunData, report: Mapping[str, Any], out_dir: Path) -> dict[str, FigureStatus]:
    """Write every figure that the data allows into ``out_dir``.

    Args:
        data: The aligned run.
        report: Its report dictionary (scenario, init, tolerance and settling times are drawn).
        out_dir: Folder to write into (created).

    Returns:
        File name -> :class:`FigureStatus`, in :data:`FIGURE_KINDS` order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    names = figure_names(report['scenario'], report['init'])
    captions = _captions(report['scenario'])
    builders = _builders(data, report)
    status: dict[str, FigureStatus] = {}
    for kind in FIGURE_KINDS:
        result = builders[kind]()
        if isinstance(result, str):
            status[names[kind]] = FigureStatus(captions[kind], False, result)
            continue
        _save(result, out_dir / names[kind])
        note = '' if kind != 'memberships' or data.has_params else 'drawn with default parameters'
        status[names[kind]] = FigureStatus(captions[kind], True, note)
    return status


def _builders(data: RunData, report: Mapping[str, Any]) -> dict[str, Callable[[], plt.Figure | str]]:
    """Figure kind -> a function giving the figure, or the reason it cannot be drawn."""
    t, tag = data.t, _tag(report)
    est = estimation_series(data)

    def fig(letter: str) -> str:
        return _analogue(report['scenario'], letter)

    joints = data.omega.shape[1]
    prismatic = [j for j, kind in enumerate(data.config.controller.init_joint_types[:joints]) if kind == 'prismatic']
    revolute = [j for j in range(joints) if j not in prismatic]

    def optional(values: np.ndarray, topic: str, label: str, title: str, unit: str) -> Callable[[], plt.Figure | str]:
        if np.all(np.isnan(values)):
            return lambda: f'the bag has no {topic}'
        return lambda: _per_axis(t, values, label, f'{title} ({tag})', unit)

    return {
        'estimation': (lambda: estimation_figure(data, report, est=est)) if est is not None else
        (lambda: 'needs /pjm/jacobian and /pjm/true_jacobian in the bag'),
        'memberships': lambda: _memberships(data, tag),
        'position': lambda: _per_axis(t, data.ee, 'chi', f'{fig("a")}end-effector position ({tag})',
                                      'm', ref=data.reference, ref_label='chi_d'),
        'errors': lambda: errors_figure(data, report),
        'prismatic': (lambda: _velocities(data, prismatic, f'{fig("c")}prismatic joint velocities ({tag})', 'm/s'))
        if prismatic else (lambda: 'the robot has no prismatic joints'),
        'revolute': lambda: _velocities(data, revolute, f'{fig("d")}revolute joint velocities ({tag})', 'rad/s'),
        'path_xy': lambda: path_xy_figure(data, report),
        'path_3d': lambda: path_3d_figure(data, report),
        'gains': optional(data.gains, '/pjm/gains', 'K_s', 'Fig. A1 analogue: adaptive gains K_s', '1/s'),
        'fren_input': optional(data.fren_input, '/pjm/fren_input', 's', 'Fig. A2 analogue: FREN input s(k)', 'm'),
    }


def _memberships(data: RunData, tag: str) -> plt.Figure:
    frens = data.config.controller.frens()
    fig, axs = plt.subplots(3, 1, figsize=(8, 7))
    for i, (ax, fren) in enumerate(zip(axs, frens)):
        span = 1.5 * fren.mf.large
        s = np.linspace(-span, span, 601)
        phi = np.array([fren.mf.memberships(float(v)) for v in s])
        for j, label in enumerate(('NL', 'NS', 'ZE', 'PS', 'PL')):
            ax.plot(s, phi[:, j], label=f'{label} (beta={fren.beta[j]:g})')
        ax.set_ylabel(f'mu(s_{AXES[i]}) [-]')
        ax.set_xlabel(f's_{AXES[i]} [m]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='center right', fontsize=7)
    axs[0].set_title(f'Fig. 3 analogue: membership functions, {data.config.controller.fren_shape} ({tag})')
    return fig
