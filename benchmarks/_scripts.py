"""The package's console scripts, found as the tests find them (not a benchmark).

``test/executables.py`` looks in the ament index first (a sourced colcon install puts them in
``lib/pjm_youbot/``), then next to ``sys.executable`` (the venv of ``make venv``). It is loaded from
its file: putting test/ on sys.path would let test/pjm_sim shadow the package.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

_FILE = Path(__file__).resolve().parents[1] / 'test' / 'executables.py'
_spec = importlib.util.spec_from_file_location('executables', _FILE)
assert _spec is not None and _spec.loader is not None
_module = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_module)
executable = _module.executable
ExecutableNotFoundError = _module.ExecutableNotFoundError

__all__ = ['ExecutableNotFoundError', 'executable']
