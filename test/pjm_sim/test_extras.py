"""Without the optional `sweep` extra the sweep commands say in one line how to install it."""

from __future__ import annotations

import ast
import importlib.machinery
import importlib.util
from pathlib import Path

import pytest

from pjm_sim import extras
from pjm_sim.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def without_optuna(monkeypatch: pytest.MonkeyPatch) -> None:
    """The extra with optuna alone missing, whether or not this interpreter has the extra."""
    def find_spec(name: str) -> importlib.machinery.ModuleSpec | None:
        return None if name == 'optuna' else importlib.machinery.ModuleSpec(name, None)

    monkeypatch.setattr(extras.importlib.util, 'find_spec', find_spec)


def test_setup_py_sweep_extra_is_the_hint_s() -> None:
    tree = ast.parse((ROOT / 'setup.py').read_text())
    kwargs = next(n for n in ast.walk(tree) if isinstance(n, ast.keyword) and n.arg == 'extras_require')
    extras_require = ast.literal_eval(kwargs.value)
    assert tuple(extras_require['sweep']) == extras.SWEEP_REQUIREMENTS


@pytest.mark.parametrize('argv', [['sweep', 'spec.yaml'], ['init-study', '--size', 'smoke'], ['tune', 'spec.yaml']])
def test_a_sweep_command_without_the_extra_is_one_line(without_optuna: None, argv: list[str],
                                                       capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main([*argv, '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f'pjm: error: pjm {argv[0]} needs the sweep extra (missing: optuna): pip install ')
    assert "'optuna>=3.5'" in err[0] and not (tmp_path / 'out').exists()


def test_with_the_extra_there_is_no_hint() -> None:
    if extras.missing_sweep_modules():
        pytest.skip(extras.sweep_extra_hint('this test'))
    assert extras.sweep_extra_hint('pjm sweep') is None
