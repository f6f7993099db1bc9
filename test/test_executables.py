"""The test helper that finds console scripts: the ament index first, the venv otherwise."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from executables import PACKAGE, ExecutableNotFoundError, executable


def _fake_prefix(root: Path, *, indexed: bool = True, scripts: tuple[str, ...] = ('pjm_sim',)) -> Path:
    """A colcon-style install prefix: the ament index marker and ``lib/pjm_youbot/<script>``."""
    if indexed:
        marker = root / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
        marker.parent.mkdir(parents=True)
        marker.touch()
    for name in scripts:
        script = root / 'lib' / PACKAGE / name
        script.parent.mkdir(parents=True, exist_ok=True)
        script.write_text('#!/bin/sh\n')
    return root


def test_an_indexed_package_is_found_in_its_prefix(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    prefix = _fake_prefix(tmp_path / 'install')
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{tmp_path / "other"}:{prefix}')
    assert executable('pjm_sim') == prefix / 'lib' / PACKAGE / 'pjm_sim'


def test_an_indexed_package_without_the_script_is_an_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(_fake_prefix(tmp_path, scripts=())))
    with pytest.raises(ExecutableNotFoundError, match='pjm_sim is not installed in the ament prefix'):
        executable('pjm_sim')


@pytest.mark.parametrize('ament_prefix_path', [None, 'unindexed'])
def test_without_the_package_in_the_index_the_venv_is_used(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ament_prefix_path: str | None) -> None:
    if ament_prefix_path is None:
        monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    else:
        monkeypatch.setenv('AMENT_PREFIX_PATH', str(_fake_prefix(tmp_path, indexed=False)))
    bindir = tmp_path / 'venv' / 'bin'
    bindir.mkdir(parents=True)
    (bindir / 'pjm_sim').write_text('#!/bin/sh\n')
    monkeypatch.setattr(sys, 'executable', str(bindir / 'python'))
    assert executable('pjm_sim') == bindir / 'pjm_sim'
    with pytest.raises(ExecutableNotFoundError, match=r'pjm_reference is not installed in the venv .*make venv'):
        executable('pjm_reference')
