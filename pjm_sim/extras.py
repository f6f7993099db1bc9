"""The optional ``sweep`` extra: which of its libraries are missing, and the one line saying how to get them.

``pjm sweep``, ``pjm init-study`` and ``pjm tune`` run on Dask, search with Optuna and store their rows
with pandas and pyarrow. rosdep has no keys for most of these, so they are not in package.xml: they
come from pip, as the ``sweep`` extra of setup.py (a test keeps :data:`SWEEP_REQUIREMENTS` and that
extra equal). The rest of the package never imports them.
"""

from __future__ import annotations

import importlib.util

__all__ = ['SWEEP_MODULES', 'SWEEP_REQUIREMENTS', 'missing_sweep_modules', 'sweep_extra_hint']

# The requirements of setup.py's `sweep` extra, and the module each one provides.
SWEEP_REQUIREMENTS = ('dask[distributed]>=2024.1', 'optuna>=3.5', 'pandas>=2.0', 'pyarrow>=14')
SWEEP_MODULES = ('distributed', 'optuna', 'pandas', 'pyarrow')


def missing_sweep_modules() -> list[str]:
    """The modules of the ``sweep`` extra that this interpreter cannot import, in a fixed order."""
    return [name for name in SWEEP_MODULES if importlib.util.find_spec(name) is None]


def sweep_extra_hint(what: str) -> str | None:
    """One line saying that ``what`` needs the ``sweep`` extra and how to install it; None if it is there.

    Args:
        what: What needs the extra, e.g. ``'pjm sweep'``.

    Returns:
        ``"<what> needs the sweep extra (missing: ...): pip install ..."`` or None.
    """
    missing = missing_sweep_modules()
    if not missing:
        return None
    requirements = ' '.join(f"'{r}'" for r in SWEEP_REQUIREMENTS)
    return (f"{what} needs the sweep extra (missing: {', '.join(missing)}): pip install {requirements}, "
            f"or pip install -e '.[sweep]' in a source checkout")
