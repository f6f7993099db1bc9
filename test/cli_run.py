"""Shared test helper: `pjm run` in-process with a parameter file written for the test."""

from __future__ import annotations

from pathlib import Path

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
