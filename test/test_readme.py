"""The README stays true: its parameter and interface tables are the specs."""

from __future__ import annotations

from pathlib import Path

from pjm_control.controller_params import ControllerParams
from pjm_control.param_spec import limits_text, markdown_table
from pjm_sim.run_config import RecorderParams, ScenarioParams, SimParams

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_tables_match_the_specs():
    readme = (ROOT / 'README.md').read_text()
    for cls in (ControllerParams, SimParams, ScenarioParams, RecorderParams):
        assert markdown_table(cls) in readme, f'README table of {cls.__name__} is stale'
    assert ' '.join(limits_text().split()) in ' '.join(readme.split()), 'README file limits are stale'


def test_interface_table_is_the_interface_module():
    from pjm_control.interface import interface_table

    assert interface_table() in (ROOT / 'README.md').read_text(), 'README interface table is stale'
