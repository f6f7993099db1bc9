"""The Dask executor of sweeps, the initialization study and tuning.

One code path for both cases: :func:`dask_client` either starts a ``LocalCluster`` (one
single-threaded worker process per core, everything on 127.0.0.1, its HTTP endpoint on a free port,
no dashboard) and stops it on exit, or connects to an existing scheduler (``--scheduler
tcp://host:8786``) and waits for a worker. Runs go to the workers as
:class:`~pjm_sim.sweep.spec.RunTask` values and their rows come back through the scheduler; the
driver alone writes files, so workers need no shared file system.

What the cluster does to a sweep (doc/sweep_faults.md): a worker that dies with its run (the
run killed it) is that run's row (``error`` starting ``executor:``, run again on the next
invocation); a lost scheduler, or a cluster left without workers for :data:`WORKER_TIMEOUT_S`,
stops the sweep with :class:`ExecutorError`: the runs that did not finish are not rows, and the
next invocation runs them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from pjm_sim.sweep.runner import run_task
from pjm_sim.sweep.spec import RunTask

__all__ = ['WORKER_TIMEOUT_S', 'ExecutorError', 'dask_client', 'default_workers', 'execute', 'worker_count']

LOCAL_HOST = '127.0.0.1'
WORKER_TIMEOUT_S = 30.0
"""How long a cluster may have no worker (at the start, or while runs are pending) before the
sweep stops with an error."""
CONNECT_TIMEOUT_S = 10.0
"""How long connecting to ``--scheduler`` may take."""
_POLL_S = 0.5


class ExecutorError(Exception):
    """The Dask cluster cannot be started or reached, or was lost during the sweep."""


def default_workers() -> int:
    """One worker per core."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count() or 1)


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own logging off for the block (each of its loggers sets its own level): its faults
    reach the user as one line, from here."""
    names = ['distributed'] + [n for n in logging.root.manager.loggerDict if n.startswith('distributed.')]
    loggers = [logging.getLogger(n) for n in names]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


@contextlib.contextmanager
def dask_client(*, scheduler: str | None = None, workers: int | None = None,
                worker_timeout_s: float = WORKER_TIMEOUT_S) -> Iterator[Any]:
    """A ``distributed.Client`` on an existing scheduler, or on a LocalCluster started for the block.

    Raises:
        ExecutorError: the scheduler address is malformed or cannot be reached, no worker joins it
            within ``worker_timeout_s``, or ``workers`` < 1.
    """
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        with _quiet_dask():
            client = _connect(Client, scheduler, worker_timeout_s)
            try:
                yield client
            finally:
                client.close(timeout=CONNECT_TIMEOUT_S)
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ExecutorError(f'--workers {n}: give at least 1')
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOCAL_HOST,
                           dashboard_address=f'{LOCAL_HOST}:0', silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _connect(client_type: Any, scheduler: str, worker_timeout_s: float) -> Any:
    """A client of ``scheduler`` that has at least one worker."""
    hint = f'start one with `dask scheduler --host 127.0.0.1` and `dask worker {scheduler}`'
    if not scheduler.strip():
        raise ExecutorError(f'--scheduler {scheduler!r}: give an address such as tcp://127.0.0.1:8786')
    try:
        client = client_type(scheduler, timeout=f'{CONNECT_TIMEOUT_S}s')
    except (OSError, TimeoutError) as exc:
        raise ExecutorError(f'--scheduler {scheduler}: cannot connect ({_one_line(exc)}); {hint}') from None
    except (ValueError, TypeError) as exc:
        raise ExecutorError(f'--scheduler {scheduler}: not a scheduler address ({_one_line(exc)}); give one '
                            f'such as tcp://127.0.0.1:8786') from None
    try:
        client.wait_for_workers(1, timeout=worker_timeout_s)
    except (OSError, TimeoutError):
        client.close(timeout=CONNECT_TIMEOUT_S)
        raise ExecutorError(f'--scheduler {scheduler}: no worker joined within {worker_timeout_s:g} s; start '
                            f'workers with `dask worker {scheduler}`') from None
    return client


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split())[:200]


def worker_count(client: Any) -> int:
    """Worker threads the client's cluster has now (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def _has_workers(client: Any) -> bool:
    try:
        return bool(client.nthreads())
    except Exception:  # the scheduler is gone: the futures say so, the caller checks them
        return True


