"""What ``pjm tune`` writes: the parameters file, trials.parquet, summary.md, the optimisation history.

Every sentence of the summary carries the number of trials or runs behind it. The best trial's
parameters are written as ``best_params.yaml`` only when they beat the paper defaults on the
held-out goals; otherwise as ``best_trial_not_better.yaml`` (:data:`LOSING_FILE`), and the
summary says so. A search with fewer completed trials than
:attr:`~pjm_sim.sweep.tune.TuneSpec.enough_trials` says it cannot conclude.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import MaxNLocator

from pjm_sim.run_config import RunConfig
from pjm_sim.sweep.runner import build_config
from pjm_sim.sweep.spec import expand
from pjm_sim.sweep.summary import save_figure

__all__ = ['LOSING_FILE', 'WINNING_FILE', 'held_out_lines', 'trial_counts', 'write_tuning']

WINNING_FILE = 'best_params.yaml'
LOSING_FILE = 'best_trial_not_better.yaml'


def _n(count: int, word: str) -> str:
    """``1 run``, ``3 runs``."""
    return f'{count} {word}' + ('' if count == 1 else 's')


def _history(frame: pd.DataFrame, defaults: float, path: Path, *, title: str) -> None:
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    done = frame[frame['state'] == 'complete']
    ax.scatter(done['trial'], done['objective'], s=16, label=f'completed trial ({len(done)})')
    refused = frame[frame['state'] != 'complete']
    if len(refused):
        ax.plot(refused['trial'], [done['objective'].max() if len(done) else 1.0] * len(refused), 'x', c='0.5',
                label=f'refused without a run ({len(refused)}), drawn at the top')
    ax.step(done['trial'], done['objective'].cummin(), where='post', c='tab:green', label='best so far')
    if math.isfinite(defaults):
        ax.axhline(defaults, c='tab:red', ls='--', label=f'paper defaults ({defaults:.4g})')
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel('trial number')
    ax.set_ylabel('objective (mean over training runs)')
    ax.set_title(title, fontsize=10)
    values = pd.concat([done['objective'], pd.Series([defaults])]).astype(float)
    values = values[values > 0]
    if len(values) and values.max() / values.min() > 20:  # log only where the values span decades
        ax.set_yscale('log')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def trial_counts(frame: pd.DataFrame, table: pd.DataFrame) -> dict[str, int]:
    """Trials completed and refused, training runs done and failed (``error`` set)."""
    states = frame['state'] if len(frame) else pd.Series([], dtype=object)
    train = table[table['phase'] == 'train'] if 'phase' in table.columns else table.iloc[0:0]
    failed = int(train['error'].notna().sum()) if 'error' in train.columns else 0
    return {'trials': len(frame), 'complete': int((states == 'complete').sum()),
            'refused': int((states == 'refused').sum()), 'train_runs': len(train), 'train_failed': failed}


def _trials_sentence(counts: Mapping[str, int], spec: Any) -> str:
    text = f"{counts['trials']} trials: {counts['complete']} ran"
    if counts['refused']:
        text += f", {counts['refused']} refused without a run (a cut-down range was empty or the controller " \
                'refused the values)'
    text += (f"; {counts['train_runs']} training runs in all (including the defaults'), {counts['train_failed']} "
             f"of them failed. Search over {len(spec.dims)} values, TPE seed {spec.seed}, "
             f"{spec.startup_trials} random start-up trials.")
    return text


def _mean(objective: Any, rows: Sequence[Mapping[str, Any]]) -> float:
    return sum(objective.cost(r) for r in rows) / len(rows)


def _metric_mean(rows: Sequence[Mapping[str, Any]], key: str) -> float:
    values = [float(r[key]) for r in rows if r.get(key) is not None]
    return sum(values) / len(values) if values else math.nan


def held_out_lines(objective: Any, held: Mapping[str, Sequence[Mapping[str, Any]]]) -> tuple[list[str], bool]:
    """The held-out comparison table and whether the best trial beats the defaults there (lower mean cost)."""
    d_rows, b_rows = held['defaults'], held['best']
    md, mb = _mean(objective, d_rows), _mean(objective, b_rows)
    lines = [f'Held-out goals ({_n(len(b_rows), "run")} for each configuration, goals no trial saw):', '',
             '| measure | paper defaults | best trial | change |', '|---|---|---|---|']
    rows = [('objective (mean)', md, mb), ('IAE [m s] (mean)', _metric_mean(d_rows, 'iae_m_s'),
                                          _metric_mean(b_rows, 'iae_m_s')),
            ('final ‖ε‖ (mean)', _metric_mean(d_rows, 'estimation_error_final'),
             _metric_mean(b_rows, 'estimation_error_final'))]
    for scenario in dict.fromkeys(r['scenario'] for r in d_rows):
        ds = [r for r in d_rows if r['scenario'] == scenario]
        bs = [r for r in b_rows if r['scenario'] == scenario]
        rows.append((f'objective, {scenario} ({_n(len(bs), "run")})', _mean(objective, ds), _mean(objective, bs)))
    for name, d, b in rows:
        change = f'{100 * (b - d) / d:+.1f} %' if math.isfinite(d) and math.isfinite(b) and d else '-'
        lines.append(f'| {name} | {d:.6g} | {b:.6g} | {change} |')
    settled = [sum(bool(r.get('success')) for r in rs) for rs in (d_rows, b_rows)]
    lines += ['', f'Settled on every axis: defaults {settled[0]} of {len(d_rows)} runs, best trial {settled[1]} of '
                  f'{len(b_rows)}.', '']
    return lines, mb < md


def write_tuning(out: Path, *, spec: Any, records: Sequence[Mapping[str, Any]], defaults: float,
                 best: tuple[Any, tuple[tuple[str, Any], ...]] | None, held: Mapping[str, Sequence[Mapping[str, Any]]],
                 table: pd.DataFrame, base_config: RunConfig, interrupted: bool) -> None:
    """Write the outputs of a tuning run into ``out``."""
    del base_config  # the parameters file is built from the held-out task itself
    frame = pd.DataFrame(list(records))
    frame.to_parquet(out / 'trials.parquet', index=False)
    (out / 'figures').mkdir(exist_ok=True)
    counts = trial_counts(frame, table)
    train_runs = len(expand(spec.train))
    if counts['complete']:
        _history(frame, defaults, out / 'figures' / 'optimisation_history.png',
                 title=f'pjm tune {spec.train.name}: {counts["complete"]} completed trials, '
                       f'{_n(train_runs, "training run")} each')
    lines = [f'# Tuning {spec.train.name}', '', _trials_sentence(counts, spec), '',
             f'Objective per run: {spec.objective.describe()}; a trial scores the mean over its '
             f'{_n(train_runs, "training run")} ({", ".join(spec.train.scenarios)}).', '',
             f'Training objective: paper defaults {defaults:.6g} (1 evaluation, {_n(train_runs, "run")})'
             + (f'; best trial #{best[0].number} {best[0].value:.6g}' if best else '; no trial completed'), '']
    if counts['complete'] < spec.enough_trials:
        lines += [f"Not enough trials to conclude: {counts['complete']} completed, the default budget for "
                  f'{len(spec.dims)} searched values is {spec.enough_trials} ({spec.enough_trials // len(spec.dims)} '
                  'per value). The numbers below describe the trials run, not the optimum of the search space.', '']
    if interrupted:
        lines += ['Interrupted: the held-out comparison was not run; no parameters file was written.', '']
    if best is not None:
        lines += ['Best trial values: ' + ', '.join(f'`{k}` = {_show(v)}' for k, v in best[1]), '']
    if held and best is not None:
        table_lines, wins = held_out_lines(spec.objective, held)
        lines += table_lines
        name = WINNING_FILE if wins else LOSING_FILE
        task = expand(spec.held_out, extra=best[1])[0]
        config, _ = build_config(task)
        verdict = 'beats' if wins else 'does NOT beat'
        header = (f'# pjm tune {spec.train.name}: best trial #{best[0].number} of {counts["complete"]} completed; '
                  f'it {verdict} the paper defaults on {len(held["best"])} held-out runs\n')
        (out / name).write_text(header + config.controller.dump())
        if wins:
            lines += [f'On these {_n(len(held["best"]), "held-out run")} the best trial has the lower mean '
                      f'objective; its parameters are written as `{name}` (usable with `pjm run --params`).', '']
        else:
            lines += [f'On these {_n(len(held["best"]), "held-out run")} the best trial does not beat the paper '
                      f'defaults; its parameters are kept as `{name}` for inspection, not as best_params.yaml.', '']
    lines += ['Files: `trials.parquet` (one row per trial), `results.parquet` (every run)'
              + (', `figures/optimisation_history.png`.' if counts['complete'] else '.'), '']
    (out / 'summary.md').write_text('\n'.join(lines))
    print('\n'.join(line for line in lines if line and not line.startswith('#')))


def _show(v: Any) -> str:
    return '[' + ', '.join(f'{x:.4g}' for x in v) + ']' if isinstance(v, tuple) else f'{v:.4g}'
