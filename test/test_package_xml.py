"""package.xml declares every package the code and the tests import (issue 10).

A ROS package's Python module has the package's name; a Python library is declared by its rosdep
key, mapped here. An import that is neither in the standard library, this repository nor the map
is taken for a ROS package and must be declared under its own name.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_CODE = ('pjm_control', 'pjm_sim', 'launch')
FIRST_PARTY = {'pjm_control', 'pjm_sim'} | {p.stem for p in (ROOT / 'test').glob('*.py')}
# Python module -> rosdep key (rosdistro's python.yaml); pybullet_data ships in the pybullet wheel.
PYTHON_KEYS = {
    'numpy': 'python3-numpy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'pybullet': 'python3-pybullet-pip',
    'pybullet_data': 'python3-pybullet-pip',
    'rosbags': 'python3-rosbags-pip',
    'mcap': 'mcap-ros2-support',  # no key for mcap itself: this pip key installs it as a dependency
    'mcap_ros2': 'mcap-ros2-support',  # the decoder test_visualization.py checks the viewer topics with
    'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    'setuptools': 'python3-setuptools',
    'dask': 'python3-distributed-pip',  # dask.distributed, the sweep executor
    'optuna': 'python3-optuna-pip',
    'pandas': 'python3-pandas',
}

# Declared although no code imports them: key -> why.
NOT_IMPORTED = {
    'python3-wheel': 'test_installed_wheel.py builds the wheel with setuptools < 70.1',
    'python3-pyarrow-pip': 'pandas writes the sweep results as parquet through pyarrow',
}


def _imports(folders: tuple[str, ...]) -> dict[str, Path]:
    """Top-level module of every absolute import under ``folders`` -> the first file importing it."""
    found: dict[str, Path] = {}
    for folder in folders:
        for path in sorted((ROOT / folder).rglob('*.py')):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                    [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
                for name in names:
                    found.setdefault(name.split('.')[0], path.relative_to(ROOT))
    return found


def _external(imports: dict[str, Path]) -> dict[str, Path]:
    return {m: p for m, p in imports.items() if m not in sys.stdlib_module_names and m not in FIRST_PARTY}


def _depends(*tags: str) -> set[str]:
    root = ET.parse(ROOT / 'package.xml').getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag) if e.text}


def undeclared(imports: dict[str, Path], declared: set[str], tag: str) -> list[str]:
    """One line per imported module whose package (or rosdep key) is not in ``declared``."""
    lines = []
    for module, path in sorted(_external(imports).items()):
        key = PYTHON_KEYS.get(module, module)
        if key in declared:
            continue
        if module in PYTHON_KEYS:
            lines.append(f'{path} imports {module}: add <{tag}>{key}</{tag}> to package.xml')
        else:
            lines.append(f'{path} imports {module}: if it is a ROS package add <{tag}>{module}</{tag}> to '
                         f'package.xml; if it is a Python library, map it to its rosdep key in PYTHON_KEYS '
                         f'(test/test_package_xml.py) and declare that key')
    return lines


def test_package_xml_declares_every_import_of_the_package() -> None:
    lines = undeclared(_imports(PACKAGE_CODE), _depends('exec_depend', 'depend'), 'exec_depend')
    assert not lines, '\n'.join(lines)


def test_package_xml_declares_every_import_of_the_tests() -> None:
    declared = _depends('exec_depend', 'depend', 'test_depend')
    lines = undeclared(_imports(('test',)), declared, 'test_depend')
    assert not lines, '\n'.join(lines)


def test_package_xml_declares_nothing_the_code_does_not_import() -> None:
    used = {PYTHON_KEYS.get(m, m) for m in _external(_imports((*PACKAGE_CODE, 'test')))}
    unused = _depends('exec_depend', 'depend', 'test_depend') - used - set(NOT_IMPORTED)
    assert not unused, f'package.xml declares {sorted(unused)}, which nothing imports: remove them'


def test_an_unmapped_import_names_what_to_add() -> None:
    imports = {'scipy': Path('pjm_sim/x.py'), 'numpy': Path('pjm_sim/y.py'), 'os': Path('pjm_sim/z.py')}
    lines = undeclared(imports, {'rclpy'}, 'exec_depend')
    assert lines == [
        'pjm_sim/y.py imports numpy: add <exec_depend>python3-numpy</exec_depend> to package.xml',
        'pjm_sim/x.py imports scipy: if it is a ROS package add <exec_depend>scipy</exec_depend> to package.xml; '
        'if it is a Python library, map it to its rosdep key in PYTHON_KEYS (test/test_package_xml.py) '
        'and declare that key',
    ]
