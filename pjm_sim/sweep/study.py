"""``pjm init-study``: the paper's initialization question as three ready sweeps.

* ``methods/``: the paper's J_hat(0) against zero, seeded random and the true Jacobian at q0, over
  Latin-hypercube goals in the reachable workspace and every scenario;
* ``d0_map/``: a 2-D slice of the d0 domain (arm_joint_2 and arm_joint_3 entries), coloured by
  convergence and settling time, with the region Corollary 1's validator accepts drawn over it;
* ``bounds/``: eta across eq. (24), C2 across (A12) and beta across (A10) and the discrete (A14),
  all with ``allow_unsafe_tuning`` so the closed loop shows where it really breaks.

Each part is a resumable sweep folder; ``summary.md`` and ``figures/`` at the top hold the
headline table and maps. Sizes: see :data:`SIZES` (README, "The initialization study").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pjm_control.controller_params import ControllerParams
from pjm_control.initialization import PAPER_D0
from pjm_control.tuning import eta_bound
from pjm_sim.run_config import PAPER_SCENARIOS
from pjm_sim.sweep.driver import run_tasks
from pjm_sim.sweep.executor import dask_client
from pjm_sim.sweep.results import ResultStore
from pjm_sim.sweep.spec import RunTask, Sample, SweepSpec, expand
from pjm_sim.sweep.summary import group_table, save_figure, settle_max, write_summary

__all__ = ['SIZES', 'StudySize', 'run_study', 'study_tasks']


@dataclass(frozen=True)
class StudySize:
    """How big the study is: goals per scenario, random seeds, d0 grid side, points per bound, run lengths."""

    goals: int
    seeds: int
    d0_side: int
    bound_points: int
    duration: float | None
    map_duration: float


SIZES = {
    'full': StudySize(goals=16, seeds=5, d0_side=21, bound_points=12, duration=None, map_duration=30.0),
    'small': StudySize(goals=3, seeds=3, d0_side=20, bound_points=8, duration=None, map_duration=12.0),
    'smoke': StudySize(goals=1, seeds=1, d0_side=3, bound_points=2, duration=0.5, map_duration=0.5),
}
"""``full`` is the study as documented (d0 map 21 x 21 = 441 points); ``small`` keeps the 400-point map
on shorter runs and fewer goals; ``smoke`` only checks the machinery."""
D0_KEYS = ('init_d0[4]', 'init_d0[5]')
D0_RANGE = (-0.2, 0.2)
GOAL_AXES = (('goal_offset[0]', -0.5, 0.5), ('goal_offset[1]', -0.5, 0.5), ('goal_offset[2]', -0.15, 0.05),
             ('circle_center_offset[0]', -0.2, 0.2), ('circle_center_offset[1]', -0.2, 0.2))
ETA_VALUES = (0.05, 0.5, 1.0, 2.0, 2.69, 3.5, 5.0, 8.0, 12.0, 20.0, 30.0, 50.0)
C2_VALUES = (0.05, 0.2, 0.4, 0.6, 0.69, 0.8, 1.0, 1.4, 2.0, 3.0, 5.0, 10.0)
BETA_SCALES = (0.1, 0.5, 1.0, 1.3, 2.0, 5.0, 10.0, 20.0, 24.0, 30.0, 50.0, 100.0)


def _subset(values: Sequence[float], n: int) -> tuple[float, ...]:
    return tuple(values[int(i)] for i in np.unique(np.linspace(0, len(values) - 1, n).round()))


def _base(size: StudySize) -> dict[str, dict[str, Any]]:
    if size.duration is not None and size.duration <= 15.0:  # the goal must move before the run ends
        return {'pjm_reference': {'disturbance_time': size.duration / 2}}
    return {}


def study_tasks(size: StudySize) -> dict[str, list[RunTask]]:
    """The runs of each part of the study."""
    base = _base(size)
    cases: list[tuple[tuple[str, Any], ...]] = [
        (('label', 'paper'), ('init', 'paper')), (('label', 'zero'), ('init', 'zero')),
        (('label', 'true J(q0)'), ('init', 'true'))]
    cases += [(('label', f'random seed {s}'), ('init', 'random'), ('init_seed', s)) for s in range(1, size.seeds + 1)]
    methods = SweepSpec('init-methods', base=base, scenarios=PAPER_SCENARIOS, duration=size.duration,
                        cases=tuple(cases), sample=Sample('lhs', size.goals, 0, GOAL_AXES))
    side = tuple(float(v) for v in np.linspace(*D0_RANGE, size.d0_side))
    d0_map = SweepSpec('d0-map', base=base, duration=size.map_duration, grid=tuple((k, side) for k in D0_KEYS))
    bounds: list[RunTask] = []
    defaults = ControllerParams()
    Bound = tuple[str, list[tuple[tuple[str, Any], ...]], Sequence[float]]
    per_bound: list[Bound] = [('eq. 24: eta', [(('eta', (v, v, v)),) for v in _subset(ETA_VALUES, size.bound_points)],
                  _subset(ETA_VALUES, size.bound_points)),
                 ('A12: C2 (C1 = 0.7)', [(('c2', v),) for v in _subset(C2_VALUES, size.bound_points)],
                  _subset(C2_VALUES, size.bound_points)),
                 ('A10/A14: beta scale', [tuple((f'beta_{a}', tuple(b * s for b in bs))
                                                for a, bs in zip('xyz', defaults.betas()))
                                          for s in _subset(BETA_SCALES, size.bound_points)],
                  _subset(BETA_SCALES, size.bound_points))]
    for name, assignment_sets, values in per_bound:
        for extra, value in zip(assignment_sets, values):
            spec = SweepSpec('bounds', base=base, duration=size.map_duration, allow_unsafe_tuning=True)
            bounds += expand(spec, start=len(bounds), extra=extra, tags=(('bound', name), ('value', value)))
    return {'methods': expand(methods), 'd0_map': expand(d0_map), 'bounds': bounds}


def run_study(out: Path, *, size: str, scheduler: str | None, workers: int | None) -> bool:
    """Run (or resume) every part into ``out``, then write the summary and figures; True if interrupted."""
    parts = study_tasks(SIZES[size])
    stores = {name: ResultStore(out / name, identity=[t.id for t in tasks]) for name, tasks in parts.items()}
    tables: dict[str, pd.DataFrame] = {}
    with dask_client(scheduler=scheduler, workers=workers) as client:
        for name, tasks in parts.items():
            outcome = run_tasks(client, tasks, stores[name], label=f'init-study {name}')
            tables[name] = outcome.table
            keys = D0_KEYS if name == 'd0_map' else ()
            write_summary(outcome.table, out / name, name=f'init-study {name}', keys=keys)
            if outcome.interrupted:
                return True
    _write(out, tables, size)
    return False


def _d0_figure(table: pd.DataFrame, path: Path) -> dict[str, int]:
    x, y = (table[k].astype(float) for k in D0_KEYS)
    settle = settle_max(table)
    ok = settle.notna()
    accepted = table[['cor1.ii', 'cor1.iii', 'cor1.iv']].fillna(False).astype(bool).all(axis=1)
    fig, ax = plt.subplots(figsize=(6.2, 5))
    sc = ax.scatter(x[ok], y[ok], c=settle[ok], cmap='viridis', s=28, marker='s', label='converged (colour: settling)')
    ax.scatter(x[~ok], y[~ok], c='tab:red', s=22, marker='x', label='did not settle')
    fig.colorbar(sc, ax=ax, label='slowest-axis settling time [s]')
    xs, ys = np.unique(x), np.unique(y)
    if xs.size > 1 and ys.size > 1:
        grid = accepted.to_numpy().reshape(xs.size, ys.size).T.astype(float)
        ax.contour(xs, ys, grid, levels=[0.5], colors='k', linewidths=1.5)
    ax.plot([], [], c='k', label='Corollary 1 (ii)-(iv) accept inside')
    ax.plot(PAPER_D0[1], PAPER_D0[2], marker='*', ms=16, c='tab:orange', mec='k', ls='', label='paper eq. (9)')
    ax.set_xlabel('d0 of arm_joint_2 (init_d0[4]) [m/rad]')
    ax.set_ylabel('d0 of arm_joint_3 (init_d0[5]) [m/rad]')
    ax.legend(fontsize=7, loc='lower left')
    save_figure(fig, path)
    return {'points': len(table), 'accepted': int(accepted.sum()), 'accepted_converged': int((accepted & ok).sum()),
            'rejected_converged': int((~accepted & ok).sum())}


_BOUND_AT = {'eq. 24: eta': [('eq. 24', eta_bound(1.0, 0.6, 8))], 'A12: C2 (C1 = 0.7)': [('A12', 0.7)],
             'A10/A14: beta scale': [('A10', 1.0), ('A14 discrete', 2.0 / 0.01 / 8.16)]}


def _bounds_figure(table: pd.DataFrame, path: Path) -> list[str]:
    names = list(dict.fromkeys(table['bound']))
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False, layout='constrained')
    rows = ['| bound | bound says up to | largest tested value that converged | smallest tested value that did not |',
            '|---|---|---|---|']
    for ax, name in zip(axes[0], names):
        part = table[table['bound'] == name]
        value = part['value'].astype(float)
        err = part[[f'final_abs_error_m.{a}' for a in 'xyz']].astype(float).max(axis=1).fillna(1e3).clip(1e-12, 1e3)
        ok = part['success'].fillna(False).astype(bool)
        ax.scatter(value[ok], err[ok], c='tab:blue', label='settled')
        ax.scatter(value[~ok], err[~ok], c='tab:red', marker='x', label='did not settle / failed')
        for label, at in _BOUND_AT.get(name, []):
            ax.axvline(at, c='k', ls='--')
            ax.text(at, 1e2, f' {label}', fontsize=7)
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel(name)
        ax.set_ylabel('max final |e_i| [m]')
        ax.legend(fontsize=7)
        good = value[ok]
        bad = value[~ok & (value > (good.max() if len(good) else -np.inf))]
        says = ', '.join(f'{lbl} {at:.3g}' for lbl, at in _BOUND_AT.get(name, []))
        largest = f'{good.max():.3g}' if len(good) else '-'
        smallest = f'{bad.min():.3g}' if len(bad) else '-'
        rows.append(f'| {name} | {says} | {largest} | {smallest} |')
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return rows


def _write(out: Path, tables: dict[str, pd.DataFrame], size: str) -> None:
    figures = out / 'figures'
    figures.mkdir(parents=True, exist_ok=True)
    methods = tables['methods']
    lines = [f'# Initialization study ({size})', '', '## J_hat(0) methods over goals and scenarios', '',
             group_table(methods, ['case']), '', 'Per scenario:', '', group_table(methods, ['scenario', 'case']), '']
    d0 = _d0_figure(tables['d0_map'], figures / 'd0_map.png')
    lines += ['## The d0 domain (figures/d0_map.png)', '',
              f"{d0['points']} points; Corollary 1 criteria (ii)-(iv) accept {d0['accepted']}, of which "
              f"{d0['accepted_converged']} converge; {d0['rejected_converged']} of the rejected points converge "
              f"too. (Criterion (i) fails everywhere: the paper's d0 puts -0.06 on arm_joint_1, a vertical axis.)", '',
              '## The tuning bounds tested (figures/bounds.png)', '']
    lines += _bounds_figure(tables['bounds'], figures / 'bounds.png') + ['']
    (out / 'summary.md').write_text('\n'.join(lines))
    print('\n'.join(lines))
