"""The Dask executor of sweeps, the initialization study and tuning.

One code path for both cases: :func:`dask_client` either starts a ``LocalCluster`` (one
single-threaded worker process per core, everything on 127.0.0.1, no dashboard) and stops it on
exit, or connects to an existing scheduler (``--scheduler tcp://host:8786``). Runs go to the
workers as :class:`~pjm_sim.sweep.spec.RunTask` values and their rows come back through the
scheduler; the driver alone writes files, so workers need no shared file system.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from pjm_sim.sweep.runner import run_task
from pjm_sim.sweep.spec import RunTask

__all__ = ['ExecutorError', 'dask_client', 'default_workers', 'execute', 'worker_count']

LOCAL_HOST = '127.0.0.1'


class ExecutorError(Exception):
    """The Dask cluster cannot be started or reached."""


def default_workers() -> int:
    """One worker per core."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(*, scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client`` on an existing scheduler, or on a LocalCluster started for the block.

    Raises:
        ExecutorError: the scheduler cannot be reached, or ``workers`` < 1.
    """
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout='20s')
        except (OSError, TimeoutError) as exc:
            raise ExecutorError(f'--scheduler {scheduler}: cannot connect ({exc}); start one with '
                                f'`dask scheduler` and `dask worker {scheduler}`') from exc
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ExecutorError(f'--workers {n}: give at least 1')
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOCAL_HOST,
                           dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def worker_count(client: Any) -> int:
    """Worker threads the client's cluster has now (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def execute(client: Any, tasks: Sequence[RunTask], on_row: Callable[[dict[str, Any]], None], *,
            fn: Callable[[RunTask], dict[str, Any]] = run_task) -> None:
    """Run ``tasks`` on the cluster and hand every row to ``on_row`` as it arrives.

    A task the cluster itself loses (a worker that dies with it) is a row with ``error`` set, like
    any failing run. A KeyboardInterrupt cancels what is still pending and propagates.
    """
    from dask.distributed import as_completed

    if not tasks:
        return
    futures = client.map(fn, list(tasks), key=[f'pjm-run-{t.id}-{t.index}' for t in tasks], pure=False)
    by_key = {f.key: t for f, t in zip(futures, tasks)}
    try:
        for future in as_completed(futures):
            on_row(_row_of(future, by_key[future.key]))
    finally:
        client.cancel([f for f in futures if not f.done()])


def _row_of(future: Any, task: RunTask) -> dict[str, Any]:
    try:
        return future.result()
    except Exception as exc:  # e.g. KilledWorker: the run took its worker down
        return {'id': task.id, 'index': task.index, 'scenario': task.scenario, 'case': task.case,
                **dict(task.tags), **dict(task.assignments), 'success': False,
                'error': ' '.join(f'executor: {type(exc).__name__}: {exc}'.split()), 'refused_by': None}

