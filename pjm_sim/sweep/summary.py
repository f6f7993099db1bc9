"""``summary.md`` and figures of a sweep's results table (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ['group_table', 'settle_max', 'status_counts', 'write_summary']

SETTLING = tuple(f'settling_time_s.{a}' for a in 'xyz')


def settle_max(table: pd.DataFrame) -> pd.Series:
    """The slowest axis' settling time per row (NaN unless every axis settled)."""
    if not set(SETTLING) <= set(table.columns):
        return pd.Series(np.nan, index=table.index)
    values = table[list(SETTLING)].astype(float)
    return values.max(axis=1).where(values.notna().all(axis=1))


def _col(table: pd.DataFrame, name: str) -> pd.Series:
    return table[name] if name in table.columns else pd.Series([None] * len(table), index=table.index)


def status_counts(table: pd.DataFrame) -> dict[str, int]:
    """Runs that settled, ran but did not settle, were refused by a tuning bound, or failed."""
    refused = _col(table, 'refused_by').notna()
    failed = _col(table, 'error').notna() & ~refused
    settled = _col(table, 'success').fillna(False).astype(bool)
    return {'runs': len(table), 'settled': int(settled.sum()), 'unsettled': int((~settled & ~refused & ~failed).sum()),
            'refused': int(refused.sum()), 'failed': int(failed.sum())}


def _fmt(v: object, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return '-'
    return f'{v:.{digits}g}' if isinstance(v, float) else str(v)


def group_table(table: pd.DataFrame, by: Sequence[str]) -> str:
    """Markdown: per group, runs, success rate, median / max settling time and median final ‖ε‖."""
    rows = [f"| {' | '.join(by)} | runs | settled | median settling [s] | max settling [s] | "
            f"median final ‖ε‖ |", '|' + '---|' * (len(by) + 5)]
    work = table.assign(_settle=settle_max(table), _ok=_col(table, 'success').fillna(False).astype(bool),
                        _eps=pd.to_numeric(_col(table, 'estimation_error_final'), errors='coerce'))
    for key, group in work.groupby(list(by), sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        rows.append(f"| {' | '.join(map(str, key))} | {len(group)} | {group['_ok'].mean():.0%} | "
                    f"{_fmt(group['_settle'].median())} | {_fmt(group['_settle'].max())} | "
                    f"{_fmt(group['_eps'].median())} |")
    return '\n'.join(rows)


def _numeric_axes(table: pd.DataFrame, keys: Sequence[str]) -> list[str]:
    out = []
    for key in keys:
        if key in table.columns and pd.api.types.is_numeric_dtype(table[key]) \
                and not pd.api.types.is_bool_dtype(table[key]) and table[key].nunique() > 1:
            out.append(key)
    return out


def _axis_figure(table: pd.DataFrame, key: str, path: Path) -> None:
    """Settling time against ``key``: every run is a marker; runs that did not settle sit in a band
    above the run length, spread out (seeded jitter) and counted per value, so none hides another."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    settle = settle_max(table)
    ok = settle.notna()
    x = pd.to_numeric(table[key], errors='coerce')
    top = float(pd.to_numeric(_col(table, 'duration_s'), errors='coerce').max() or 0.0) or 1.0
    values = np.unique(x.dropna())
    step = float(np.min(np.diff(values))) if values.size > 1 else 1.0
    rng = np.random.default_rng(0)
    ax.scatter(x[ok], settle[ok], s=16, c='tab:blue', alpha=0.7, label=f'settled ({int(ok.sum())})')
    bad = ~ok
    jx = x[bad] + rng.uniform(-0.3, 0.3, int(bad.sum())) * step
    jy = top * (1.06 + rng.uniform(0.0, 0.12, int(bad.sum())))
    ax.scatter(jx, jy, s=16, marker='x', c='tab:red', alpha=0.8,
               label=f'not settled / refused / failed ({int(bad.sum())}), spread above the run length')
    for v, n in x[bad].value_counts().sort_index().items():
        ax.annotate(str(n), (v, top * 1.2), ha='center', va='bottom', fontsize=7, color='tab:red')
    ax.axhline(top, c='0.5', lw=0.8, ls=':', label=f'run length {top:g} s')
    ax.set_ylim(0.0, top * 1.32)
    ax.set_xlabel(key)
    ax.set_ylabel('slowest-axis settling time [s]')
    ax.set_title(f'{len(table)} runs; red numbers: runs not settled at that value', fontsize=9)
    ax.legend(fontsize=7, loc='lower left')
    ax.grid(alpha=0.3)
    save_figure(fig, path)


def save_figure(fig: plt.Figure, path: Path) -> None:
    """Lay out, save (100 dpi) and close a figure of the sweep reports."""
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_summary(table: pd.DataFrame, out: Path, *, name: str, keys: Sequence[str]) -> Path:
    """Write ``out/summary.md`` and ``out/figures/<key>.png`` for each numeric swept key."""
    counts = status_counts(table)
    lines = [f'# Sweep {name}', '',
             f"{counts['runs']} runs: {counts['settled']} settled on every axis, {counts['unsettled']} ran without "
             f"settling, {counts['refused']} refused by a tuning bound, {counts['failed']} failed.", '']
    if counts['refused']:
        lines += ['Refused by: ' + ', '.join(f'{k} ({v})' for k, v in
                                              _col(table, 'refused_by').value_counts().items()), '']
    by = ['scenario'] + (['case'] if _col(table, 'case').fillna('').astype(str).str.len().any() else [])
    if len(table):
        lines += [group_table(table, by), '']
    figures = out / 'figures'
    axes = _numeric_axes(table, keys)
    if axes:
        figures.mkdir(parents=True, exist_ok=True)
        lines.append('Figures:')
        for key in axes:
            file = figures / f"{key.replace('[', '_').replace(']', '').replace('.', '_')}.png"
            _axis_figure(table, key, file)
            lines.append(f'- `{file.relative_to(out)}`: settling time against {key}')
        lines.append('')
    errors = _col(table, 'error').dropna()
    if len(errors):
        lines += ['First errors:', ''] + [f'- `{e[:200]}`' for e in errors.drop_duplicates().head(5)] + ['']
    path = out / 'summary.md'
    path.write_text('\n'.join(lines))
    return path
