"""``pjm init-study``'s summary.md and figures: methods table, d0 map with Corollary 1 as predictors, bounds.

Every sentence carries its n; the run length of each part is stated, and a study whose runs are
too short to settle (the ``smoke`` size) says it proves nothing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle
from matplotlib.ticker import LogLocator, NullFormatter

from pjm_control.initialization import PAPER_D0, p0_condition
from pjm_control.tuning import eta_bound
from pjm_sim.sweep.spec import RunTask
from pjm_sim.sweep.study_criteria import criteria_frame, criteria_lines, merge, outcomes, p0_lines
from pjm_sim.sweep.summary import group_table, settle_max, status_counts

__all__ = ['SHORT_RUN_S', 'write_study']

SHORT_RUN_S = 8.0
"""Runs shorter than this cannot show settling of the youBot's slow axes (about 5 s at Table 1)."""
D0_KEYS = ('init_d0[4]', 'init_d0[5]')
D0_INDEX = (4, 5)
_BOUND_AT = {'eq. 24: eta': [('eq. (24): eta <=', eta_bound(1.0, 0.6, 8))],
             'A12: C2 (C1 = 0.7)': [('A12: C2 < C1 =', 0.7)],
             'A10/A14: beta scale': [('A10: Table 1 betas sit on it, x', 1.0), ('discrete A14: Ts beta_z < 2 at x',
                                                                               2.0 / 0.01 / 8.16)]}


def _p0_grid(merged: pd.DataFrame, tasks: Sequence[RunTask], lim: tuple[float, float]) \
        -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """min eig of (P_0 + P_0^T)/2 on a fine d0 grid (no runs needed: J*(q0) and J_hat(0) only)."""
    from pjm_sim.engines.common import true_jacobian
    from pjm_sim.sweep.runner import build_config

    if not tasks:
        return None
    config, _ = build_config(tasks[0])
    c = config.controller
    from pjm_control.initialization import initial_jacobian

    J0, _ = initial_jacobian(c.init_method, c.init_spec(), seed=c.init_seed, matrix=c.init_matrix_array())
    J = np.asarray(true_jacobian(config)).reshape(J0.shape)
    axis = np.linspace(lim[0], lim[1], 81)
    grid = np.empty((axis.size, axis.size))
    for i, y in enumerate(axis):
        for j, x in enumerate(axis):
            Jh = J0.copy()
            Jh[2, D0_INDEX[0]], Jh[2, D0_INDEX[1]] = x, y
            grid[i, j] = p0_condition(J, Jh, xi=c.xi).min_symmetric_eigenvalue
    del merged
    return axis, axis, grid


def _d0_figure(merged: pd.DataFrame, tasks: Sequence[RunTask], domain: tuple[float, float], path: Path) -> None:
    x, y = (merged[k].astype(float) for k in D0_KEYS)
    outs = outcomes(merged, merged['eps0'])
    ok = outs['control']
    settle = settle_max(merged)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.0), layout='constrained')
    lim = (min(x.min(), y.min()), max(x.max(), y.max()))
    pad = 0.04 * (lim[1] - lim[0] or 1.0)
    p0 = _p0_grid(merged, tasks, (lim[0] - pad, lim[1] + pad))
    ax = axes[0]
    if ok.any():
        sc = ax.scatter(x[ok], y[ok], c=settle[ok], cmap='viridis', s=40, marker='s',
                        label=f'control converged ({int(ok.sum())}; colour: settling)')
        fig.colorbar(sc, ax=ax, label='slowest-axis settling time [s]')
    ax.scatter(x[~ok], y[~ok], c='tab:red', s=30, marker='x', label=f'not converged ({int((~ok).sum())})')
    ax.set_title(f'Control convergence, {len(merged)} runs of {merged["duration_s"].max():g} s')
    ax = axes[1]
    eps = pd.to_numeric(merged['estimation_error_final'], errors='coerce')
    sc = ax.scatter(x, y, c=eps, cmap='magma_r', s=40, marker='s')
    fig.colorbar(sc, ax=ax, label='final ||epsilon|| (Frobenius)')
    ax.set_title(f'Estimation: final ||epsilon||; {int(outs["eps_abs"].sum())} of {len(merged)} <= 0.16')
    for ax in axes:
        ax.add_patch(Rectangle((domain[0], domain[0]), domain[1] - domain[0], domain[1] - domain[0], fill=False,
                               ec='k', lw=1.5, label=f'D_i box [{domain[0]:g}, {domain[1]:g}] (package choice)'))
        if p0 is not None and p0[2].min() < 0 < p0[2].max():
            ax.contourf(p0[0], p0[1], p0[2], levels=[p0[2].min() - 1.0, 0.0], colors=['0.6'], alpha=0.25)
            ax.contour(p0[0], p0[1], p0[2], levels=[0.0], colors='tab:blue', linestyles='--', linewidths=1.5)
            ax.plot([], [], c='tab:blue', ls='--', label='(A6) boundary: P_0 = J*(q0) J_hat(0)^+ positive definite')
            ax.fill([], [], c='0.6', alpha=0.25, label='P_0 NOT positive definite (shaded)')
        ax.plot(PAPER_D0[1], PAPER_D0[2], marker='*', ms=16, c='tab:orange', mec='k', ls='', label='paper eq. (9)')
        ax.set_xlim(lim[0] - pad, lim[1] + pad)
        ax.set_ylim(lim[0] - pad, lim[1] + pad)
        ax.set_aspect('equal')
        ax.set_xlabel('d0 of arm_joint_2 (init_d0[4])')
        ax.set_ylabel('d0 of arm_joint_3 (init_d0[5])')
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='outside lower center', ncol=3, fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _bounds_figure(table: pd.DataFrame, path: Path) -> list[str]:
    names = list(dict.fromkeys(table['bound']))
    fig, axes = plt.subplots(1, len(names), figsize=(4.8 * len(names), 4.6), squeeze=False, layout='constrained')
    rows = ['| bound | n | bound says up to | largest tested value that settled | smallest larger value that did not |',
            '|---|---|---|---|---|']
    for ax, name in zip(axes[0], names):
        part = table[table['bound'] == name]
        value = part['value'].astype(float)
        err = part[[f'final_abs_error_m.{a}' for a in 'xyz']].astype(float).max(axis=1).fillna(1e3).clip(1e-12, 1e3)
        ok = part['success'].fillna(False).astype(bool)
        ax.scatter(value[ok], err[ok], c='tab:blue', label=f'settled ({int(ok.sum())})')
        ax.scatter(value[~ok], err[~ok], c='tab:red', marker='x', label=f'did not settle / failed ({int((~ok).sum())})')
        for (label, at), style in zip(_BOUND_AT.get(name, []), ('--', ':')):
            ax.axvline(at, c='k', ls=style, label=f'{label} {at:.3g}')
        ax.set_xscale('log')
        ax.set_yscale('log')
        low, high = np.floor(np.log10(err.min())), np.ceil(np.log10(err.max()))
        ax.set_ylim(10 ** low, 10 ** max(high, low + 1))
        ax.yaxis.set_major_locator(LogLocator(numticks=6))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(name.split(': ', 1)[-1] + ' (tested values, log scale)')
        ax.set_ylabel('max final |e_i| [m] (1e3: failed)')
        ax.set_title(name, fontsize=10)
        ax.tick_params(axis='x', labelrotation=45, labelsize=8)
        ax.legend(fontsize=7, loc='upper center', bbox_to_anchor=(0.5, -0.3), ncol=2)
        good = value[ok]
        bad = value[~ok & (value > (good.max() if len(good) else -np.inf))]
        says = ', '.join(f'{lbl} {at:.3g}' for lbl, at in _BOUND_AT.get(name, []))
        largest = f'{good.max():.3g}' if len(good) else '-'
        smallest = f'{bad.min():.3g}' if len(bad) else '-'
        rows.append(f'| {name} | {len(part)} | {says} | {largest} | {smallest} |')
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return rows


