"""The ``pjm_controller`` node over real rclpy topics, with a fake state publisher.

Each test runs in a fresh rclpy Context with one SingleThreadedExecutor; waits poll with
deadlines.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Vector3, Vector3Stamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import Trigger

from executables import executable
from pjm_control import interface
from pjm_control.controller import PJMController
from pjm_control.controller_params import YOUBOT_JOINT_NAMES, ControllerParams
from pjm_control.interface import QOS_PUBLISH, matrix_layout, vector_layout
from pjm_control.nodes.controller import ControllerNode
from pjm_control.nodes.ros_adapters import layout_msg, qos_profile, stamp_msg
from ros_harness import Harness

N = len(YOUBOT_JOINT_NAMES)
Q0 = np.array([0.0, 0.0, 0.0, 2.9, 0.96, -1.3, 3.0, 2.9])
CHI0 = np.array([0.45, 0.0, 0.33])
GOAL = CHI0 + np.array([0.4, 0.3, -0.1])


class FakeGraph:
    """Publishes the controller's inputs and collects its outputs."""

    def __init__(self, ros: Harness) -> None:
        self.node = ros.add(rclpy.create_node('fake_graph', context=ros.context))
        self.js = self.node.create_publisher(JointState, 'joint_states', 10)
        self.pose = self.node.create_publisher(PoseStamped, 'ee_pose', 10)
        self.ref = self.node.create_publisher(PointStamped, 'pjm/reference', 10)
        self.refv = self.node.create_publisher(Vector3Stamped, 'pjm/reference_velocity', 10)
        self.commands: list[np.ndarray] = []
        self.errors: list[Vector3Stamped] = []
        self.jacobians: list[Float64MultiArray] = []
        self.command_layouts: list[object] = []
        self.node.create_subscription(Float64MultiArray, 'velocity_controller/commands', self._on_command, 100)
        self.node.create_subscription(Vector3Stamped, 'pjm/error', self.errors.append, 100)
        self.node.create_subscription(Float64MultiArray, 'pjm/jacobian', self.jacobians.append, 100)
        self.ros = ros

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.commands.append(np.array(msg.data))
        self.command_layouts.append(msg.layout)

    def wait_matched(self) -> None:
        assert self.ros.spin_until(lambda: all(p.get_subscription_count() > 0
                                               for p in (self.js, self.pose, self.ref, self.refv))
                                   and self.node.count_publishers('/pjm/error') > 0)

    def send(self, k: int, q: np.ndarray, chi: np.ndarray, chi_d: np.ndarray, *,
             names: tuple[str, ...] = YOUBOT_JOINT_NAMES, order: str = 'jprv') -> None:
        header = Header(stamp=stamp_msg(k * 10_000_000), frame_id='odom')
        msgs = {
            'j': lambda: self.js.publish(JointState(header=header, name=list(names),
                                                    position=[float(v) for v in q])),
            'p': lambda: self.pose.publish(_pose(header, chi)),
            'r': lambda: self.ref.publish(PointStamped(header=header, point=Point(
                x=float(chi_d[0]), y=float(chi_d[1]), z=float(chi_d[2])))),
            'v': lambda: self.refv.publish(Vector3Stamped(header=header, vector=Vector3())),
        }
        for c in order:
            msgs[c]()


def _pose(header: Header, chi: np.ndarray) -> PoseStamped:
    msg = PoseStamped(header=header)
    msg.pose.position = Point(x=float(chi[0]), y=float(chi[1]), z=float(chi[2]))
    return msg


def _controller(ros: Harness, **params: object) -> ControllerNode:
    params.setdefault('state_timeout', 30.0)  # no zero commands from a slow test machine
    params.setdefault('autostart', True)
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=overrides,
                                  state_qos=qos_profile(QOS_PUBLISH)))


Rig = Callable[..., tuple[FakeGraph, ControllerNode]]


@pytest.fixture
def rig(ros: Harness) -> Rig:
    """``rig(**params)``: a fake graph and a controller node with ``params``, matched."""
    def start(**params: object) -> tuple[FakeGraph, ControllerNode]:
        graph = FakeGraph(ros)
        node = _arm_controller(ros, **params) if params.pop('arm', False) else _controller(ros, **params)
        graph.wait_matched()
        return graph, node
    return start


def _stamps(msgs: list[Vector3Stamped]) -> list[int]:
    return [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs]


