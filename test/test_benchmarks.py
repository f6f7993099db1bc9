"""The benchmarks of `make bench` run and give well-formed rows (tiny sizes; nothing about speed)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / 'benchmarks'

CASES = {
    'bench_core.py': (['--duration', '0.3'], ['core engine, physics time (stepSimulation)']),
    'bench_engines.py': (['--duration', '0.3'], ['ros engine (EventsExecutor), wall time per step']),
    'bench_recorder.py': (['--duration', '0.3', '--repeats', '1'], ['recorder BagWriter.write_raw, messages/s']),
    'bench_memory.py': (['--short', '0.2', '--long', '0.4', '--engines', 'core'],
                        ['core engine, peak RSS growth per step', 'pjm report on a 0.4 s bag, wall time']),
    'bench_realtime.py': (['--duration', '0.5', '--warmup', '1.5', '--rates', '100'],
                          ['realtime 100 Hz, periods served', 'realtime 100 Hz, p99 period jitter']),
    'bench_flood.py': (['--duration', '0.5', '--warmup', '0.5', '--flood-rate', '200'],
                       ['reference flood, control steps served']),
}


def _rows(script: str, args: list[str]) -> list[dict[str, object]]:
    proc = subprocess.run([sys.executable, str(BENCH / script), '--json', *args], cwd=BENCH, capture_output=True,
                          text=True, timeout=240, env=os.environ.copy())
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.startswith('[')]
    assert lines, proc.stdout[-2000:]
    return json.loads(lines[-1])


@pytest.mark.parametrize('script', sorted(CASES))
def test_a_benchmark_gives_its_rows(script: str) -> None:
    args, names = CASES[script]
    rows = _rows(script, args)
    assert [r['name'] for r in rows] == names
    for row in rows:
        assert set(row) >= {'figure', 'baseline', 'ratio', 'budget', 'holds', 'unit', 'note'}
        assert isinstance(row['holds'], bool)
        assert isinstance(row['budget'], float) and row['budget'] > 0
        if row['name'] != 'realtime 100 Hz, p99 period jitter':  # no interval in a tiny window is possible
            assert math.isfinite(row['figure']) and row['figure'] >= 0, row


def test_every_benchmark_script_is_covered() -> None:
    scripts = {p.name for p in BENCH.glob('bench_*.py')}
    assert scripts - {'bench_controller.py', 'bench_plant.py', 'bench_sweep.py'} == set(CASES)
