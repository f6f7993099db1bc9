"""Find the package's console scripts the way ``ros2 run`` does, falling back to the venv.

A colcon install puts them in ``<prefix>/lib/pjm_youbot/`` (setup.cfg's ``install_scripts``) and
registers the package in the ament index; ``make venv`` puts them next to ``sys.executable``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

__all__ = ['PACKAGE', 'ExecutableNotFoundError', 'executable']

PACKAGE = 'pjm_youbot'


class ExecutableNotFoundError(FileNotFoundError):
    """Neither the ament index nor the interpreter's directory has the executable."""


def _ament_prefix() -> Path | None:
    try:
        return Path(get_package_prefix(PACKAGE))
    except (PackageNotFoundError, OSError):  # not in the index, or AMENT_PREFIX_PATH unset
        return None


def executable(name: str) -> Path:
    """Return the path of console script ``name``.

    Args:
        name: A ``console_scripts`` name of setup.py, e.g. ``pjm_controller``.

    Returns:
        ``<package prefix>/lib/pjm_youbot/<name>`` when pjm_youbot is in the ament index (a sourced
        colcon install), else ``<dir of sys.executable>/<name>`` (the venv).

    Raises:
        ExecutableNotFoundError: The chosen location has no such file.
    """
    prefix = _ament_prefix()
    path = prefix / 'lib' / PACKAGE / name if prefix is not None else Path(sys.executable).parent / name
    if not path.is_file():
        where = f'the ament prefix {prefix}' if prefix is not None else f'the venv {Path(sys.executable).parent}'
        raise ExecutableNotFoundError(f'{name} is not installed in {where}: run `make venv` or `colcon build`')
    return path
