"""The Makefile says before pip starts compiling pybullet, which has no wheel for Python 3.12."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# A python without pybullet whose sys.version_info is $FAKE_VERSION; the Makefile's own code runs.
FAKE_PYTHON = """#!/bin/sh
case "$2" in *"import pybullet"*) exit 1;; esac
exec {python} -c 'import sys; sys.version_info = tuple(map(int, sys.argv.pop(1).split("."))); exec(sys.argv.pop(1))' \\
  "$FAKE_VERSION" "$2"
"""


def _note(python: str, version: str = '') -> str:
    if shutil.which('make') is None:
        pytest.skip('make is not installed')
    proc = subprocess.run(['make', '-s', '--no-print-directory', 'pybullet-note', f'PY={python}'], cwd=ROOT,
                          env={**os.environ, 'FAKE_VERSION': version}, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.fixture
def fake_python(tmp_path: Path) -> str:
    path = tmp_path / 'python'
    path.write_text(FAKE_PYTHON.format(python=sys.executable))
    path.chmod(0o755)
    return str(path)


def test_a_python_without_a_pybullet_wheel_is_announced(fake_python: str) -> None:
    out = _note(fake_python, '3.12')
    assert out.startswith('No pybullet wheel for Python 3.12: pip now compiles it'), out
    assert 'build-essential python3-dev' in out and 'make PYTHON=python3.11' in out and out.count('\n') == 1


@pytest.mark.parametrize('version', ['3.10', '3.11'])
def test_a_python_with_a_pybullet_wheel_is_quiet(fake_python: str, version: str) -> None:
    assert _note(fake_python, version) == ''


def test_an_installed_pybullet_is_quiet() -> None:
    pytest.importorskip('pybullet')
    assert _note(sys.executable) == ''


def test_make_test_builds_the_documentation_warning_free() -> None:
    if shutil.which('make') is None:
        pytest.skip('make is not installed')
    proc = subprocess.run(['make', '-n', '--no-print-directory', 'docs'], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'sphinx-build -W' in proc.stdout and '-b html doc ' in proc.stdout, proc.stdout
    recipe = (ROOT / 'Makefile').read_text().split('\ntest: venv\n', 1)[1].split('\n\n', 1)[0]
    assert '$(MAKE) --no-print-directory docs' in recipe, recipe
