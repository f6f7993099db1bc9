"""The benchmarks of `make bench` run and give well-formed rows (tiny sizes; nothing about speed)."""

from __future__ import annotations

import importlib
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / 'benchmarks'

CASES = {
    'bench_core.py': (['--duration', '0.3'], ['core engine with bag, physics time (stepSimulation)',
                                              'sweep run (no bag kept), physics time']),
    'bench_engines.py': (['--duration', '0.3'], ['ros engine (EventsExecutor), wall time per step']),
    'bench_recorder.py': (['--duration', '0.3', '--repeats', '1'], ['recorder BagWriter.write_raw, messages/s']),
    'bench_memory.py': (['--short', '0.2', '--long', '0.4', '--engines', 'core'],
                        ['core engine, peak RSS growth per step', 'pjm report on a 0.4 s bag, wall time']),
    'bench_realtime.py': (['--duration', '0.5', '--warmup', '1.5', '--rates', '100'],
                          ['four processes, realtime 100 Hz, p99 period jitter',
                           'composed graph (events executor), realtime 100 Hz, periods served',
                           'composed graph (events executor), realtime 100 Hz, p99 period jitter']),
    'bench_controller_node.py': (['--duration', '0.3', '--warmup', '0.2', '--rates', '250'],
                                 ['controller node alone at 250 Hz, states answered',
                                  'controller node alone at 250 Hz, p99 state-to-command latency']),
    'bench_flood.py': (['--duration', '0.5', '--warmup', '0.5', '--flood-rate', '200'],
                       ['reference flood, control steps served']),
}
NO_INTERVAL = ('p99 period jitter', 'p99 state-to-command latency')
"""Rows a tiny window may leave without a figure (no interval, no answered state on a loaded machine)."""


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
        if not str(row['name']).endswith(NO_INTERVAL):
            assert math.isfinite(row['figure']) and row['figure'] >= 0, row


def test_every_benchmark_script_is_covered() -> None:
    scripts = {p.name for p in BENCH.glob('bench_*.py')}
    assert scripts - {'bench_controller.py', 'bench_plant.py', 'bench_sweep.py'} == set(CASES)


def _bench_module(name: str, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(BENCH))
    return importlib.import_module(name)


def test_realtime_served_counts_the_periods_of_the_window(monkeypatch: pytest.MonkeyPatch) -> None:
    """A starved simulator that ticks at half the rate serves half the periods, although it answers
    every state it sends."""
    bench = _bench_module('bench_realtime', monkeypatch)
    ts = 0.01
    states = {k * 20_000_000: 2 * k * ts for k in range(50)}  # 50 states in 1 s at 100 Hz
    commands = {s: t + 0.001 for s, t in states.items()}
    m = bench.figures(states, commands, ts=ts, wall=1.0)
    assert m['answered'] == 1.0 and m['served'] == pytest.approx(0.5)
    assert m['jitter_p99_s'] == pytest.approx(ts) and m['latency_p50_s'] == pytest.approx(0.001)


def test_controller_latency_pairs_each_command_with_its_step(monkeypatch: pytest.MonkeyPatch) -> None:
    bench = _bench_module('bench_controller_node', monkeypatch)
    sent = {k: k * 1e-3 for k in range(10)}
    errors = [(k, k * 1e-3 + 4e-4) for k in range(10) if k != 3]  # state 3 never answered
    commands = [k * 1e-3 + 2e-4 for k in range(10) if k != 3]
    m = bench.figures(sent, errors, commands, ts=1e-3, wall=0.01)
    assert m['unpaired'] == 0 and m['answered'] == pytest.approx(0.9)
    assert m['latency_max_s'] == pytest.approx(2e-4)
    cut = bench.figures(sent, errors, commands[:-1], ts=1e-3, wall=0.01)  # the last command still in flight
    assert cut['unpaired'] == 1 and cut['latency_max_s'] == pytest.approx(4e-4)  # its /pjm/error stands in
    early = bench.figures({k: t for k, t in sent.items() if k >= 5}, errors, commands, ts=1e-3, wall=0.005)
    assert early['answered'] == 1.0 and early['latency_max_s'] == pytest.approx(2e-4)  # sent before the window


def _alive(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state not in ('Z', 'X')


@pytest.mark.skipif(not Path('/proc/self/stat').exists(), reason='needs /proc (Linux)')
def test_a_spawned_child_dies_with_a_killed_benchmark() -> None:
    """_realtime.spawn: a benchmark killed by SIGKILL (a timeout) leaves no child process behind."""
    script = (f'import sys, time; sys.path.insert(0, {str(BENCH)!r}); from _realtime import spawn; '
              f'p = spawn(["sleep", "600"]); print(p.pid, flush=True); time.sleep(600)')
    parent = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        deadline = time.monotonic() + 60
        while not Path(f'/proc/{child}/cmdline').read_bytes().startswith(b'sleep'):  # the launcher exec'd it
            assert time.monotonic() < deadline and _alive(child)
            time.sleep(0.02)
        parent.kill()
        parent.wait(timeout=30)
        while _alive(child):  # positive end: the kernel's SIGKILL (PR_SET_PDEATHSIG) took it
            assert time.monotonic() < deadline, f'child {child} outlived its killed benchmark'
            time.sleep(0.02)
    finally:
        if parent.poll() is None:
            parent.kill()
