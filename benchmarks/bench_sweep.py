"""Benchmark: sweep throughput on Dask -- runs per second with N workers against one worker.

Runs the same sweep (default 24 regulation runs of 2 s sim time) on a LocalCluster of 1 and of N
single-threaded workers and prints runs/s and the ratio (cluster start-up excluded). With
``--identity R`` it also runs an R-run sweep on a LocalCluster and on a separately started
``dask scheduler`` + N ``dask worker`` processes (127.0.0.1) and checks the rows are bit-identical
apart from wall time.

    .venv/bin/python benchmarks/bench_sweep.py [--runs 24] [--duration 2.0] [--workers 2] [--identity 200]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from _rows import Row, emit

from pjm_sim.sweep.driver import run_tasks
from pjm_sim.sweep.executor import dask_client
from pjm_sim.sweep.results import ResultStore
from pjm_sim.sweep.runner import NONDETERMINISTIC
from pjm_sim.sweep.spec import expand, parse_spec


def _spec(runs: int, duration: float):
    return parse_spec({'duration': duration, 'sample': {'method': 'lhs', 'n': runs, 'seed': 0, 'axes': {
        'goal_offset[0]': [-0.4, 0.4], 'goal_offset[1]': [-0.4, 0.4], 'mu': [0.5, 2.0]}}})


def _sweep(tasks, out: Path, **cluster) -> tuple[pd.DataFrame, float]:
    with dask_client(**cluster) as client:
        client.wait_for_workers(cluster.get('workers') or 1)
        t0 = time.perf_counter()
        outcome = run_tasks(client, tasks, ResultStore(out, identity=[t.id for t in tasks]), label=out.name)
        return outcome.table, time.perf_counter() - t0


def _identity(runs: int, duration: float, workers: int, tmp: Path) -> dict:
    tasks = expand(_spec(runs, duration))
    local, t_local = _sweep(tasks, tmp / 'local', workers=workers)
    file = tmp / 'scheduler.json'
    dask = str(Path(sys.executable).parent / 'dask')
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                               '--scheduler-file', str(file)], start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        procs += [subprocess.Popen([dask, 'worker', '--scheduler-file', str(file), '--nthreads', '1', '--host',
                                    '127.0.0.1', '--no-dashboard'], start_new_session=True,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(workers)]
        address = json.loads(file.read_text())['address']
        with dask_client(scheduler=address) as client:
            client.wait_for_workers(workers)
        remote, t_remote = _sweep(tasks, tmp / 'remote', scheduler=address)
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            proc.wait(timeout=60)
    a, b = (t.drop(columns=list(NONDETERMINISTIC)) for t in (local, remote))
    return {'identity_runs': len(a), 'identical_apart_from_wall_time': bool(a.equals(b)) and len(a) == runs,
            'local_s': t_local, 'scheduler_s': t_remote}


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=24)
    parser.add_argument('--duration', type=float, default=2.0)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--identity', type=int, default=0, metavar='R')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    tasks = expand(_spec(args.runs, args.duration))
    with tempfile.TemporaryDirectory() as tmp:
        _, t1 = _sweep(tasks, Path(tmp) / 'one', workers=1)
        _, tn = _sweep(tasks, Path(tmp) / 'many', workers=args.workers)
        out = {'runs': args.runs, 'duration_s': args.duration, 'workers': args.workers,
               'runs_per_s_1': args.runs / t1, f'runs_per_s_{args.workers}': args.runs / tn, 'ratio': t1 / tn}
        if args.identity:
            out.update(_identity(args.identity, args.duration, args.workers, Path(tmp)))
    if args.json:  # the row of `make bench` (run_all.py)
        emit([Row(f'sweep, runs/s with {args.workers} workers', out[f'runs_per_s_{args.workers}'], 'runs/s',
                  '1 worker', out['runs_per_s_1'], 0.8 * args.workers, higher_is_better=True,
                  note=f"{args.runs} regulation runs of {args.duration:g} s, no bag kept")], as_json=True)
        return
    print('| workers | runs/s |')
    print('|---|---|')
    print(f"| 1 | {out['runs_per_s_1']:.2f} |")
    print(f"| {args.workers} | {out[f'runs_per_s_{args.workers}']:.2f} |")
    print(f"ratio {args.workers} workers / 1: {out['ratio']:.2f} (target >= {0.8 * args.workers:.1f})")
    if args.identity:
        print(f"{out['identity_runs']}-run sweep, LocalCluster {out['local_s']:.0f} s vs scheduler + "
              f"{args.workers} workers {out['scheduler_s']:.0f} s: identical apart from wall time: "
              f"{out['identical_apart_from_wall_time']}")


if __name__ == '__main__':
    main()
