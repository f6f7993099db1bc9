"""The run's parameter sets: one schema per node, node fields included, as a ROS params file."""

from __future__ import annotations

from pathlib import Path

import pytest

from pjm_control.controller_params import CONTROLLER_NODE
from pjm_control.errors import ParameterError
from pjm_control.param_spec import parse_ros_yaml
from pjm_sim.run_config import RECORDER_NODE, REFERENCE_NODE, SIM_NODE, RunConfig, ScenarioParams, SimParams


def test_each_set_names_its_node_and_the_dump_has_the_four_sections():
    config = RunConfig()
    assert [p.node_name for p in (config.sim, config.controller, config.scenario, config.recorder)] == \
        [SIM_NODE, CONTROLLER_NODE, REFERENCE_NODE, RECORDER_NODE]
    assert RunConfig.from_sections(parse_ros_yaml(config.dump())) == config


def test_node_fields_load_like_any_other_and_use_sim_time_is_ignored():
    config = RunConfig.from_sections({
        SIM_NODE: {'duration': 3.0, 'wait_for_recorder': True},
        CONTROLLER_NODE: {'state_timeout': 2.0, 'use_sim_time': True},
        REFERENCE_NODE: {'sample_time': 0.01, 'use_sim_time': True},
        RECORDER_NODE: {'metadata_file': 'p.yaml'},
        '**': {'use_sim_time': True},
    })
    assert (config.sim.duration, config.sim.wait_for_recorder) == (3.0, True)
    assert config.controller.state_timeout == 2.0 and config.scenario.sample_time == 0.01
    assert config.recorder.metadata_file == 'p.yaml'


def test_defaults_of_the_node_fields():
    config = RunConfig()
    assert (config.sim.duration, config.sim.wait_for_recorder, config.controller.state_timeout) == (0.0, False, 0.5)
    assert (config.scenario.sample_time, config.recorder.metadata_file) == (0.0, '')


@pytest.mark.parametrize('cls, changes, key', [
    (SimParams, {'duration': -1.0}, 'duration'),
    (SimParams, {'substeps': 0}, 'substeps'),
    (ScenarioParams, {'sample_time': 2.0}, 'sample_time'),
    (ScenarioParams, {'scenario': 'disturbance', 'duration': 10.0}, 'disturbance_time'),
])
def test_errors_name_the_key(cls, changes, key):
    with pytest.raises(ParameterError) as info:
        cls(**changes)
    assert info.value.key == key


def test_identify_excites_by_default_for_20_s_unless_a_file_says_otherwise():
    config = RunConfig.from_sections({}, scenario='identify')
    assert config.scenario.duration == 20.0 and config.controller.excitation == 'nullspace'
    off = RunConfig.from_sections({'pjm_controller': {'excitation': 'none'}}, scenario='identify')
    assert off.controller.excitation == 'none'
    assert RunConfig.from_sections({}, scenario='regulation').controller.excitation == 'none'
    shipped = RunConfig.load(Path(__file__).resolve().parents[2] / 'config' / 'identify.yaml')
    assert shipped == config