def test_parameters_are_declared_with_descriptors(ros: Harness) -> None:
    node = _controller(ros)
    assert node.params == ControllerParams(state_timeout=30.0, autostart=True)
    xi = node.describe_parameter('xi')
    assert 'eq. 12' in xi.description and xi.floating_point_range[0].to_value == 1.0
    assert '(0, 1)' in xi.additional_constraints
    assert 'one of' in node.describe_parameter('fren_shape').additional_constraints
    assert node.get_parameter('init_matrix').type_ == Parameter.Type.DOUBLE_ARRAY
    assert node.get_parameter('state_timeout').value == 30.0


def test_refused_parameter_change_keeps_the_old_value(ros: Harness) -> None:
    node = _controller(ros)
    result = node.set_parameters([Parameter('xi', value=1.5)])[0]
    assert not result.successful and 'xi' in result.reason
    bad_eta = node.set_parameters([Parameter('eta', value=[3.0, 0.5, 0.1])])[0]
    assert not bad_eta.successful
    assert 'eta[0]' in bad_eta.reason and 'eq. 24' in bad_eta.reason
    c2 = node.set_parameters([Parameter('c2', value=0.9)])[0]  # C1 > C2 (A12)
    assert not c2.successful and 'c2' in c2.reason
    assert node.get_parameter('xi').value == 0.01 and node.params.xi == 0.01
    assert list(node.get_parameter('eta').value) == [0.5726, 0.5745, 0.1045]
    assert node.controller.params == ControllerParams(state_timeout=30.0, autostart=True)


def test_accepted_parameter_change_applies_and_keeps_the_estimate(ros: Harness, rig: Rig) -> None:
    graph, node = rig()
    graph.send(0, Q0, CHI0, GOAL)
    graph.send(1, Q0 + 0.002, CHI0 + 0.001, GOAL)
    assert ros.spin_until(lambda: len(graph.errors) == 2)
    J = node.controller.J_hat.copy()
    result = node.set_parameters([Parameter('xi', value=0.1), Parameter('state_timeout', value=2.0)])[0]
    assert result.successful, result.reason
    assert node.params.xi == 0.1 and node.controller.params.xi == 0.1
    np.testing.assert_array_equal(node.controller.J_hat, J)
    assert node.controller.k == 2


def test_one_step_per_complete_stamp_in_any_order_and_joint_order(ros: Harness, rig: Rig) -> None:
    graph, _ = rig()
    core = PJMController(ControllerParams())
    perm = (3, 0, 7, 1, 5, 2, 6, 4)
    names = tuple(YOUBOT_JOINT_NAMES[i] for i in perm)
    q1 = Q0 + 0.002 * np.arange(N)
    expected = [core.step(Q0, CHI0, GOAL).omega, core.step(q1, CHI0 + 0.001, GOAL).omega]
    graph.send(0, Q0[list(perm)], CHI0, GOAL, names=names, order='vrpj')
    assert ros.spin_until(lambda: len(graph.commands) == 1)
    graph.send(0, Q0, CHI0, GOAL)  # a repeat of the processed stamp: re-published, no step
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    graph.send(1, q1[list(perm)], CHI0 + 0.001, GOAL, names=names, order='pjvr')
    assert ros.spin_until(lambda: len(graph.commands) == 3)
    graph.send(2, q1, CHI0 + 0.002, GOAL)  # sentinel: once its step is out, nothing earlier is in flight
    assert ros.spin_until(lambda: len(graph.errors) == 4 and len(graph.commands) >= 4)
    assert len(graph.commands) == 4
    np.testing.assert_array_equal(graph.commands[0], expected[0])
    np.testing.assert_array_equal(graph.commands[1], expected[0])
    np.testing.assert_array_equal(graph.commands[2], expected[1])
    assert _stamps(graph.errors) == [0, 0, 10_000_000, 20_000_000]
    jac = graph.jacobians[-1]
    assert jac.layout == layout_msg(matrix_layout(3, N)) and len(jac.data) == 3 * N
    assert graph.command_layouts[-1] == layout_msg(vector_layout(N))


