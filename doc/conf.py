"""Sphinx configuration of the pjm_youbot documentation (also used by rosdoc2, see rosdoc2.yaml).

Build: ``sphinx-build -W -b html doc <out>`` (``make test`` does it). The parameter tables are
generated here from the ParamSpec schemas (pjm_control/controller_params.py, pjm_sim/run_config.py)
and the interface table from pjm_control/interface.py, as MyST substitutions: ``{{ params_pjm_sim }}``
on a line of its own in a page becomes the table. The API pages come from the docstrings
(autosummary + autodoc); ROS and the sweep stack are mocked where they are not importable.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

# A source checkout: the packages sit beside doc/. (rosdoc2 copies doc/ elsewhere and puts the
# package on sys.path itself, from rosdoc2.yaml's python_source.)
_ROOT = Path(__file__).resolve().parent.parent
if (_ROOT / 'pjm_control').is_dir() and str(_ROOT) not in sys.path:
    sys.path.insert(0, str(_ROOT))

from pjm_control.controller_params import ControllerParams  # noqa: E402
from pjm_control.interface import interface_table  # noqa: E402
from pjm_control.param_spec import limits_text, markdown_table  # noqa: E402
from pjm_sim.run_config import RecorderParams, ScenarioParams, SimParams  # noqa: E402

project = 'pjm_youbot'
author = 'pjm_youbot maintainers'
copyright = '2026, pjm_youbot maintainers. Apache-2.0'
release = '0.1.0'

extensions = ['myst_parser', 'sphinx.ext.autodoc', 'sphinx.ext.autosummary', 'sphinx.ext.napoleon']
source_suffix = {'.rst': 'restructuredtext', '.md': 'markdown'}
master_doc = 'index'
exclude_patterns = ['_build', 'README.md']
templates_path: list[str] = []

myst_enable_extensions = ['substitution', 'dollarmath']
myst_heading_anchors = 3
myst_substitutions = {
    **{f'params_{cls.node_name}': markdown_table(cls)
       for cls in (ControllerParams, SimParams, ScenarioParams, RecorderParams)},
    'file_limits': limits_text(),
    'interface_table': interface_table(),
}

autosummary_generate = True
# A package's __init__ re-exports its modules' names: document each object once, where it is defined.
autodoc_default_options = {'members': True, 'show-inheritance': True, 'ignore-module-all': True}
autodoc_member_order = 'bysource'
autodoc_typehints = 'description'
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # Attributes sections as fields: a NamedTuple's fields are documented once
# Modules the API pages may import although this interpreter lacks them: rclpy and the message
# packages (no ROS install), the sweep extra, the simulator.
_OPTIONAL = ['rclpy', 'rcl_interfaces', 'builtin_interfaces', 'lifecycle_msgs', 'std_msgs', 'sensor_msgs',
             'geometry_msgs', 'rosgraph_msgs', 'std_srvs', 'visualization_msgs', 'tf2_msgs', 'launch',
             'launch_ros', 'ament_index_python', 'dask', 'distributed', 'optuna', 'pandas', 'pyarrow',
             'pybullet', 'pybullet_data', 'rosbags', 'mcap']
autodoc_mock_imports = [m for m in _OPTIONAL if importlib.util.find_spec(m) is None]

html_theme = 'alabaster'
html_title = 'pjm_youbot'


def _readme_links(app: object, relative_path: Path, parent_docname: str, content: list[str]) -> None:
    """rosdoc2 includes README.md beside these pages: its links into doc/ then point at them."""
    if relative_path.name == 'README.md':
        content[0] = content[0].replace('](doc/', '](')


def setup(app: object) -> None:
    """Sphinx calls this from the configuration (also inside rosdoc2's wrapping conf.py)."""
    app.connect('include-read', _readme_links)  # type: ignore[attr-defined]
