"""A sweep end to end: tasks to the cluster, rows to the store, then the summary and figures."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from pjm_sim.sweep.executor import execute
from pjm_sim.sweep.results import Progress, ResultStore
from pjm_sim.sweep.spec import RunTask

__all__ = ['SweepOutcome', 'run_tasks']


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_tasks` did.

    Attributes:
        table: Every row of the sweep written so far, in sweep order.
        ran: Runs executed now (the others were already done).
        interrupted: Stopped by Ctrl-C; the rows that arrived are kept.
    """

    table: pd.DataFrame
    ran: int
    interrupted: bool


def run_tasks(client: Any, tasks: Sequence[RunTask], store: ResultStore, *, label: str = 'sweep') -> SweepOutcome:
    """Run the tasks not yet in ``store`` and consolidate its ``results.parquet``.

    Raises:
        ExecutorError: the cluster was lost; the rows that arrived are written first (a part file),
            so the next invocation continues from them.
    """
    done = store.done_ids()
    todo = [t for t in tasks if t.id not in done]
    progress = Progress(len(tasks), already=len(tasks) - len(todo), label=label)
    count = 0

    def on_row(row: dict[str, Any]) -> None:
        nonlocal count
        store.add(row)
        progress(row)
        count += 1

    interrupted = False
    try:
        execute(client, todo, on_row)
    except KeyboardInterrupt:
        interrupted = True
    except BaseException:
        store.flush()
        raise
    table = store.consolidate()
    return SweepOutcome(table, count, interrupted)
