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


def _module_level_imports(path: Path) -> list[tuple[int, str]]:
    """(statement index, dotted module) of each import among the module body's own statements."""
    found = []
    for index, node in enumerate(ast.parse(path.read_text(), str(path)).body):
        if isinstance(node, ast.Import):
            found += [(index, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found += [(index, node.module)] + [(index, f'{node.module}.{a.name}') for a in node.names]
    return found


def _needs_the_extra() -> set[str]:
    """The extra's modules and the pjm_sim.sweep modules importing them at module level, directly or not."""
    needs = set(extras.SWEEP_MODULES)
    sweep = {f'pjm_sim.sweep.{p.stem}': p for p in (ROOT / 'pjm_sim' / 'sweep').glob('*.py')}
    while True:
        more = {name for name, path in sweep.items() if name not in needs
                and any(m.split('.')[0] in needs or m in needs for _, m in _module_level_imports(path))}
        if not more:
            return needs
        needs |= more


def _skip_index(path: Path) -> int | None:
    """Index of the first module-level statement that calls sweep_extra_hint (the skip), if any."""
    for index, node in enumerate(ast.parse(path.read_text(), str(path)).body):
        if any(isinstance(n, ast.Name) and n.id == 'sweep_extra_hint' for n in ast.walk(node)) and \
                not isinstance(node, ast.ImportFrom):
            return index
    return None


def test_a_test_module_needing_the_extra_skips_before_importing_it() -> None:
    """Without the extra such a module must skip with the hint, not fail at collection (colcon test)."""
    needs = _needs_the_extra()
    late = []
    for path in sorted((ROOT / 'test').rglob('test_*.py')):
        first = min((i for i, m in _module_level_imports(path) if m.split('.')[0] in needs or m in needs),
                    default=None)
        skip = _skip_index(path)
        if first is not None and (skip is None or skip > first):
            late.append(str(path.relative_to(ROOT)))
    assert not late, f'these import the sweep extra before skipping with sweep_extra_hint: {late}'
