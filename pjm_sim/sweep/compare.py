"""``pjm compare SPEC``: estimators side by side over robots, scenarios and excitation (issue 21).

A compare spec is a sweep spec (:mod:`pjm_sim.sweep.spec`) with one more key, ``robots``: a mapping
from a robot's name to its parameter file (relative to the spec; empty for the youBot defaults),
which becomes that robot's ``base``, or to a list of files merged in order (a later file's keys win
per node: a robot file, then a plant overlay such as ``config/plant_realistic.yaml``). Every robot
runs every scenario x case; the runs go through the sweep machinery (Dask, resumable ``results/``
parts, one ``results.parquet``), with the bags kept just long enough to take ||epsilon||_F(t)
from them (``series.parquet``, every :data:`SERIES_STEP_S`). Then:

* ``comparison.parquet`` / ``comparison.md``: one row per robot x scenario x case
  (:data:`TABLE_COLUMNS`);
* ``figures/estimation_error.png``: ||epsilon||_F over time, one panel per robot x case group
  (the cases that differ only in ``excitation`` share one).

Example: ``config/sweeps/estimators.yaml``; the measured table: doc/estimators.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pjm_sim.sweep.spec import RunTask, SpecError, expand, parse_spec, read_spec

__all__ = ['SERIES_STEP_S', 'TABLE_COLUMNS', 'build_table', 'compare', 'load_compare', 'markdown_table',
           'panels', 'write_figure']

SERIES_STEP_S = 0.1
"""Spacing of the ||epsilon||_F(t) samples kept per run, s."""
ROBOTS_KEY = 'robots'
TABLE_COLUMNS: dict[str, str] = {
    'estimation_error_at_2_s': '‖eps‖ 2 s',
    'estimation_error_final': '‖eps‖ final',
    'relative_estimation_error_final': '‖eps‖/‖J*‖ final',
    'estimation_error_first_below_0_16_s': 't < 0.16 (s)',
    'estimation_error_first_below_0_143_s': 't < 0.143 (s)',
    'settling_max_s': 'settling max x,y,z (s)',
    'final_error_max_m': 'max abs e final (m)',
    'rms_error_while_exciting_norm_m': 'RMS norm e exciting (m)',
    'excitation_deviation_rms_max_m': 'dev. from twin RMS max axis (m)',
    'excitation_deviation_peak_max_m': 'dev. from twin peak max axis (m)',
    'held_out_prediction_error.relative': 'held-out pred. err (rel.)',
    'excitation_eigenvalue_min.median': 'exc. eig median',
    'saturated_fraction': 'saturated',
}
"""Columns of comparison.parquet beside robot, scenario, case, with their markdown headings."""


def load_compare(path: Path) -> tuple[str, list[RunTask]]:
    """The spec's name and every run, robot by robot (each task tagged with ``robot``).

    Raises:
        SpecError: unreadable, or a key is invalid (one line naming it).
    """
    doc = read_spec(path, what='compare spec')
    if not isinstance(doc, Mapping):
        raise SpecError(None, f'{path}: a compare spec is a mapping (see config/sweeps/estimators.yaml)')
    robots = doc.get(ROBOTS_KEY)
    if not isinstance(robots, Mapping) or not robots:
        raise SpecError(ROBOTS_KEY, 'give a mapping of robot name to parameter file ("" for the youBot)')
    if 'base' in doc:
        raise SpecError('base', f'a compare spec takes each robot\'s base from {ROBOTS_KEY}; remove base')
    name = str(doc.get('name') or Path(path).stem)
    tasks: list[RunTask] = []
    for robot, file in robots.items():
        sub = {k: v for k, v in doc.items() if k != ROBOTS_KEY}
        if file:
            sub['base'] = file
        spec = dataclasses.replace(parse_spec(sub, name=name, where=Path(path).parent), keep_bags=True)
        tasks += expand(spec, start=len(tasks), tags=(('robot', str(robot)),))
    return name, tasks


def _series(bag_dir: Path, run: Mapping[str, Any]) -> pd.DataFrame | None:
    """||epsilon||_F and ||epsilon||_F / ||J*||_F every :data:`SERIES_STEP_S` of one kept bag."""
    from pjm_sim.analysis import load_run

    data = load_run(bag_dir)
    if data.J_hat is None or data.J_true is None:
        return None
    every = max(1, int(round(SERIES_STEP_S / float(np.median(np.diff(data.t))))))
    eps = np.linalg.norm(data.J_true - data.J_hat, axis=(1, 2))[::every]
    rel = eps / np.linalg.norm(data.J_true, axis=(1, 2))[::every]
    return pd.DataFrame({'id': run['id'], 'robot': run['robot'], 'scenario': run['scenario'], 'case': run['case'],
                         't': data.t[::every], 'estimation_error': eps, 'relative_estimation_error': rel})


def collect_series(out: Path, table: pd.DataFrame, *, keep_bags: bool) -> pd.DataFrame:
    """``series.parquet``: the kept ones plus those of the bags now in ``out/bags`` (then removed)."""
    path = out / 'series.parquet'
    parts = [pd.read_parquet(path)] if path.exists() else []
    seen = set(parts[0]['id']) if parts else set()
    for run in table.to_dict('records'):
        bag = out / 'bags' / str(run['id']) / 'bag'
        if run['id'] in seen or not bag.exists():
            continue
        frame = _series(bag, run)
        if frame is not None:
            parts.append(frame)
    series = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    series.to_parquet(path.with_suffix('.tmp'), index=False)
    path.with_suffix('.tmp').replace(path)
    if not keep_bags:
        shutil.rmtree(out / 'bags', ignore_errors=True)
    return series


def _axes_max(table: pd.DataFrame, prefix: str) -> pd.Series:
    cols = [f'{prefix}.{a}' for a in 'xyz']
    values = table[cols].astype(float)
    return values.max(axis=1).where(values.notna().all(axis=1))  # null if an axis never settled


def _at(series: pd.DataFrame, t_s: float) -> pd.Series:
    """||epsilon||_F per run id at the last sample with t <= ``t_s``."""
    if not len(series):
        return pd.Series(dtype=float)
    early = series[series['t'] <= t_s + 1e-9]
    return early.sort_values('t').groupby('id')['estimation_error'].last()


def _axes_of_mapping(value: Any) -> float:
    """max over the axes of an ``{x, y, z}`` mapping (NaN when it is not one, or an axis is null)."""
    if not isinstance(value, Mapping) or any(value.get(a) is None for a in 'xyz'):
        return float('nan')
    return float(max(value[a] for a in 'xyz'))


def build_table(results: pd.DataFrame, series: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per run: robot, scenario, case and :data:`TABLE_COLUMNS` (null where a run failed or,
    for ``‖eps‖ 2 s``, where ``series`` lacks the run)."""
    t = results.copy()
    if series is not None and 'id' in t:
        t['estimation_error_at_2_s'] = t['id'].map(_at(series, 2.0))
    for name, key in (('rms', 'excitation_deviation_rms_max_m'), ('peak', 'excitation_deviation_peak_max_m')):
        column = f'excitation_deviation.{name}_m'  # one {x, y, z} mapping per run (flatten keeps one level)
        if column in t:
            t[key] = t[column].map(_axes_of_mapping)
    t['settling_max_s'] = _axes_max(t, 'settling_time_s')
    t['final_error_max_m'] = t[[f'final_abs_error_m.{a}' for a in 'xyz']].astype(float).max(axis=1)
    rms = t[[f'rms_error_while_exciting_m.{a}' for a in 'xyz']].astype(float)
    t['rms_error_while_exciting_norm_m'] = np.sqrt((rms ** 2).sum(axis=1)).where(rms.notna().all(axis=1))
    for column in TABLE_COLUMNS:
        if column not in t:
            t[column] = np.nan
    return t[['robot', 'scenario', 'case', *TABLE_COLUMNS, 'error']].reset_index(drop=True)


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return '-'
    return f'{value:.3g}' if isinstance(value, float) else str(value)


