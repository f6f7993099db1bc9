"""`make bench`: run every benchmark, print one table and write it as JSON.

Each row is a figure against a baseline measured in the same run, with its budget (issue 13);
absolute numbers on a shared machine are only indicative, the ratios are what counts.

    .venv/bin/python benchmarks/run_all.py [--out benchmarks/results.json] [--full]

The default sizes keep the whole table within a few minutes (`make bench`); ``--full`` runs the
sizes issue 13 names: 20 s per rate of the realtime graphs, 10 s per rate of the controller alone, runs of
30 s and 300 s for the memory rows and `pjm report` (`make bench BENCH_ARGS=--full`, about 10 minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from _rows import table

HERE = Path(__file__).resolve().parent
FULL = {'bench_realtime.py': ['--duration', '20'], 'bench_controller_node.py': ['--duration', '10'],
        'bench_memory.py': ['--short', '30', '--long', '300']}
"""Arguments of ``--full`` per script (the quick defaults are each script's own)."""


def main() -> int:
    """Run bench_*.py one after the other, each in its own process."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', type=Path, default=HERE / 'results.json', help='JSON file to write')
    parser.add_argument('--full', action='store_true', help="the issue's sizes (20 s realtime, 30 s / 300 s runs)")
    parser.add_argument('--only', default='', metavar='NAMES',
                        help='comma-separated scripts to run, e.g. bench_core,bench_memory (default: all)')
    args = parser.parse_args()
    only = {name.removesuffix('.py') for name in args.only.split(',') if name}
    rows: list[dict[str, object]] = []
    failed = []
    for script in sorted(HERE.glob('bench_*.py')):
        if only and script.stem not in only:
            continue
        print(f'running {script.name} ...', file=sys.stderr, flush=True)
        started = time.perf_counter()
        extra = FULL.get(script.name, []) if args.full else []
        proc = subprocess.run([sys.executable, str(script), '--json', *extra], capture_output=True, text=True,
                              cwd=HERE)
        lines = [line for line in proc.stdout.splitlines() if line.startswith('[')]
        if proc.returncode or not lines:
            failed.append(script.name)
            print(proc.stderr[-2000:], file=sys.stderr)
            continue
        rows += json.loads(lines[-1])
        print(f'  {time.perf_counter() - started:.0f} s', file=sys.stderr, flush=True)
    machine = {'python': platform.python_version(), 'machine': platform.machine(),
               'processor': platform.processor(), 'cpus': os.cpu_count(),
               'date': time.strftime('%Y-%m-%d %H:%M'), 'load_average': os.getloadavg(),
               'full': args.full}
    print(f"machine: {machine['machine']}, {machine['cpus']} CPUs, Python {machine['python']}")
    print(table(rows))
    for row in rows:
        if row.get('note'):
            print(f"- {row['name']}: {row['note']}")
    args.out.write_text(json.dumps({'machine': machine, 'rows': rows, 'failed': failed}, indent=2) + '\n')
    print(f'written: {args.out}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
