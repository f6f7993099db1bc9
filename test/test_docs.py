"""doc/ is a Sphinx project whose parameter tables are generated from the specs (`make docs` builds it -W)."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

from pjm_control.controller_params import ControllerParams
from pjm_control.param_spec import markdown_table
from pjm_sim.run_config import RecorderParams, ScenarioParams, SimParams

DOC = Path(__file__).resolve().parents[1] / 'doc'
PARAM_SETS = (ControllerParams, SimParams, ScenarioParams, RecorderParams)


def _conf() -> dict[str, object]:
    return runpy.run_path(str(DOC / 'conf.py'))


def test_every_parameter_set_has_its_generated_table_on_the_parameters_page():
    substitutions = _conf()['myst_substitutions']
    assert isinstance(substitutions, dict)
    page = (DOC / 'parameters.md').read_text()
    for cls in PARAM_SETS:
        key = f'params_{cls.node_name}'
        assert substitutions[key] == markdown_table(cls)
        assert f'{{{{ {key} }}}}' in page, f'doc/parameters.md does not show {key}'


def test_every_substitution_a_page_uses_is_defined():
    substitutions = _conf()['myst_substitutions']
    assert isinstance(substitutions, dict)
    pattern = re.compile(r'\{\{\s*(\w+)\s*\}\}')
    used = {(page.name, key) for page in DOC.glob('*.md') for key in pattern.findall(page.read_text())}
    assert used, 'the pages use the generated tables'
    assert not [u for u in used if u[1] not in substitutions]


def test_the_index_lists_every_page_or_globs_them():
    index = (DOC / 'index.rst').read_text()
    assert re.search(r'^   \*$', index, re.M), 'the user guide toctree ends with a glob, so a new page is listed'
    listed = set(re.findall(r'^   ([a-z0-9_-]+)$', index, re.M))
    assert listed <= {p.stem for p in DOC.glob('*.md')}, 'the index lists a page that does not exist'
