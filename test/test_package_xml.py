"""package.xml declares every package the code and the tests import, and only keys rosdep resolves.

A ROS package's Python module has the package's name; a Python library is declared by its rosdep
key, mapped here. An import that is neither in the standard library, this repository nor the map
is taken for a ROS package and must be declared under its own name. The optional `sweep` extra
(pip only, pjm_sim/extras.py) is not declared; only pjm_sim/sweep/ imports it.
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
}

# The `sweep` extra: pip only (rosdep has no key for dask.distributed, optuna or pyarrow), never declared.
SWEEP_EXTRA = {'dask', 'distributed', 'optuna', 'pandas', 'pyarrow'}

# Every key package.xml may use: each one resolves for ROS 2 Jazzy on Ubuntu 24.04 (noble). Checked
# against ros/rosdistro at 8468e88 (2026-08-22): the python3-* and pip keys in rosdep/python.yaml
# (each with an `ubuntu` entry: apt for python3-*, pip for *-pip and mcap-ros2-support), the ROS
# packages in jazzy/distribution.yaml (released there). A new key goes here only after that check.
RESOLVABLE = {
    # jazzy/distribution.yaml (repository in brackets)
    'rclpy',  # [rclpy]
    'rcl_interfaces', 'builtin_interfaces', 'lifecycle_msgs', 'rosgraph_msgs',  # [rcl_interfaces]
    'std_msgs', 'sensor_msgs', 'geometry_msgs', 'std_srvs', 'visualization_msgs',  # [common_interfaces]
    'tf2_msgs',  # [geometry2]
    'ament_index_python',  # [ament_index]
    'launch',  # [launch]
    'launch_ros',  # [launch_ros]
    # rosdep/python.yaml
    'python3-numpy', 'python3-yaml', 'python3-matplotlib', 'python3-pytest', 'python3-hypothesis',
    'python3-setuptools', 'python3-wheel', 'python3-pandas', 'python3-pytest-timeout',  # apt on ubuntu
    'python3-pybullet-pip', 'python3-rosbags-pip', 'mcap-ros2-support',  # pip on ubuntu
}

# Declared although no code imports them: key -> why.
NOT_IMPORTED = {
    'python3-wheel': 'test_installed_wheel.py builds the wheel with setuptools < 70.1',
    'python3-pytest-timeout': 'a pytest plugin: setup.cfg bounds every test with its `timeout`',
}


def _imports_of(path: Path) -> list[str]:
    """Top-level module of every absolute import in ``path``."""
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names += [a.name for a in node.names] if isinstance(node, ast.Import) else (
            [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
    return [name.split('.')[0] for name in names]


def _imports(folders: tuple[str, ...]) -> dict[str, Path]:
    """Top-level module of every absolute import under ``folders`` -> the first file importing it."""
    found: dict[str, Path] = {}
    for folder in folders:
        for path in sorted((ROOT / folder).rglob('*.py')):
            for name in _imports_of(path):
                found.setdefault(name, path.relative_to(ROOT))
    return found


def _external(imports: dict[str, Path]) -> dict[str, Path]:
    return {m: p for m, p in imports.items()
            if m not in sys.stdlib_module_names and m not in FIRST_PARTY and m not in SWEEP_EXTRA}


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


def test_every_key_is_one_rosdep_resolves_on_jazzy() -> None:
    unknown = _depends('depend', 'build_depend', 'exec_depend', 'test_depend', 'doc_depend') - RESOLVABLE
    assert not unknown, (f'package.xml declares {sorted(unknown)}, which are not in RESOLVABLE: check them in '
                         f'ros/rosdistro (rosdep/base.yaml, rosdep/python.yaml, jazzy/distribution.yaml) first')


def test_only_the_sweep_package_imports_the_sweep_extra() -> None:
    outside = []
    for folder in PACKAGE_CODE:
        for path in sorted((ROOT / folder).rglob('*.py')):
            if path.is_relative_to(ROOT / 'pjm_sim' / 'sweep'):
                continue
            found = set(_imports_of(path)) & SWEEP_EXTRA
            outside += [f'{path.relative_to(ROOT)} imports {m}' for m in sorted(found)]
    assert not outside, 'the sweep extra is optional; import it only in pjm_sim/sweep/: ' + '; '.join(outside)
