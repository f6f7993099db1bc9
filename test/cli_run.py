"""Shared test helpers: `pjm run` in-process with a parameter file written for the test; figures without files."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from pjm_sim.cli import main


def run_with_params(tmp_path: Path, text: str, *flags: str, scenario: str = 'regulation', engine: str = 'core',
                    out: str = 'run') -> tuple[int, Path]:
    """Write ``text`` to ``tmp_path/p.yaml`` and run ``pjm run scenario --engine engine *flags`` on it.

    Returns:
        The exit code and the output folder (``tmp_path/out``).
    """
    params = tmp_path / 'p.yaml'
    params.write_text(text)
    folder = tmp_path / out
    code = main(['run', scenario, '--engine', engine, *flags, '--params', str(params), '--out', str(folder)])
    return code, folder


@contextlib.contextmanager
def figure_files_off() -> Iterator[None]:
    """For a test that does not look at figure files: every figure is still built (its data, its artists, the
    report's list of figures), only its layout and its PNG are skipped (two thirds of a short run's time).
    Rasterization errors are the figure tests' to find."""
    from matplotlib.figure import Figure

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Figure, 'tight_layout', lambda self, *args, **kwargs: None)
        patch.setattr(Figure, 'savefig', lambda self, *args, **kwargs: None)
        yield


def no_figures(data: object, report: object, out_dir: Path) -> dict[str, object]:
    """A stand-in for :func:`pjm_sim.figures.write_figures` that draws nothing: it only makes ``out_dir``
    (the report's folder is made there) and lists no figure."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return {}