def test_missing_joint_or_no_reference_means_no_step(ros: Harness, rig: Rig) -> None:
    graph, node = rig()
    graph.send(0, Q0[:7], CHI0, GOAL, names=YOUBOT_JOINT_NAMES[:7])
    graph.send(1, Q0, CHI0, GOAL, order='jpv')  # no reference
    graph.send(2, Q0, CHI0, GOAL)  # sentinel: a complete set after both
    assert ros.spin_until(lambda: len(graph.errors) == 1 and len(graph.commands) >= 1)
    assert _stamps(graph.errors) == [20_000_000] and node.controller.k == 1 and len(graph.commands) == 1
    assert graph.commands[0].tolist() == [0.2] * N  # the first step is k = 0: nothing stepped before


def test_stale_input_gives_zero_commands_once_per_spell(ros: Harness, rig: Rig) -> None:
    graph, node = rig(state_timeout=0.05)
    graph.send(0, Q0, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) >= 2, timeout=10.0)
    assert graph.commands[0].tolist() == [0.2] * N  # omega_0
    assert graph.commands[1].tolist() == [0.0] * N  # the watchdog
    for _ in range(3):
        node._check_stale()  # more watchdog ticks in the same spell
    graph.send(1, Q0, CHI0, GOAL)  # sentinel: a good step, which re-arms the watchdog
    assert ros.spin_until(lambda: len(graph.errors) == 2 and len(graph.commands) >= 3)
    assert graph.commands[2].tolist() != [0.0] * N  # the step's command: no zero in between
    assert ros.spin_until(lambda: len(graph.commands) >= 4, timeout=10.0)
    assert graph.commands[3].tolist() == [0.0] * N


