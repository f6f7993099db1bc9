"""What ``pjm tune`` writes: best_params.yaml, trials.parquet, summary.md, the optimisation history."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import pandas as pd

from pjm_sim.run_config import RunConfig
from pjm_sim.sweep.runner import build_config
from pjm_sim.sweep.spec import expand
from pjm_sim.sweep.summary import save_figure

__all__ = ['write_tuning']


def _history(frame: pd.DataFrame, defaults: float, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.6))
    done = frame[frame['state'] == 'complete']
    ax.scatter(done['trial'], done['objective'], s=14, label='trial')
    ax.step(done['trial'], done['objective'].cummin(), where='post', c='tab:green', label='best so far')
    if math.isfinite(defaults):
        ax.axhline(defaults, c='tab:red', ls='--', label='paper defaults')
    ax.set_xlabel('trial')
    ax.set_ylabel('objective (training runs, mean)')
    ax.set_yscale('log')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def _per_scenario(objective: Any, rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(r['scenario'], []).append(objective.cost(r))
    return {k: sum(v) / len(v) for k, v in out.items()}


def write_tuning(out: Path, *, spec: Any, records: Sequence[Mapping[str, Any]], defaults: float,
                 best: tuple[Any, tuple[tuple[str, Any], ...]] | None, held: Mapping[str, Sequence[Mapping[str, Any]]],
                 table: pd.DataFrame, base_config: RunConfig, interrupted: bool) -> None:
    """Write the outputs of a tuning run into ``out``."""
    frame = pd.DataFrame(list(records))
    frame.to_parquet(out / 'trials.parquet', index=False)
    (out / 'figures').mkdir(exist_ok=True)
    if len(frame) and (frame['state'] == 'complete').any():
        _history(frame, defaults, out / 'figures' / 'optimisation_history.png')
    lines = [f'# Tuning {spec.train.name}', '',
             f'{len(frame)} trials ({int((frame["state"] == "complete").sum()) if len(frame) else 0} run, the rest '
             f'refused without a run), TPE seed {spec.seed}, objective `{spec.objective.metric}` + penalties '
             f'(saturation x{spec.objective.saturation_penalty:g}, x{spec.objective.unsettled_penalty:g} per '
             f'unsettled axis), mean over {len(expand(spec.train))} training runs '
             f'({", ".join(spec.train.scenarios)}).', '',
             f'Training objective: paper defaults {defaults:.6g}'
             + (f', best trial #{best[0].number} {best[0].value:.6g}' if best else ', no trial completed'), '']
    if interrupted:
        lines += ['Interrupted: the held-out comparison was not run.', '']
    if best is not None:
        task = expand(spec.held_out, extra=best[1])[0]
        config, _ = build_config(task)
        header = (f'# pjm tune {spec.train.name}: best trial #{best[0].number}, training objective '
                  f'{best[0].value:.6g} (paper defaults {defaults:.6g})\n')
        (out / 'best_params.yaml').write_text(header + config.controller.dump())
        lines += ['Best values: ' + ', '.join(f'`{k}` = {_show(v)}' for k, v in best[1]), '',
                  'Written as `best_params.yaml` (usable with `pjm run --params` and `--params-file`).', '']
    if held:
        d, b = (_per_scenario(spec.objective, held[k]) for k in ('defaults', 'best'))
        md, mb = (sum(spec.objective.cost(r) for r in held[k]) / len(held[k]) for k in ('defaults', 'best'))
        lines += [f'Held-out goals ({len(held["best"])} runs each):', '',
                  '| scenario | paper defaults | best | change |', '|---|---|---|---|']
        lines += [f'| {s} | {d[s]:.6g} | {b[s]:.6g} | {100 * (b[s] - d[s]) / d[s]:+.1f} % |' for s in d]
        lines += [f'| all | {md:.6g} | {mb:.6g} | {100 * (mb - md) / md:+.1f} % |', '']
        verdict = (f'The best configuration improves the held-out objective by {100 * (md - mb) / md:.1f} %.'
                   if mb < md else 'The paper defaults are already at the optimum this search found: the best '
                   'configuration does not improve the held-out objective.')
        lines += [verdict, '']
    lines += ['Files: `trials.parquet` (one row per trial), `results.parquet` (every run), '
              '`figures/optimisation_history.png`.', '']
    (out / 'summary.md').write_text('\n'.join(lines))
    print('\n'.join(line for line in lines if line and not line.startswith('#')))


def _show(v: Any) -> str:
    return '[' + ', '.join(f'{x:.4g}' for x in v) + ']' if isinstance(v, tuple) else f'{v:.4g}'
