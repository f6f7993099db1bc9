"""`make bench`: run every benchmark, print one table and write it as JSON.

Each row is a figure against a baseline measured in the same run, with its budget (issue 13);
absolute numbers on a shared machine are only indicative, the ratios are what counts.

    .venv/bin/python benchmarks/run_all.py [--out benchmarks/results.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

from _rows import table

HERE = Path(__file__).resolve().parent


def main() -> int:
    """Run bench_*.py one after the other, each in its own process."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', type=Path, default=HERE / 'results.json', help='JSON file to write')
    args = parser.parse_args()
    rows: list[dict[str, object]] = []
    failed = []
    for script in sorted(HERE.glob('bench_*.py')):
        print(f'running {script.name} ...', file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, str(script), '--json'], capture_output=True, text=True)
        lines = [line for line in proc.stdout.splitlines() if line.startswith('[')]
        if proc.returncode or not lines:
            failed.append(script.name)
            print(proc.stderr[-2000:], file=sys.stderr)
            continue
        rows += json.loads(lines[-1])
    machine = {'python': platform.python_version(), 'machine': platform.machine(),
               'processor': platform.processor(), 'cpus': __import__('os').cpu_count(),
               'date': time.strftime('%Y-%m-%d %H:%M')}
    print(f"machine: {machine['machine']}, {machine['cpus']} CPUs, Python {machine['python']}")
    print(table(rows))
    args.out.write_text(json.dumps({'machine': machine, 'rows': rows, 'failed': failed}, indent=2) + '\n')
    print(f'written: {args.out}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
