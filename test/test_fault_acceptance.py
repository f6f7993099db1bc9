"""Acceptance check of issue 19: hostile input to the `pjm` CLI, run as a user runs it.

Every case runs ``pjm`` in a subprocess (a short regulation run recorded once for the module is
the clean reference) and must end in one of three outcomes: the same report as the clean run,
refused with exactly one ``pjm: error:`` line, or a report with a ``pjm: note:`` naming the
problem. Never a traceback or a hang, and nothing written outside the case's out folder (the one
documented exception: ``pjm report`` recovers a damaged bag into ``<bag>-recovered`` beside it).
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

PJM = [sys.executable, '-m', 'pjm_sim.cli']
WALL = {'wall_time_s', 'real_time_factor'}
"""report.json keys that differ between two reports of the same bag."""


@dataclass
class Case:
    """One hostile invocation: its arguments, the folder it may write, and the words a note must name."""

    label: str
    args: list[str]
    out: Path
    names: tuple[str, ...] = ()
    may_write: tuple[Path, ...] = field(default_factory=tuple)


@dataclass
class Workspace:
    """The module's folder: the clean run, the cases' inputs, and a deep, empty working directory."""

    root: Path
    clean: Path
    cwd: Path


def _pjm(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PJM, *args], cwd=cwd, capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL)


@pytest.fixture(scope='module')
def ws(tmp_path_factory: pytest.TempPathFactory) -> Workspace:
    root = tmp_path_factory.mktemp('acceptance')
    cwd = root / 'cwd' / 'a' / 'b' / 'c'
    cwd.mkdir(parents=True)
    proc = _pjm(['run', 'regulation', '--engine', 'core', '--duration', '0.3', '--out', str(root / 'clean')], cwd)
    assert proc.returncode == 0, proc.stderr
    return Workspace(root, root / 'clean', cwd)


def _report(path: Path) -> dict[str, object]:
    return {k: v for k, v in json.loads((path / 'report.json').read_text()).items() if k not in WALL}


def _outcome(case: Case, proc: subprocess.CompletedProcess[str], clean: dict[str, object]) -> str:
    """'same', 'refused' or 'noted', or what is wrong (starting with 'BAD')."""
    err = proc.stderr.strip().splitlines()
    if 'Traceback' in proc.stderr:
        return f'BAD traceback: {proc.stderr[-1500:]}'
    if proc.returncode != 0:
        one = len(err) == 1 and err[0].startswith('pjm: error: ')
        return 'refused' if one else f'BAD refusal of {len(err)} lines: {err[:6]}'
    notes = [line for line in err if line.startswith('pjm: note: ')]
    if notes:
        named = any(name in line for line in notes for name in case.names)
        return 'noted' if named else f'BAD notes that name nothing: {notes}'
    return 'same' if _report(case.out) == clean else 'BAD a different report without a note'


def _spec_cases(ws: Workspace) -> list[Case]:
    base = 'scenarios: [regulation]\nduration: 0.2\n'
    texts: dict[str, bytes] = {
        'duplicate grid key': f'name: dup\n{base}grid:\n  mu: [1.0, 2.0]\n  mu: [3.0]\n'.encode(),
        'duplicate top-level key': f'name: dup\nname: dup2\n{base}grid:\n  mu: [1.0]\n'.encode(),
        'NUL in name': f'name: "a\\0b"\n{base}grid:\n  mu: [1.0]\n'.encode(),
        'invalid UTF-8': b'name: \xff\xfe\n' + base.encode() + b'grid:\n  mu: [1.0]\n',
        'huge grid': (f'name: huge\n{base}grid:\n' + ''.join(
            f'  init_d0[{i}]: {{range: [-0.1, 0.1, 1000]}}\n' for i in range(4))).encode(),
        'name leaving the out folder': f'name: x/../../../../../escaped\n{base}grid:\n  mu: [1.0]\n'.encode(),
        'duration 1e6': b'name: long\nscenarios: [regulation]\nduration: 1.0e+6\ngrid:\n  mu: [1.0]\n',
        'a case and the grid set mu': (f'name: both\n{base}cases: [{{label: a, mu: 1.0}}, {{label: b, mu: 2.0}}]\n'
                                       'grid:\n  mu: [3.0]\n').encode(),
    }
    cases = []
    for i, (label, text) in enumerate(texts.items()):
        spec = ws.root / f'spec{i}.yaml'
        spec.write_bytes(text)
        out = ws.root / f'sweep{i}'
        cases.append(Case(f'spec: {label}', ['sweep', str(spec), '--workers', '1', '--out', str(out)], out))
    fifo = ws.root / 'fifo.yaml'
    os.mkfifo(fifo)
    cases.append(Case('spec: a FIFO', ['sweep', str(fifo), '--workers', '1', '--out', str(ws.root / 'sweep-fifo')],
                      ws.root / 'sweep-fifo'))
    # no --out: the default runs/sweep-<name> under the working directory must not escape it either
    cases.append(Case('spec: escaping name, default out', ['sweep', str(ws.root / 'spec5.yaml'), '--workers', '1'],
                      ws.cwd / 'runs'))
    return cases


def _params_cases(ws: Workspace) -> list[Case]:
    texts = {
        'duplicate key': 'pjm_controller:\n  ros__parameters:\n    mu: 1.0\n    mu: 2.0\n',
        'unknown key': 'pjm_controller:\n  ros__parameters:\n    muu: 1.0\n',
        'wrong type': 'pjm_controller:\n  ros__parameters:\n    mu: fast\n',
        'not a mapping': '- 1\n- 2\n',
    }
    cases = []
    for i, (label, text) in enumerate(texts.items()):
        params = ws.root / f'params{i}.yaml'
        params.write_text(text)
        out = ws.root / f'run{i}'
        cases.append(Case(f'params: {label}', ['run', 'regulation', '--engine', 'core', '--duration', '0.2',
                                               '--params', str(params), '--out', str(out)], out))
    return cases


def _damaged(ws: Workspace, label: str, damage: object) -> Path:
    bag = ws.root / label
    shutil.copytree(ws.clean / 'bag', bag)
    assert callable(damage)
    damage(bag)
    return bag


def _flip_storage(seed: int, bits: int = 10):
    def flip(bag: Path) -> None:
        rng, path = random.Random(seed), bag / 'bag.mcap'
        data = bytearray(path.read_bytes())
        for _ in range(bits):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(data))
    return flip


def _flip_metadata(*, seed: int | None = None, digit_of: bytes | None = None):
    def flip(bag: Path) -> None:
        path = bag / 'metadata.yaml'
        data = bytearray(path.read_bytes())
        if digit_of is not None:
            data[data.index(digit_of) + len(digit_of) - 1] ^= 1  # a digit that still parses: 6 -> 7
        else:
            rng = random.Random(seed)
            for _ in range(3):
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(data))
    return flip


def _truncate(fraction: float):
    def cut(bag: Path) -> None:
        path = bag / 'bag.mcap'
        data = path.read_bytes()
        path.write_bytes(data[:int(fraction * len(data))])
    return cut


def _bag_cases(ws: Workspace) -> list[Case]:
    damages = {f'storage-flip{seed}': _flip_storage(seed) for seed in (1, 2)}
    damages |= {'metadata-digit': _flip_metadata(digit_of=b'0.5726'), 'metadata-flip6': _flip_metadata(seed=6),
                'truncated-70': _truncate(0.7)}
    cases = []
    for label, damage in damages.items():
        bag = _damaged(ws, label, damage)
        out = ws.root / f'{label}-out'
        cases.append(Case(f'bag: {label}', ['report', str(bag), '--out', str(out)], out,
                          names=(str(bag), 'metadata.yaml'), may_write=(Path(f'{bag}-recovered'),)))
    return cases


def _inputs(ws: Workspace) -> set[Path]:
    return set(ws.root.iterdir())


def test_every_hostile_input_is_same_refused_or_noted(ws: Workspace) -> None:
    clean = _report(ws.clean)
    cases = _spec_cases(ws) + _params_cases(ws) + _bag_cases(ws)
    before = _inputs(ws)
    with ThreadPoolExecutor(max_workers=3) as pool:
        procs = list(pool.map(lambda c: _pjm(c.args, ws.cwd), cases))
    outcomes = {case.label: _outcome(case, proc, clean) for case, proc in zip(cases, procs)}
    bad = {label: got for label, got in outcomes.items() if got.startswith('BAD')}
    assert not bad, bad
    # nothing outside the out folders: no new entry beside the inputs, none in the working directory
    allowed = {c.out for c in cases} | {p for c in cases for p in c.may_write}
    assert _inputs(ws) - before <= allowed, sorted(map(str, _inputs(ws) - before - allowed))
    assert not any((ws.root / 'cwd').rglob('escaped*')) and not list(ws.root.parent.glob('escaped*'))
    assert sorted(p.name for p in ws.cwd.iterdir()) in ([], ['runs'])
    for case, proc in zip(cases, procs):
        if proc.returncode != 0:
            assert not case.out.exists() or not any(case.out.iterdir()), (case.label, 'half-written')
    spec_and_params = {k: v for k, v in outcomes.items() if not k.startswith('bag: ')}
    assert set(spec_and_params.values()) == {'refused'}, spec_and_params
    assert outcomes['bag: metadata-digit'] == 'noted' and outcomes['bag: truncated-70'] == 'noted', outcomes


def test_a_foreign_part_file_is_refused_in_one_line(ws: Workspace) -> None:
    from pjm_sim.sweep.results import ResultStore

    spec = ws.root / 'tiny.yaml'
    spec.write_text(yaml.safe_dump({'name': 'tiny', 'scenarios': ['regulation'], 'duration': 0.1,
                                    'grid': {'mu': [1.0]}}))
    out = ws.root / 'tiny-sweep'
    first = _pjm(['sweep', str(spec), '--workers', '1', '--out', str(out)], ws.cwd)
    assert first.returncode == 0, first.stderr[-3000:]
    other = ResultStore(ws.root / 'other-sweep', identity=['x01'], batch=1)
    other.add({'id': 'x01', 'index': 0, 'error': None, 'value': 1.0})
    other.flush()
    foreign = sorted((ws.root / 'other-sweep' / 'results').glob('part-*.parquet'))[0]
    shutil.copy(foreign, out / 'results' / foreign.name)
    again = _pjm(['sweep', str(spec), '--workers', '1', '--out', str(out)], ws.cwd)
    err = again.stderr.strip().splitlines()
    assert again.returncode != 0 and 'Traceback' not in again.stderr, again.stderr[-3000:]
    assert len(err) == 1 and err[0].startswith('pjm: error: ') and 'belongs to another sweep' in err[0], err
    assert (out / 'results' / foreign.name).exists()  # refused, not moved or deleted
