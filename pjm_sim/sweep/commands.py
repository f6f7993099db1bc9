"""The ``pjm sweep``, ``pjm init-study`` and ``pjm tune`` commands (argument parsing is in :mod:`pjm_sim.cli`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pjm_control.errors import ControlError, ParameterError
from pjm_sim.engines.common import RunError
from pjm_sim.sweep.driver import run_tasks
from pjm_sim.sweep.executor import ExecutorError, dask_client
from pjm_sim.sweep.results import ResultStore, StoreError
from pjm_sim.sweep.runner import check_tasks
from pjm_sim.sweep.spec import DEFAULT_MAX_RUNS, SpecError, expand, load_spec
from pjm_sim.sweep.summary import status_counts, write_summary

__all__ = ['COMMAND_ERRORS', 'init_study', 'sweep', 'tune']

COMMAND_ERRORS = (ParameterError, ControlError, RunError, ExecutorError, StoreError)
EXIT_INTERRUPTED = 130


def _report(counts: dict[str, int], out: Path) -> None:
    print(f"{counts['runs']} runs: {counts['settled']} settled, {counts['unsettled']} unsettled, "
          f"{counts['refused']} refused, {counts['failed']} failed; results: {out / 'results.parquet'}, "
          f"summary: {out / 'summary.md'}")


def _max_runs(args: argparse.Namespace) -> int:
    value = getattr(args, 'max_runs', None)
    if value is None:
        return DEFAULT_MAX_RUNS
    if value < 1:
        raise SpecError('--max-runs', f'{value}: give at least 1')
    return int(value)


def _note_refused(refused: int, total: int) -> None:
    if refused:
        print(f'pjm: note: {refused} of {total} runs violate a tuning bound; they are rows with refused_by set '
              f'(allow_unsafe_tuning: true runs them)', file=sys.stderr)


def sweep(args: argparse.Namespace) -> int:
    """``pjm sweep SPEC``: every run of the spec, resumable in ``--out``.

    Everything that can be refused is refused before the cluster starts or a file is written: the
    spec, every run's bounds, the out folder (doc/sweep_faults.md).
    """
    spec, _ = load_spec(args.spec, max_runs=_max_runs(args))
    tasks = expand(spec)
    _note_refused(len(check_tasks(tasks)), len(tasks))
    out = args.out or Path('runs') / f'sweep-{spec.name}'
    store = ResultStore(out, identity=[t.id for t in tasks])
    with dask_client(scheduler=args.scheduler, workers=args.workers) as client:
        outcome = run_tasks(client, tasks, store, label=spec.name)
    write_summary(outcome.table, out, name=spec.name, keys=spec.keys)
    _report(status_counts(outcome.table), out)
    if outcome.interrupted:
        print(f'interrupted: {len(outcome.table)} of {len(tasks)} runs are kept; rerun the same command to '
              f'finish', file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def init_study(args: argparse.Namespace) -> int:
    """``pjm init-study``: :mod:`pjm_sim.sweep.study`."""
    from pjm_sim.sweep.study import run_study

    out = args.out or Path('runs') / f'init-study-{args.size}'
    parts = tuple(getattr(args, 'parts', None) or ('methods', 'd0_map', 'bounds'))
    domain = tuple(getattr(args, 'd_i', (-0.1, 0.1)))
    return EXIT_INTERRUPTED if run_study(out, size=args.size, scheduler=args.scheduler, workers=args.workers,
                                         parts=parts, domain=(domain[0], domain[1])) else 0


def tune(args: argparse.Namespace) -> int:
    """``pjm tune SPEC``: :mod:`pjm_sim.sweep.tune`."""
    from pjm_sim.sweep.tune import run_tuning

    out = args.out or Path('runs') / f'tune-{args.spec.stem}-{time.strftime("%Y%m%d-%H%M%S")}'
    return EXIT_INTERRUPTED if run_tuning(args.spec, out, trials=args.trials, scheduler=args.scheduler,
                                          workers=args.workers) else 0
