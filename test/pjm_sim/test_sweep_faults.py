"""Sweep faults (issue 19, part 2): damaged and foreign part files, bad --out / --scheduler, a
scheduler without workers, and a real `dask scheduler` on 127.0.0.1 killed mid-sweep."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from pjm_sim.cli import main
from pjm_sim.extras import sweep_extra_hint

if (_MISSING := sweep_extra_hint('test_sweep_faults.py')) is not None:
    pytest.skip(_MISSING, allow_module_level=True)
import pandas as pd  # only once the sweep extra is known to be there

from pjm_sim.sweep import executor
from pjm_sim.sweep.executor import ExecutorError, dask_client, execute
from pjm_sim.sweep.results import DAMAGED, ResultStore, StoreError
from pjm_sim.sweep.spec import expand, parse_spec

PJM = [sys.executable, '-m', 'pjm_sim.cli']
DASK = str(Path(sys.executable).parent / 'dask')
IDS = [f'run{i:02d}' for i in range(6)]
"""Run ids of the store tests (the last two digits are the index)."""


def _rows(store: ResultStore, ids: list[str]) -> None:
    for run in ids:
        store.add({'id': run, 'index': int(run[-2:]), 'error': None, 'value': 1.0})
    store.flush()


def _store(root: Path, notes: io.StringIO | None = None, ids: list[str] = IDS) -> ResultStore:
    return ResultStore(root, identity=ids, batch=2, notes=notes or io.StringIO())


def _parts(root: Path) -> list[Path]:
    return sorted((root / 'results').glob('part-*.parquet'))


def test_parts_carry_a_checksum_and_the_sweep_identity(tmp_path):
    store = _store(tmp_path / 'a')
    _rows(store, IDS)
    parts = _parts(tmp_path / 'a')
    assert len(parts) == 3 and store.done_ids() == set(IDS)
    import pyarrow.parquet as pq

    assert pq.read_schema(parts[0]).metadata[b'pjm_sweep'].decode() == store.identity
    assert json.loads((tmp_path / 'a' / 'spec.json').read_text())['sweep'] == store.identity


@pytest.mark.parametrize('damage', ['truncate', 'empty', 'garbage', 'flip'])
def test_a_damaged_part_is_set_aside_named_and_its_runs_run_again(tmp_path, damage):
    root = tmp_path / 'sweep'
    _rows(_store(root), IDS)
    victim = _parts(root)[1]
    data = victim.read_bytes()
    victim.write_bytes({'truncate': data[:len(data) // 2], 'empty': b'', 'garbage': os.urandom(len(data)),
                        'flip': data[:100] + bytes([data[100] ^ 1]) + data[101:]}[damage])
    notes = io.StringIO()
    store = _store(root, notes)
    text = notes.getvalue().strip().splitlines()
    assert len(text) == 1 and str(victim) in text[0] and 'damaged' in text[0] and 'run again' in text[0]
    assert (root / DAMAGED / victim.name).exists() and not victim.exists()
    assert store.done_ids() == set(IDS) - {'run02', 'run03'}
    _rows(store, ['run02', 'run03'])
    assert list(store.consolidate()['id']) == IDS


def test_a_file_that_is_not_a_part_is_set_aside_too(tmp_path):
    root = tmp_path / 'sweep'
    _rows(_store(root), IDS[:2])
    (root / 'results' / 'part-garbage.parquet').write_bytes(b'not parquet')
    notes = io.StringIO()
    assert _store(root, notes).done_ids() == set(IDS[:2])
    assert 'part-garbage.parquet is damaged' in notes.getvalue()


def test_a_part_of_another_sweep_is_refused(tmp_path):
    root, other = tmp_path / 'sweep', tmp_path / 'other'
    _rows(_store(root), IDS[:2])
    _rows(_store(other, ids=['x01', 'x02']), ['x01', 'x02'])
    foreign = _parts(other)[0]
    shutil.copy(foreign, root / 'results' / foreign.name)
    with pytest.raises(StoreError) as info:
        _store(root)
    assert f'{foreign.name} belongs to another sweep' in str(info.value) and '\n' not in str(info.value)
    assert (root / 'results' / foreign.name).exists()  # refused, not moved


def test_a_part_without_checksum_is_kept_only_if_it_holds_this_sweeps_runs(tmp_path):
    root = tmp_path / 'sweep'
    _store(root).consolidate()
    legacy = root / 'results' / f'part-{time.time_ns():020d}-1.parquet'
    pd.DataFrame({'id': ['run00'], 'index': [0], 'error': [None]}).to_parquet(legacy)
    assert _store(root).done_ids() == {'run00'}
    pd.DataFrame({'id': ['zz'], 'index': [0], 'error': [None]}).to_parquet(legacy)
    with pytest.raises(StoreError, match='belongs to another sweep'):
        _store(root)


def _spec(path: Path, doc: dict) -> Path:
    path.write_text(yaml.safe_dump(doc))
    return path


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pjm: error: ') and 'Traceback' not in err[0], err
    return err[0]


def test_out_that_is_a_file_is_one_line(tmp_path, capsys):
    spec = _spec(tmp_path / 's.yaml', {'duration': 0.2, 'grid': {'mu': [1.0]}})
    (tmp_path / 'file').write_text('x')
    assert main(['sweep', str(spec), '--out', str(tmp_path / 'file'), '--workers', '1']) == 2
    assert 'is a file, not a folder' in _one_error_line(capsys)
    assert main(['sweep', str(spec), '--out', str(tmp_path / 'file' / 'sub'), '--workers', '1']) == 2
    assert 'which is a file' in _one_error_line(capsys)


@pytest.mark.parametrize('argv, words', [
    (['--workers', '0'], '--workers 0: give at least 1'),
    (['--scheduler', 'garbage'], '--scheduler garbage: not a scheduler address'),
    (['--scheduler', ''], "--scheduler '': give an address"),
    (['--scheduler', 'tcp://127.0.0.1:1'], '--scheduler tcp://127.0.0.1:1: cannot connect'),
])
def test_a_cluster_that_cannot_start_leaves_nothing_behind(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.setattr(executor, 'CONNECT_TIMEOUT_S', 1.0)
    spec = _spec(tmp_path / 's.yaml', {'duration': 0.2, 'grid': {'mu': [1.0]}})
    out = tmp_path / 'out'
    assert main(['sweep', str(spec), '--out', str(out), *argv]) == 2
    assert words in _one_error_line(capsys)
    assert not out.exists()


def _wait(predicate, what: str, deadline_s: float = 60.0) -> None:
    deadline = time.monotonic() + deadline_s
    while not predicate():
        assert time.monotonic() < deadline, f'{what} within {deadline_s} s'
        time.sleep(0.05)


class Cluster:
    """A `dask scheduler` and workers on 127.0.0.1, each in its own session (killed at the end)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.file = root / f'scheduler-{time.time_ns()}.json'
        self.procs: list[subprocess.Popen[bytes]] = []
        self.scheduler = self._start('scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                                     '--scheduler-file', str(self.file))
        _wait(self.file.exists, 'the scheduler wrote its file')
        self.address = json.loads(self.file.read_text())['address']

    def _start(self, *args: str) -> subprocess.Popen[bytes]:
        proc = subprocess.Popen([DASK, *args], start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        self.procs.append(proc)
        return proc

    def add_worker(self) -> None:
        """Start a worker and wait until the scheduler has it."""
        from dask.distributed import Client

        self._start('worker', self.address, '--nthreads', '1', '--host', '127.0.0.1', '--no-dashboard')
        with Client(self.address, timeout='30s') as client:
            client.wait_for_workers(1, timeout=120)

    def kill_workers(self) -> None:
        for proc in self.procs[1:]:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)

    def kill_scheduler(self) -> None:
        os.killpg(self.scheduler.pid, signal.SIGKILL)
        self.scheduler.wait(timeout=30)

    def close(self) -> None:
        for proc in self.procs:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for proc in self.procs:
            proc.wait(timeout=30)


@pytest.fixture
def cluster(tmp_path) -> Iterator[Cluster]:
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


def test_a_scheduler_without_workers_is_a_clear_error_after_a_timeout(cluster, tmp_path):
    with pytest.raises(ExecutorError) as info:
        with dask_client(scheduler=cluster.address, worker_timeout_s=1.0):
            pass
    assert str(info.value) == (f'--scheduler {cluster.address}: no worker joined within 1 s; start workers with '
                               f'`dask worker {cluster.address}`')


def test_a_cluster_left_without_workers_stops_the_sweep(cluster):
    cluster.add_worker()
    tasks = expand(parse_spec({'duration': 0.1, 'grid': {'mu': {'range': [0.5, 2.0, 6]}}}))
    rows: list[dict] = []

    def on_row(row: dict) -> None:
        rows.append(row)
        if len(rows) == 1:
            cluster.kill_workers()

    with dask_client(scheduler=cluster.address) as client:
        with pytest.raises(ExecutorError) as info:
            execute(client, tasks, on_row, worker_timeout_s=1.0)
    assert str(info.value).startswith('the Dask cluster has had no worker for 1 s with ') and len(rows) < 6
    assert all(row['error'] is None for row in rows)


def test_a_lost_scheduler_is_an_error_and_the_next_invocation_continues(cluster, tmp_path):
    doc = {'duration': 0.1, 'grid': {'mu': {'range': [0.5, 2.0, 6]}}}
    spec = _spec(tmp_path / 'lost.yaml', doc)
    out = tmp_path / 'out'
    cluster.add_worker()
    proc = subprocess.Popen([*PJM, 'sweep', str(spec), '--out', str(out), '--scheduler', cluster.address],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        lines = []
        for line in proc.stderr:  # the progress line of the first finished run is the sentinel
            lines.append(line)
            if ' done, ' in line:
                break
        assert any(' done, ' in line for line in lines), lines
        cluster.kill_scheduler()
        rest = proc.stderr.read()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = (''.join(lines) + rest).splitlines()
    assert proc.returncode == 2, err
    assert err[-1].startswith('pjm: error: lost the Dask scheduler') and 'rerun the same command' in err[-1], err
    assert not any('Traceback' in line for line in err), err
    kept = pd.concat([pd.read_parquet(p) for p in _parts(out)]) if _parts(out) else pd.DataFrame({'id': []})
    assert 1 <= len(kept) < 6 and not kept['error'].astype(str).str.startswith('executor:').any()
    fresh = Cluster(tmp_path)
    try:
        fresh.add_worker()
        assert main(['sweep', str(spec), '--out', str(out), '--scheduler', fresh.address]) == 0
    finally:
        fresh.close()
    table = pd.read_parquet(out / 'results.parquet')
    assert len(table) == 6 and table['id'].is_unique and table['error'].isna().all()
    assert set(kept['id']) <= set(table['id']) == {t.id for t in expand(parse_spec(doc, name='lost'))}


def test_a_damaged_part_of_a_real_sweep_is_run_again(tmp_path, capsys):
    spec = _spec(tmp_path / 'two.yaml', {'duration': 0.2, 'grid': {'mu': [1.0, 2.0]}})
    out = tmp_path / 'out'
    assert main(['sweep', str(spec), '--out', str(out), '--workers', '1']) == 0
    (part,) = _parts(out)
    part.write_bytes(part.read_bytes()[:50])
    capsys.readouterr()
    assert main(['sweep', str(spec), '--out', str(out), '--workers', '1']) == 0
    err = capsys.readouterr().err
    assert f'pjm: warning: {part} is damaged' in err and '2/2 done' in err
    assert len(pd.read_parquet(out / 'results.parquet')) == 2 and (out / DAMAGED / part.name).exists()
