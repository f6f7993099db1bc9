"""Run every benchmark in this folder and print their tables (`make bench`).

Benchmarks report ratios against baselines measured in the same run; absolute numbers on a
shared machine are only indicative.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    """Run bench_*.py one after the other."""
    status = 0
    for script in sorted(HERE.glob('bench_*.py')):
        print(f'## {script.stem}', flush=True)
        status |= subprocess.call([sys.executable, str(script)])
        print(flush=True)
    return status


if __name__ == '__main__':
    sys.exit(main())