def _length_note(table: pd.DataFrame) -> list[str]:
    runs = pd.to_numeric(table.get('duration_s'), errors='coerce')
    if not len(runs) or not (runs.max() < SHORT_RUN_S):
        return []
    return [f'These runs last {runs.max():g} s, too short for the youBot to settle (Table 1 settles in about '
            f'5 s): this size checks the machinery and proves nothing about convergence.', '']


def _counts_line(table: pd.DataFrame) -> str:
    c = status_counts(table)
    return (f"{c['runs']} runs of {pd.to_numeric(table['duration_s'], errors='coerce').max():g} s: {c['settled']} "
            f"settled on every axis, {c['unsettled']} did not, {c['refused']} refused, {c['failed']} failed.")


def write_study(out: Path, tables: Mapping[str, pd.DataFrame], *, size: str, tasks: Mapping[str, Sequence[RunTask]],
                domain: tuple[float, float], wall: float) -> None:
    """Write ``out/summary.md`` and ``out/figures/`` for the parts in ``tables``."""
    figures = out / 'figures'
    figures.mkdir(parents=True, exist_ok=True)
    lines = [f'# Initialization study ({size})', '',
             f'{sum(len(t) for t in tables.values())} runs in {", ".join(tables)}; this invocation took {wall:.0f} s '
             'of wall time (runs already in the folder are not re-run).', '']
    lines += _length_note(pd.concat(list(tables.values()))) if tables else []
    if 'methods' in tables:
        methods = tables['methods']
        lines += ['## J_hat(0) methods over goals and scenarios', '', _counts_line(methods), '',
                  group_table(methods, ['case']), '', 'Per scenario:', '', group_table(methods, ['scenario', 'case']),
                  '']
    if 'd0_map' in tables:
        merged = merge(tables['d0_map'], criteria_frame(tasks['d0_map'], domain=domain))
        _d0_figure(merged, tasks['d0_map'], domain, figures / 'd0_map.png')
        lines += ['## The d0 domain and Corollary 1 (figures/d0_map.png)', '', _counts_line(merged), '',
                  'Each criterion of Corollary 1 as the paper states it, and the P_0 condition of eq. (11) / (A6), '
                  'as a predictor: positive = the criterion holds for the run\'s J_hat(0); TP = it holds and the '
                  'run converged. Control and estimation convergence are separate outcomes.', '']
        lines += criteria_lines(merged, domain=domain)
        lines += ['P_0 = J*(q0) J_hat(0)^+ (damped, eq. 12) by control outcome:', ''] + p0_lines(merged)
    if 'bounds' in tables:
        lines += ['## The tuning bounds tested (figures/bounds.png)', '', _counts_line(tables['bounds']), '']
        lines += _bounds_figure(tables['bounds'], figures / 'bounds.png') + ['']
    (out / 'summary.md').write_text('\n'.join(lines))
    print('\n'.join(lines))