def test_nan_state_gives_zero_command(ros: Harness, rig: Rig) -> None:
    graph, node = rig()
    graph.send(0, Q0, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 1)
    bad = Q0.copy()
    bad[2] = float('nan')
    graph.send(1, bad, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    assert graph.commands[1].tolist() == [0.0] * N
    graph.send(2, Q0, np.array([np.nan, 0.0, 0.3]), GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 3)
    assert graph.commands[2].tolist() == [0.0] * N
    assert len(graph.errors) == 1 and node.controller.k == 1
    graph.send(3, Q0 + 0.001, CHI0, GOAL)  # a good state steps again
    assert ros.spin_until(lambda: len(graph.errors) == 2)
    assert np.isfinite(graph.commands[3]).all() and node.controller.k == 2


def test_reset_service_restores_the_initial_estimate(ros: Harness, rig: Rig) -> None:
    graph, node = rig()
    graph.send(0, Q0, CHI0, GOAL)
    graph.send(1, Q0 + 0.01, CHI0 + 0.003, GOAL)
    assert ros.spin_until(lambda: len(graph.errors) == 2)
    assert not np.array_equal(node.controller.J_hat, node.controller.J0)
    client = graph.node.create_client(Trigger, '/pjm_controller/reset')
    assert ros.spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert ros.spin_until(future.done)
    assert future.result().success
    assert node.controller.k == 0
    np.testing.assert_array_equal(node.controller.J_hat, node.controller.J0)


def test_time_going_back_restarts_the_controller(ros: Harness, rig: Rig) -> None:
    graph, node = rig()
    graph.send(0, Q0, CHI0, GOAL)
    graph.send(1, Q0 + 0.01, CHI0 + 0.003, GOAL)
    assert ros.spin_until(lambda: len(graph.errors) == 2)
    graph.send(0, Q0, CHI0, GOAL, order='rvpj')  # the simulator was reset
    assert ros.spin_until(lambda: len(graph.errors) == 3)
    assert node.controller.k == 1 and graph.commands[-1].tolist() == [0.2] * N


def test_never_subscribes_the_true_jacobian(ros: Harness) -> None:
    node = _controller(ros)
    topics = {s.topic_name for s in node.subscriptions}
    assert interface.TRUE_JACOBIAN not in topics
    assert {interface.JOINT_STATES, interface.EE_POSE, interface.REFERENCE, interface.REFERENCE_VELOCITY} <= topics
    assert {p.topic_name for p in node.publishers} >= {
        t.name for t in interface.TOPICS if t.publisher == 'pjm_controller'}


def test_bad_parameter_file_exits_with_one_line(tmp_path: Path) -> None:
    params = tmp_path / 'bad.yaml'
    params.write_text('pjm_controller:\n  ros__parameters:\n    eta: [3.0, 0.5, 0.1]\n')
    exe = executable('pjm_controller')
    proc = subprocess.run([str(exe), '--ros-args', '--params-file', str(params)], env=os.environ.copy(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and 'eta[0]' in lines[0] and 'Traceback' not in proc.stderr, proc.stderr


def _lifecycle_client(ros: Harness, graph: FakeGraph) -> Any:
    """One /pjm_controller/change_state client, discovered once (a new client per call must be
    discovered again, which under load could outlast the deadline)."""
    from lifecycle_msgs.srv import ChangeState

    client = graph.node.create_client(ChangeState, '/pjm_controller/change_state')
    assert ros.spin_until(client.service_is_ready)
    return client


def _change_state(ros: Harness, client: Any, transition: int | str) -> bool:
    """Request a transition by id (int) or by label (str); True if the node made it."""
    from lifecycle_msgs.srv import ChangeState

    request = ChangeState.Request()
    if isinstance(transition, str):
        request.transition.label = transition
    else:
        request.transition.id = transition
    future = client.call_async(request)
    assert ros.spin_until(future.done)
    return future.result().success


def test_lifecycle_configure_activate_deactivate_over_the_services(ros: Harness, rig: Rig) -> None:
    from lifecycle_msgs.msg import Transition

    graph, node = rig(autostart=False)
    assert node.controller is None and not node.active
    client = _lifecycle_client(ros, graph)
    graph.send(0, Q0, CHI0, GOAL)  # unconfigured
    assert _change_state(ros, client, Transition.TRANSITION_CONFIGURE)
    assert node.controller is not None and not node.active
    graph.send(1, Q0, CHI0, GOAL)  # inactive
    assert _change_state(ros, client, Transition.TRANSITION_ACTIVATE)
    graph.send(2, Q0, CHI0, GOAL)
    graph.send(3, Q0 + 0.01, CHI0 + 0.003, GOAL)
    assert ros.spin_until(lambda: len(graph.errors) == 2 and len(graph.commands) >= 2)
    assert _stamps(graph.errors) == [20_000_000, 30_000_000]  # stamps 0 and 1 stepped nothing
    assert graph.commands[0].tolist() == [0.2] * N and len(graph.commands) == 2  # activation starts at k = 0
    assert not np.array_equal(node.controller.J_hat, node.controller.J0)
    assert _change_state(ros, client, Transition.TRANSITION_DEACTIVATE)
    assert ros.spin_until(lambda: len(graph.commands) == 3)
    assert graph.commands[2].tolist() == [0.0] * N  # deactivate commands zero once
    graph.send(4, Q0, CHI0, GOAL)  # inactive again
    assert _change_state(ros, client, Transition.TRANSITION_ACTIVATE)  # re-activation: J_hat(0) again
    np.testing.assert_array_equal(node.controller.J_hat, node.controller.J0)
    assert node.controller.k == 0
    graph.send(5, Q0, CHI0, GOAL)  # sentinel
    assert ros.spin_until(lambda: len(graph.errors) == 3 and len(graph.commands) >= 4)
    assert _stamps(graph.errors)[2] == 50_000_000 and len(graph.commands) == 4  # stamp 4 stepped nothing
    assert graph.commands[3].tolist() == [0.2] * N


def test_configure_fails_on_a_rank_deficient_initial_jacobian(ros: Harness) -> None:
    from lifecycle_msgs.msg import Transition

    from pjm_control.errors import ControlError

    zeros = [0.0] * (3 * N)
    node = _controller(ros, autostart=False, init_method='matrix', init_matrix=zeros)
    assert node.trigger_configure() != Transition.TRANSITION_CALLBACK_SUCCESS and node.controller is None
    with pytest.raises(ControlError, match='configure failed'):
        _controller(ros, init_method='matrix', init_matrix=zeros)


PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))
PANDA_STATE = PANDA_ARM + ('panda_finger_joint1', 'panda_finger_joint2')


def _arm_controller(ros: Harness, **params: object) -> ControllerNode:
    return _controller(ros, joint_names=list(PANDA_ARM), init_joint_types=['revolute'] * 7,
                       init_joint_axes=['z', 'any', 'any', 'any', 'any', 'any', 'none'],
                       init_b0=[0.0, 0.05, 0.0, 0.03, 0.0, 0.02, 0.0], init_c0=[0.05, 0.0, 0.03, 0.0, 0.02, 0.0, 0.0],
                       init_d0=[0.0, -0.05, 0.0, 0.05, 0.0, -0.01, 0.0], **params)


def test_joint_states_with_held_joints_are_mapped_by_name(ros: Harness, rig: Rig) -> None:
    """/joint_states carries two held fingers beyond the 7 commanded joints: the command has 7 values."""
    graph, node = rig(arm=True)
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    graph.send(0, np.append(q, [0.02, 0.02]), CHI0, GOAL, names=PANDA_STATE)
    graph.send(1, np.append(q + 0.001, [0.02, 0.02]), CHI0 + 0.001, GOAL, names=PANDA_STATE)
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    core = PJMController(node.params)
    expected = [core.step(q, CHI0, GOAL).omega, core.step(q + 0.001, CHI0 + 0.001, GOAL).omega]
    np.testing.assert_array_equal(graph.commands[0], expected[0])
    np.testing.assert_array_equal(graph.commands[1], expected[1])
    assert graph.commands[0][6] == 0.0  # panda_joint7 has axis none: omega(0) = 0


def test_joint_names_the_state_lacks_are_refused_naming_both_lists(ros: Harness, rig: Rig, capfd) -> None:
    """All a node can check: its joint_names against the names /joint_states carries (the command
    names no joints; pjm run compares joint_names with the simulator's command_joints)."""
    graph, _ = rig(arm=True)
    graph.send(0, Q0, CHI0, GOAL)  # a youBot's /joint_states
    seen: list[str] = []
    assert ros.spin_until(lambda: seen.append(capfd.readouterr().err) or 'no step' in ''.join(seen), timeout=5.0)
    line = next(x for x in ''.join(seen).splitlines() if 'no step' in x)
    assert f"joint_names {list(PANDA_ARM)} differ from the joints /joint_states carries {list(YOUBOT_JOINT_NAMES)}" \
        in line and 'pjm_sim command_joints' in line
    graph.send(1, Q0, CHI0, GOAL)
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02, 0.02])
    graph.send(2, q, CHI0, GOAL, names=PANDA_STATE)  # sentinel: an arm state steps
    assert ros.spin_until(lambda: len(graph.errors) == 1 and len(graph.commands) >= 1)
    assert _stamps(graph.errors) == [20_000_000] and len(graph.commands) == 1  # the youBot states did not