def execute(client: Any, tasks: Sequence[RunTask], on_row: Callable[[dict[str, Any]], None], *,
            fn: Callable[[RunTask], dict[str, Any]] = run_task, worker_timeout_s: float = WORKER_TIMEOUT_S) -> None:
    """Run ``tasks`` on the cluster and hand every row to ``on_row`` as it arrives.

    A task whose worker died with it (KilledWorker) is a row with ``error`` set, like any failing
    run. A KeyboardInterrupt cancels what is still pending and propagates.

    Raises:
        ExecutorError: the scheduler was lost, or the cluster had no worker for ``worker_timeout_s``
            with runs pending; rows that arrived before were handed over, the others are not rows.
    """
    if not tasks:
        return
    futures = client.map(fn, list(tasks), key=[f'pjm-run-{t.id}-{t.index}' for t in tasks], pure=False)
    by_key = {f.key: t for f, t in zip(futures, tasks)}
    arrived: queue.Queue[Any] = queue.Queue()
    for future in futures:
        future.add_done_callback(arrived.put)
    handled: set[str] = set()
    idle_since: float | None = None
    try:
        while (left := len(futures) - len(handled)) > 0:
            try:
                future = arrived.get(timeout=_POLL_S)
            except queue.Empty:
                idle_since = _check_workers(client, idle_since, worker_timeout_s, left)
                continue
            if future.key in handled:  # a lost result computed again calls back again
                continue
            row = _row_of(future, by_key[future.key], left, len(tasks))
            if row is None:  # its result was on a worker that is gone: the scheduler computes it again
                idle_since = _check_workers(client, idle_since, worker_timeout_s, left)
                arrived.put(future)
                continue
            handled.add(future.key)
            on_row(row)
    finally:
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])


def _check_workers(client: Any, idle_since: float | None, timeout_s: float, left: int) -> float | None:
    """When the cluster first had no worker (``None``: it has some); raises after ``timeout_s``."""
    if _has_workers(client):
        return None
    now = time.monotonic()
    if idle_since is not None and now - idle_since > timeout_s:
        raise ExecutorError(f'the Dask cluster has had no worker for {timeout_s:g} s with {left} run(s) pending; '
                            f'the finished runs are kept: start workers and rerun the same command to continue')
    return now if idle_since is None else idle_since


def _row_of(future: Any, task: RunTask, left: int, total: int) -> dict[str, Any] | None:
    """The row of a done future; ``None`` when its result is not back within :data:`_POLL_S` (it
    was held by a worker that died after the run: the scheduler computes it again, or the worker
    check stops the sweep), so fetching a result never blocks the worker check."""
    try:
        return future.result(timeout=_POLL_S)
    except Exception as exc:
        if future.status == 'error':  # the run raised, or took its worker down (KilledWorker)
            return _error_row(task, exc)
        if isinstance(exc, TimeoutError):
            return None
        lost = isinstance(exc, OSError) or 'connection-lost' in str(exc)  # CommClosedError is an OSError
        reason = 'the connection was lost' if lost else 'its runs were cancelled'
        raise ExecutorError(f'lost the Dask scheduler ({reason}) with {left} of {total} run(s) unfinished; the '
                            f'finished runs are kept: rerun the same command to continue') from None


def _error_row(task: RunTask, exc: BaseException) -> dict[str, Any]:
    """The row of a run that failed on the cluster (run again on the next invocation)."""
    return {'id': task.id, 'index': task.index, 'scenario': task.scenario, 'case': task.case,
            **dict(task.tags), **dict(task.assignments), 'success': False,
            'error': ' '.join(f'executor: {type(exc).__name__}: {exc}'.split()), 'refused_by': None}
