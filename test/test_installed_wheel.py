"""What gets installed works: the wheel, built and installed into a fresh venv, runs (issue 10).

The rest of the suite imports the source tree; this test runs what setup.py ships, so package
data it forgets (the URDF, the configs, the launch file) fails here.

The trick that keeps it fast and offline: the wheel is installed with ``--no-deps`` into a venv
made with ``--without-pip`` (this interpreter's pip installs into it through ``--python``), and
the third-party packages of the test's own environment (numpy, pybullet, rclpy...) are made
visible through a ``.pth`` file listing this interpreter's ``sys.path`` entries, minus every entry
from which ``pjm_sim`` or ``pjm_control`` would import (the source tree, a colcon build or
install). Directories named in a ``.pth`` file get no ``.pth`` processing of their own, so the dev
venv's editable-install hook does not run there. ``PYTHONPATH`` (where colcon puts its build and
install) is cleared for pip and for the venv's processes, and a test checks that ``pjm_sim``
resolves inside the temporary venv. The ROS libraries' ``LD_LIBRARY_PATH`` is inherited from this
process's environment.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from executables import PACKAGE

ROOT = Path(__file__).resolve().parents[1]
FIRST_PARTY = ('pjm_sim', 'pjm_control')
# What a build needs from the repository: nothing of the venv, git or earlier builds and runs.
NOT_SOURCE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', 'runs', '*.egg-info',
                                    '__pycache__', '.hypothesis', '.pytest_cache', 'test')


def _setuptools_builds_wheels() -> bool:
    """setuptools >= 70.1 builds wheels itself; older ones need the ``wheel`` package."""
    import setuptools

    major, minor = (int(p) for p in setuptools.__version__.split('.')[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec('wheel') is not None


def _clean_env() -> dict[str, str]:
    """This environment without PYTHONPATH, which would put a colcon build or install first."""
    return {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}


def _pip(*args: str) -> None:
    proc = subprocess.run([sys.executable, '-m', 'pip', '--disable-pip-version-check', *args], env=_clean_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def _visible_paths() -> list[str]:
    """This interpreter's import path without the directories that hold this package's code."""
    return [p for p in map(os.path.abspath, filter(None, sys.path))
            if Path(p).is_dir() and not any((Path(p) / name).exists() for name in FIRST_PARTY)]


def _purelib(venv: Path) -> Path:
    code = 'import sysconfig; print(sysconfig.get_path("purelib"))'
    return Path(subprocess.run([str(venv / 'bin' / 'python'), '-c', code], capture_output=True, text=True,
                               check=True, timeout=60).stdout.strip())


@pytest.fixture(scope='module')
def venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with only the built wheel of pjm_youbot installed."""
    if not _setuptools_builds_wheels():
        pytest.skip('building a wheel needs setuptools >= 70.1 or the wheel package: pip install wheel')
    tmp = tmp_path_factory.mktemp('wheel')
    source = tmp / 'source'
    shutil.copytree(ROOT, source, ignore=NOT_SOURCE, symlinks=True)
    _pip('wheel', '--no-deps', '--no-build-isolation', '--no-index', '--wheel-dir', str(tmp / 'dist'), str(source))
    wheels = list((tmp / 'dist').glob(f'{PACKAGE}-*.whl'))
    assert len(wheels) == 1, wheels
    env = tmp / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', '--without-pip', str(env)], check=True, timeout=120)
    python = env / 'bin' / 'python'
    _pip('--python', str(python), 'install', '--no-deps', '--no-index', '--ignore-installed', str(wheels[0]))
    (_purelib(env) / '_pjm_test_dependencies.pth').write_text('\n'.join(_visible_paths()) + '\n')
    return env


def _run(venv: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=venv, env=_clean_env(), capture_output=True, text=True, timeout=120)


def test_the_wheel_is_what_gets_imported(venv: Path) -> None:
    proc = _run(venv, str(venv / 'bin' / 'python'), '-c', 'import pjm_control, pjm_sim; '
                'print(pjm_control.__file__); print(pjm_sim.__file__)')
    assert proc.returncode == 0, proc.stderr
    for line in proc.stdout.split():
        assert Path(line).resolve().is_relative_to(venv.resolve()), proc.stdout


def test_the_wheel_installs_the_share_directory(venv: Path) -> None:
    share = venv / 'share' / PACKAGE
    assert (venv / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / 'package.xml').is_file() and (share / 'launch' / 'pjm.launch.py').is_file()
    configs = {p.relative_to(share / 'config') for p in (share / 'config').rglob('*.yaml')}
    assert configs == {p.relative_to(ROOT / 'config') for p in (ROOT / 'config').rglob('*.yaml')}
    assert not (share / 'urdf').exists()
    dist_info = next(_purelib(venv).glob(f'{PACKAGE}-*.dist-info'))
    assert 'Apache License' in next(dist_info.rglob('LICENSE')).read_text()


def test_pjm_run_from_the_wheel(venv: Path) -> None:
    out = venv / 'run'
    params = venv / 'share' / PACKAGE / 'config' / 'regulation.yaml'
    proc = _run(venv, str(venv / 'bin' / 'pjm'), 'run', 'regulation', '--duration', '1.0', '--engine', 'core',
                '--params', str(params), '--out', str(out))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / 'report.json').is_file() and (out / 'bag' / 'metadata.yaml').is_file()


def test_pjm_sim_from_the_wheel_loads_the_installed_urdf(venv: Path) -> None:
    """A bad ee_link fails after the URDF is loaded: the one-line error names the installed copy."""
    proc = _run(venv, str(venv / 'bin' / 'pjm_sim'), '--ros-args', '-p', 'ee_link:=no_such_link')
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 1 and len(lines) == 1, proc.stderr
    found = re.search(r' is not a \(non-root\) link of (\S+);', lines[0])
    assert found, lines[0]
    urdf = Path(found.group(1))
    assert urdf.name == 'youbot.urdf' and urdf.resolve().is_relative_to(venv.resolve()), lines[0]