def _state_label(ros: Harness, graph: FakeGraph) -> str:
    from lifecycle_msgs.srv import GetState

    client = graph.node.create_client(GetState, '/pjm_controller/get_state')
    assert ros.spin_until(client.service_is_ready)
    future = client.call_async(GetState.Request())
    assert ros.spin_until(future.done)
    return future.result().current_state.label


def test_every_change_state_request_is_answered_and_leaving_active_commands_zero(ros: Harness, rig: Rig) -> None:
    """By id, rclpy 7.1.6 raises 'Transition is not registered' for an unavailable transition: the
    node refuses it instead, and stays up."""
    from lifecycle_msgs.msg import Transition as T

    graph, node = rig(autostart=False)
    client = _lifecycle_client(ros, graph)
    assert not _change_state(ros, client, T.TRANSITION_ACTIVATE)  # before configure
    assert not _change_state(ros, client, 'activate')
    assert _change_state(ros, client, T.TRANSITION_CONFIGURE)
    assert not _change_state(ros, client, T.TRANSITION_CONFIGURE)  # twice
    assert not _change_state(ros, client, 99)
    assert _change_state(ros, client, T.TRANSITION_ACTIVATE)
    graph.send(0, Q0, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 1)
    assert _change_state(ros, client, T.TRANSITION_ACTIVE_SHUTDOWN)
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    assert graph.commands[1].tolist() == [0.0] * N  # shutdown from active commands zero
    for transition in (T.TRANSITION_ACTIVATE, T.TRANSITION_CONFIGURE, 99):  # after shutdown
        assert not _change_state(ros, client, transition)
    assert not _change_state(ros, client, 'activate')
    assert _state_label(ros, graph) == 'finalized' and node.controller is None


def test_an_error_while_leaving_active_commands_zero(ros: Harness, rig: Rig, monkeypatch) -> None:
    from lifecycle_msgs.msg import Transition as T

    graph, node = rig()
    client = _lifecycle_client(ros, graph)
    graph.send(0, Q0, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 1)
    stop, calls = node._stop, []

    def failing_once() -> None:
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError('deactivation failed')
        stop()

    monkeypatch.setattr(node, '_stop', failing_once)
    assert not _change_state(ros, client, T.TRANSITION_DEACTIVATE)  # on_deactivate raised: on_error
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    assert graph.commands[1].tolist() == [0.0] * N
    assert _state_label(ros, graph) == 'unconfigured' and not node.active