def markdown_table(table: pd.DataFrame, *, command: str) -> str:
    """comparison.md: the command, n, then the table (``-``: never, or not applicable)."""
    head = ['robot', 'scenario', 'case', *TABLE_COLUMNS.values()]
    lines = [f'# Estimators side by side ({len(table)} runs)', '', f'Produced by `{command}`.', '',
             '`-`: never (a threshold not reached, an axis not settled) or not applicable (no excitation).', '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for row in table.to_dict('records'):
        cells = [row['robot'], row['scenario'], row['case'], *(row[c] for c in TABLE_COLUMNS)]
        lines.append('| ' + ' | '.join(_cell(c) for c in cells) + ' |')
    failed = table[table['error'].notna()]
    if len(failed):
        lines += ['', f'{len(failed)} runs failed:'] + [f"- {r['robot']} {r['scenario']} {r['case']}: {r['error']}"
                                                        for r in failed.to_dict('records')]
    return '\n'.join(lines) + '\n'


def panels(tasks: list[RunTask]) -> dict[str, tuple[str, str]]:
    """case -> (panel, excitation): the cases that differ only in ``excitation`` share a panel."""
    out: dict[str, tuple[str, str]] = {}
    for task in tasks:
        rest = [f'{k}={v}' for k, v in task.assignments if k != 'excitation']
        out[task.case] = (', '.join(rest) or task.case, str(dict(task.assignments).get('excitation', 'spec')))
    return out


def write_figure(series: pd.DataFrame, path: Path, *, groups: Mapping[str, tuple[str, str]]) -> None:
    """||epsilon||_F(t): one panel per robot (rows) x case group (columns, :func:`panels`); colour the
    scenario, solid with excitation, dashed without."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    robots = list(dict.fromkeys(series['robot']))
    columns = list(dict.fromkeys(groups[c][0] for c in dict.fromkeys(series['case'])))
    colours = {s: f'C{i}' for i, s in enumerate(dict.fromkeys(series['scenario']))}
    fig, axes = plt.subplots(len(robots), len(columns), figsize=(2.6 * len(columns), 2.2 * len(robots)),
                             sharex=True, sharey=True, squeeze=False)
    for (robot, case, scenario), group in series.groupby(['robot', 'case', 'scenario'], sort=False):
        column, excitation = groups[str(case)]
        ax = axes[robots.index(robot)][columns.index(column)]
        ax.semilogy(group['t'], group['estimation_error'].clip(lower=1e-5), color=colours[scenario], lw=1,
                    ls='-' if excitation != 'none' else '--', label=f'{scenario}, excitation {excitation}')
    for i, robot in enumerate(robots):
        for j, column in enumerate(columns):
            ax = axes[i][j]
            ax.axhline(0.143, color='k', lw=0.5, ls=':')
            ax.set_title(f'{robot}: {column}', fontsize=7)
            ax.tick_params(labelsize=6)
        axes[i][0].set_ylabel('‖eps‖_F', fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel('t (s)', fontsize=7)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='lower center', ncol=max(1, len(labels)), fontsize=7)
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def compare(args: argparse.Namespace) -> int:
    """``pjm compare SPEC``: run (or resume) every run, then write the table and the figure."""
    from pjm_sim.sweep.driver import run_tasks
    from pjm_sim.sweep.executor import dask_client
    from pjm_sim.sweep.results import ResultStore

    name, tasks = load_compare(args.spec)
    out = args.out or Path('runs') / f'compare-{name}'
    store = ResultStore(out, identity=[t.id for t in tasks])
    with dask_client(scheduler=args.scheduler, workers=args.workers) as client:
        outcome = run_tasks(client, tasks, store, label=name)
    series = collect_series(out, outcome.table, keep_bags=args.keep_bags)
    table = build_table(outcome.table, series)
    table.to_parquet(out / 'comparison.parquet', index=False)
    command = ' '.join(['pjm compare', *sys.argv[2:]]) if sys.argv[1:2] == ['compare'] else f'pjm compare {args.spec}'
    (out / 'comparison.md').write_text(markdown_table(table, command=command))
    if len(series):
        write_figure(series, out / 'figures' / 'estimation_error.png', groups=panels(tasks))
    print(f'{len(table)} runs ({outcome.ran} now); table: {out / "comparison.md"}, {out / "comparison.parquet"}; '
          f'figure: {out / "figures" / "estimation_error.png"}')
    if outcome.interrupted:
        print(f'interrupted: {len(table)} of {len(tasks)} runs are kept; rerun the same command to finish',
              file=sys.stderr)
        return 130
    return 0

