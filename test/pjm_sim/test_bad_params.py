"""A fuzz corpus of bad parameter files: `pjm run` refuses each with one line, writing nothing.

The small textual files are in data/bad_params/; the big, deep and binary ones are made here.
The limits are those of :func:`pjm_control.param_spec.limits_text`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from pjm_control.param_spec import MAX_DEPTH, MAX_FILE_BYTES, MAX_ITEMS
from pjm_sim.cli import main

CORPUS = Path(__file__).parent / 'data' / 'bad_params'
PJM = [sys.executable, '-m', 'pjm_sim.cli']
HANG_TIMEOUT_S = 120.0  # a guard against a hang, not a speed limit
MAX_LINE = 300
SECTION = 'pjm_controller:\n  ros__parameters:\n'


def _text(body: str) -> Callable[[Path], Path]:
    def make(path: Path) -> Path:
        path.write_text(body)
        return path
    return make


def _bytes(data: bytes) -> Callable[[Path], Path]:
    def make(path: Path) -> Path:
        path.write_bytes(data)
        return path
    return make


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _directory(path: Path) -> Path:
    path.mkdir()
    return path


# name -> (maker, words the error line must contain)
GENERATED: dict[str, tuple[Callable[[Path], Path], str]] = {
    'non_utf8': (_bytes(SECTION.encode() + b'    frame_id: caf\xe9\n'), ':3: not UTF-8 text (byte 0xe9)'),
    'utf16_bom': (_bytes((SECTION + '    mu: 1.0\n').encode('utf-16')), 'UTF-16 or UTF-32'),
    'binary': (_bytes(bytes(range(256)) * 8), 'NUL byte'),
    'deep_nesting': (_text('a: ' + '[' * 200_000), f'nested deeper than {MAX_DEPTH}'),
    'deep_block_nesting': (_text(''.join(f'{" " * i}k{i}:\n' for i in range(40))), 'nested deeper'),
    'huge_integer': (_text(SECTION + '    mu: 1' + '0' * 5000 + '\n'), 'outside int64'),
    'integer_2_64': (_text(SECTION + f'    init_seed: {2 ** 64}\n'), 'outside int64'),
    'big_file_20MB': (_text(SECTION + '    init_b0: [' + '0.0, ' * 4_000_000 + '0.0]\n'), 'KiB'),
    'just_over_the_limit': (_bytes(b'#' * (MAX_FILE_BYTES + 1)), 'KiB'),
    'frame_id_10MB': (_text(f'pjm_sim:\n  ros__parameters:\n    frame_id: {"f" * 10_000_000}\n'), 'KiB'),
    'frame_id_200k': (_text(f'pjm_sim:\n  ros__parameters:\n    frame_id: {"f" * 200_000}\n'),
                      'expected at most 256 characters'),
    'array_too_long': (_text(SECTION + f'    init_b0: [{", ".join(["0.0"] * (MAX_ITEMS + 1))}]\n'),
                       f'at most {MAX_ITEMS} values'),
    'fifo': (_fifo, 'not a regular file'),
    'directory': (_directory, 'not a regular file'),
    'missing': (lambda path: path, 'cannot read parameter file'),
}
SPECIAL = {'dev_zero': Path('/dev/zero')}
# The ones run as real processes (the rest through main(), the same code without the start-up cost).
SUBPROCESS = ('non_utf8', 'utf16_bom', 'binary', 'deep_nesting', 'huge_integer', 'big_file_20MB',
              'frame_id_10MB', 'fifo', 'dev_zero', 'billion_laughs.yaml', 'init_seed_2_65.yaml',
              'duplicate_key.yaml', 'int_and_str_keys.yaml')


def _assert_one_line(code: int, stderr: str, out: Path, words: str = '') -> None:
    lines = stderr.strip().splitlines()
    assert code == 2, stderr[:1000]
    assert len(lines) == 1 and lines[0].startswith('pjm: error: '), stderr[:1000]
    assert 'Traceback' not in stderr and len(lines[0]) <= MAX_LINE, lines[0][:1000]
    assert words in lines[0]
    assert not out.exists()


def _corpus() -> list[str]:
    return sorted(p.name for p in CORPUS.glob('*.yaml'))


def _file(tmp_path: Path, name: str) -> tuple[Path, str]:
    if name in SPECIAL:
        return SPECIAL[name], 'not a regular file'
    if name in GENERATED:
        maker, words = GENERATED[name]
        return maker(tmp_path / f'{name}.yaml'), words
    return CORPUS / name, ''


def test_the_corpus_is_there():
    assert len(_corpus()) >= 40


@pytest.mark.parametrize('name', [n for n in [*_corpus(), *GENERATED] if n not in SUBPROCESS])
def test_bad_file_in_process(tmp_path, capsys, name):
    path, words = _file(tmp_path, name)
    out = tmp_path / 'run'
    code = main(['run', 'regulation', '--engine', 'core', '--duration', '0.05', '--params', str(path),
                 '--out', str(out)])
    _assert_one_line(code, capsys.readouterr().err, out, words)


@pytest.mark.parametrize('name', SUBPROCESS)
def test_bad_file_in_a_process(tmp_path, name):
    path, words = _file(tmp_path, name)
    out = tmp_path / 'run'
    res = subprocess.run([*PJM, 'run', 'regulation', '--engine', 'core', '--params', str(path), '--out', str(out)],
                         capture_output=True, text=True, timeout=HANG_TIMEOUT_S)
    _assert_one_line(res.returncode, res.stderr, out, words)
    assert res.stdout == ''


@pytest.mark.parametrize('args', [
    ['--params', str(CORPUS / 'init_seed_2_65.yaml')],
    ['--params', str(CORPUS / 'invalid_topic.yaml')],
    ['--params', str(CORPUS / 'topics_without_report_inputs.yaml')],
    ['--seed', str(2 ** 65)],
    ['--duration', '1e9'],
])
def test_ros_engine_refusal_leaves_out_as_it_was(tmp_path, args):
    out = tmp_path / 'run'
    out.mkdir()  # an empty folder stays empty
    res = subprocess.run([*PJM, 'run', 'regulation', '--engine', 'ros', *args, '--out', str(out)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr[:1000]
    assert 'Traceback' not in res.stderr and list(out.iterdir()) == []