def test_an_exception_in_a_control_step_commands_zero(ros: Harness, rig: Rig, monkeypatch) -> None:
    graph, node = rig()
    graph.send(0, Q0, CHI0, GOAL)
    assert ros.spin_until(lambda: len(graph.commands) == 1)

    def broken(*args: object) -> None:
        raise RuntimeError('a bug in the step')

    monkeypatch.setattr(node.controller, 'step', broken)
    graph.send(1, Q0, CHI0, GOAL)
    with pytest.raises(RuntimeError, match='a bug in the step'):
        ros.spin_until(lambda: False, timeout=10.0)
    assert ros.spin_until(lambda: len(graph.commands) == 2)
    assert graph.commands[1].tolist() == [0.0] * N


def test_a_flood_of_bogus_reference_stamps_does_not_stop_the_loop(ros: Harness, rig: Rig, capfd) -> None:
    """Lockstep from t = 2 s with 28 /pjm/reference messages of bogus stamps (up to 4 s ahead, 1.5-2 s
    behind) before every real one: every real stamp still steps, once, and the drops are counted."""
    graph, node = rig()
    rng = np.random.default_rng(7)
    first, steps = 200, 12
    for k in range(first, first + steps):
        t = k * 10_000_000
        graph.send(k, Q0 + 1e-4 * k, CHI0, GOAL, order='jp')
        ahead, behind = rng.integers(2 * 10**7, 4 * 10**9, 24), rng.integers(-2 * 10**9, -15 * 10**8, 4)
        for bogus in np.concatenate([ahead, behind]):  # 336 in all: more than max_pending
            header = Header(stamp=stamp_msg(int(t + bogus)), frame_id='odom')
            graph.ref.publish(PointStamped(header=header, point=Point(x=1.0)))
        graph.send(k, Q0 + 1e-4 * k, CHI0, GOAL, order='rv')
        assert ros.spin_until(lambda n=k - first + 1: len(graph.errors) == n), k  # the sentinel: its output
    assert _stamps(graph.errors) == [k * 10_000_000 for k in range(first, first + steps)]
    assert node.controller.k == steps
    sync = node._sync
    assert sync.future > 0 and sync.stale > 0
    assert capfd.readouterr().err.count('inputs dropped so far') < steps  # throttled


FLOODER = r'''
import time
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
rclpy.init()
node = rclpy.create_node('flooder')
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(PointStamped, 'pjm/reference', qos)
msg, ns, sent, start = PointStamped(), 100 * 10**9, 0, time.monotonic()
try:
    while True:  # 2,000 a second (issue 19 saw 2,800), stamps from 100 s on: far ahead of the loop's
        ns = 100 * 10**9 + (ns * 48271) % (3500 * 10**9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
        pub.publish(msg)
        sent += 1
        if sent % 20 == 0:
            time.sleep(max(0.0, sent / 2000 - (time.monotonic() - start)))
except KeyboardInterrupt:
    pass
'''


def test_the_loop_keeps_stepping_while_another_process_floods_the_reference(ros: Harness, rig: Rig) -> None:
    """Another process publishes 2,000 bogus /pjm/reference stamps a second: every real stamp still steps
    (its output is the sentinel), while the flood is seen arriving throughout."""
    import sys

    graph, node = rig()
    graph.send(200, Q0, CHI0, GOAL)  # the anchor: the flood's stamps are then far ahead of it
    assert ros.spin_until(lambda: len(graph.errors) == 1)
    flooder = subprocess.Popen([sys.executable, '-c', FLOODER], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert ros.spin_until(lambda: node._sync.future >= 500, timeout=60.0), 'the flood never arrived'
        for k in range(201, 241):
            # the flood goes on between every two real stamps (a positive sentinel, whatever the load)
            seen = node._sync.future
            assert ros.spin_until(lambda seen=seen: node._sync.future > seen, timeout=30.0), 'the flood stopped'
            graph.send(k, Q0 + 1e-4 * (k - 200), CHI0, GOAL)
            assert ros.spin_until(lambda n=k - 199: len(graph.errors) == n, timeout=30.0), k
    finally:
        flooder.send_signal(subprocess.signal.SIGINT)
        flooder.wait(timeout=30)
    assert _stamps(graph.errors) == [k * 10_000_000 for k in range(200, 241)]
    assert node.controller.k == 41
