"""The package's console scripts, found as the tests find them (not a benchmark).

``test/executables.py`` looks in the ament index first (a sourced colcon install puts them in
``lib/pjm_youbot/``), then next to ``sys.executable`` (the venv of ``make venv``).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))

from executables import ExecutableNotFoundError, executable

__all__ = ['ExecutableNotFoundError', 'executable']
