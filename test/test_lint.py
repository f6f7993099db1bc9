"""`make test` lints and type-checks before the suite; mypy.ini covers the ROS-free modules only."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_TYPE_ERROR = "x: int = 'not an int'\n"


def _recipe(target: str) -> list[str]:
    lines = (ROOT / 'Makefile').read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f'{target}:'))
    recipe = []
    for line in lines[start + 1:]:
        if not line.startswith('\t'):
            break
        recipe.append(line.strip())
    return recipe


def test_make_test_runs_ruff_then_mypy_then_the_docs_then_pytest():
    recipe = _recipe('test')
    steps = ('ruff check', 'mypy', 'docs', 'pytest')
    tools = [next(t for t in steps if t in line) for line in recipe]
    assert tools == list(steps), recipe


def test_mypy_config_checks_the_ros_free_modules_and_skips_the_nodes(tmp_path):
    pytest.importorskip('mypy')
    shutil.copy(ROOT / 'mypy.ini', tmp_path / 'mypy.ini')
    bad = ['pjm_control/core_bad.py', 'pjm_sim/sim_bad.py']
    skipped = ['pjm_control/nodes/control_node_bad.py', 'pjm_sim/nodes/sim_node_bad.py', 'pjm_sim/engines/ros.py']
    for rel in bad + skipped:
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(_TYPE_ERROR)
    # Third-party modules without type information are not errors.
    (tmp_path / 'pjm_sim' / 'uses_untyped.py').write_text('import pybullet\nimport pybullet_data\nimport yaml\n')
    proc = subprocess.run([sys.executable, '-m', 'mypy', '--cache-dir', str(tmp_path / 'cache')],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    flagged = {line.split(':', 1)[0] for line in out.splitlines() if ': error:' in line}
    assert flagged == set(bad), out
