"""One node, one parameter set: declaring, refusing and reading a snapshot (``nodes/ros_adapters.py``).

Each test runs in a fresh rclpy Context (the ``ros`` fixture); no topics are used.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterImmutableException
from rclpy.parameter import Parameter

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.nodes.controller import ControllerNode
from pjm_control.nodes.ros_adapters import check_changes, overrides_of
from pjm_sim.nodes.reference import ReferenceNode
from pjm_sim.run_config import ScenarioParams
from ros_harness import Harness


def _controller(ros: Harness, *overrides: Parameter) -> ControllerNode:
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=list(overrides)))


def test_unknown_override_is_refused_naming_it_and_the_known_ones(ros: Harness) -> None:
    with pytest.raises(ParameterError) as info:
        _controller(ros, Parameter('etta', value=0.5))
    assert info.value.key == 'etta' and '\n' not in str(info.value)
    assert 'unknown parameter of pjm_controller' in str(info.value)
    assert 'eta, eta_orientation, excitation, ' in str(info.value)


def test_unknown_key_in_a_params_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text('pjm_reference:\n  ros__parameters:\n    scenaro: circle\n    use_sim_time: true\n')
    context = Context()
    rclpy.init(context=context, args=['--ros-args', '--params-file', str(path)])
    try:
        with pytest.raises(ParameterError) as info:
            ReferenceNode(context=context)
        assert info.value.key == 'scenaro' and 'scenario' in str(info.value)
    finally:
        context.try_shutdown()


@pytest.mark.parametrize('override, words', [
    (Parameter('mu', value=1), 'write a float, e.g. 1.0'),
    (Parameter('eta', value=[1, 1, 1]), 'write floats, e.g. [1.0, 0.0]'),
    (Parameter('fren_shape', value=3), 'is string'),
])
def test_wrong_type_names_the_key_and_the_fix(ros: Harness, override: Parameter, words: str) -> None:
    with pytest.raises(ParameterError) as info:
        _controller(ros, override)
    assert info.value.key == override.name and words in str(info.value)


def test_out_of_range_and_cross_field_rules_name_the_key(ros: Harness) -> None:
    with pytest.raises(ParameterError) as info:
        _controller(ros, Parameter('xi', value=1.5))
    assert info.value.key == 'xi' and '(0, 1)' in str(info.value)
    with pytest.raises(ParameterError) as info:
        _controller(ros, Parameter('fren_small', value=[0.5, 0.1, 0.04]))
    assert info.value.key == 'fren_small[0]'


def test_overrides_of_a_set_give_that_set_back(ros: Harness) -> None:
    params = ControllerParams(xi=0.1, init_method='random', init_seed=3, state_timeout=2.0)
    node = ros.add(ControllerNode(context=ros.context, parameter_overrides=overrides_of(params, use_sim_time=True)))
    assert node.params == params and node.get_parameter('use_sim_time').value is True
    assert node.get_parameter('init_matrix').type_ == Parameter.Type.DOUBLE_ARRAY


def test_read_only_set_refuses_changes(ros: Harness) -> None:
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=overrides_of(
        ScenarioParams(scenario='circle', duration=40.0, sample_time=0.01))))
    assert node.get_parameter('sample_time').value == 0.01
    assert node.describe_parameter('scenario').read_only
    with pytest.raises(ParameterImmutableException):
        node.undeclare_parameter('scenario')
    assert not node.set_parameters([Parameter('circle_radius', value=0.3)])[0].successful


def test_check_changes_validates_the_whole_snapshot() -> None:
    current = ControllerParams()
    assert check_changes(ControllerParams, current, [Parameter('use_sim_time', value=True)]) is current
    assert check_changes(ControllerParams, current, [Parameter('state_timeout', value=2.0)]).state_timeout == 2.0
    with pytest.raises(ParameterError) as info:
        check_changes(ControllerParams, current, [Parameter('c2', value=0.9)])
    assert info.value.key == 'c2'


def test_a_log_throttle_is_due_once_per_period() -> None:
    from pjm_control.nodes.ros_adapters import LogThrottle

    now = [100.0]
    throttle = LogThrottle(2.0, clock=lambda: now[0])
    assert throttle.due() and not throttle.due()
    now[0] = 101.9
    assert not throttle.due()
    now[0] = 102.0
    assert throttle.due() and not throttle.due()
