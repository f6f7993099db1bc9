"""The controller's parameter set: defaults, YAML round trip, clear errors naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'pjm_controller.yaml'


def test_paper_defaults():
    p = ControllerParams()
    assert p.eta == (0.5726, 0.5745, 0.1045) and p.mu == 1.0
    assert (p.c1, p.c2, p.xi, p.omega_sat, p.omega_0) == (0.7, 0.5, 0.01, 0.6, 0.2)


def test_yaml_round_trip(tmp_path):
    p = ControllerParams(xi=0.1, fren_shape='gaussian', init_method='random', init_seed=3)
    path = tmp_path / 'p.yaml'
    path.write_text(p.dump())
    assert ControllerParams.load(path) == p


def test_shipped_config_loads_and_equals_defaults():
    assert ControllerParams.load(CONFIG) == ControllerParams()


def test_wildcard_section_is_merged(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    xi: 0.1\npjm_controller:\n  ros__parameters:\n    mu: 2.0\n')
    p = ControllerParams.load(path)
    assert (p.xi, p.mu) == (0.1, 2.0)


@pytest.mark.parametrize('text, key, words', [
    ('pjm_controller:\n  ros__parameters:\n    etta: 0.5\n', 'etta', 'unknown parameter'),
    ('pjm_controller:\n  ros__parameters:\n    mu: 1\n', 'mu', 'write 1.0'),
    ('pjm_controller:\n  ros__parameters:\n    mu: -1.0\n', 'mu', 'outside > 0'),
    ('pjm_controller:\n  ros__parameters:\n    eta: [0.5, 0.5]\n', 'eta', 'expected 3 values'),
    ('pjm_controller:\n  ros__parameters:\n    fren_shape: round\n', 'fren_shape', 'not one of'),
    ('pjm_controller:\n  ros__parameters:\n    init_d0: [0.1]\n', 'init_d0', 'expected 8 values'),
    ('pjm_controller:\n  ros__parameters:\n    fren_small: [0.5, 0.1, 0.04]\n', 'fren_small[0]', 'below'),
    ('pjm_controller:\n  mu: 1.0\n', 'pjm_controller', 'ros__parameters'),
])
def test_bad_files_name_the_key(tmp_path, text, key, words):
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        ControllerParams.load(path)
    assert info.value.key == key and words in str(info.value)


def test_snapshot_is_immutable():
    p = ControllerParams()
    with pytest.raises(AttributeError):
        p.mu = 2.0  # type: ignore[misc]


def test_boolish_strings_are_quoted_for_rcl():
    text = ControllerParams().dump()
    assert "- 'y'" in text or "'y'" in text
    assert ControllerParams.from_dict(__import__('yaml').safe_load(text)['pjm_controller']['ros__parameters']) \
        == ControllerParams()


@pytest.mark.parametrize('changes, key', [
    ({'init_joint_axes': ('x', 'y', 'z', 'z', 'x', 'any', 'any', 'any')}, 'init_joint_axes[4]'),
    ({'init_joint_axes': ('any', 'y', 'z', 'z', 'any', 'any', 'any', 'any')}, 'init_joint_axes[0]'),
    ({'init_b0': (0.5,) + (0.0,) * 7}, 'init_b0[0]'),
    ({'init_domain': (0.1, -0.1)}, 'init_domain'),
])
def test_init_description_errors_name_the_entry(changes, key):
    with pytest.raises(ParameterError) as info:
        ControllerParams(**changes)
    assert info.value.key == key


def test_yaml_syntax_error_is_one_line(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('pjm_controller:\n  ros__parameters:\n    eta: [1, 2\n')
    with pytest.raises(ParameterError) as info:
        ControllerParams.load(path)
    assert '\n' not in str(info.value) and 'p.yaml:' in str(info.value) and 'not valid YAML' in str(info.value)
