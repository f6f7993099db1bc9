"""The dependency arrows of doc/architecture.md hold, and the page names every module of the package."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / 'doc' / 'architecture.md').read_text()
PACKAGES = ('pjm_control', 'pjm_sim')


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of both packages."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            parts = path.relative_to(ROOT).with_suffix('').parts
            out['.'.join(parts[:-1] if parts[-1] == '__init__' else parts)] = path
    return out


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def _is_node_code(module: str) -> bool:
    return '.nodes' in module or module == 'pjm_sim.engines.ros'


def test_rclpy_only_in_nodes_and_the_ros_engine():
    offenders = [m for m, path in _modules().items()
                 if not _is_node_code(m) and any(i.split('.')[0] == 'rclpy' for i in _imports(path))]
    assert not offenders, f'rclpy imported outside the nodes and engines/ros: {offenders}'


def test_arrows_point_one_way():
    wrong = []
    for module, path in _modules().items():
        for imported in _imports(path):
            if module.startswith('pjm_control') and imported.startswith('pjm_sim'):
                wrong.append(f'{module} -> {imported} (pjm_control never imports pjm_sim)')
            if not _is_node_code(module) and '.nodes' in imported and imported.startswith(PACKAGES):
                wrong.append(f'{module} -> {imported} (core never imports nodes)')
    assert not wrong, '; '.join(wrong)


def test_the_page_names_every_module():
    named = {name.split('.')[-1] for name in re.findall(r'`([a-z_][a-z0-9_.]*)`', PAGE)}
    missing = [m for m in _modules() if m not in PACKAGES and m.split('.')[-1] not in named]
    assert not missing, f'doc/architecture.md does not name: {missing}'
