"""The ``pjm_sim`` node over real rclpy topics: lockstep, bad commands, reset, realtime."""

from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from pjm_control.controller_params import YOUBOT_JOINT_NAMES
from pjm_control.interface import step_stamp_ns as stamp_of
from pjm_control.nodes.ros_adapters import stamp_ns
from pjm_sim.lockstep import max_steps
from pjm_sim.nodes.sim import SimNode
from pjm_sim.plant import YOUBOT_Q0
from ros_harness import Harness

N = len(YOUBOT_JOINT_NAMES)


class Driver:
    """Sends commands and collects states like a controller would."""

    def __init__(self, ros: Harness) -> None:
        self.node = ros.add(rclpy.create_node('driver', context=ros.context))
        self.cmd = self.node.create_publisher(Float64MultiArray, 'velocity_controller/commands', 10)
        self.states: list[JointState] = []
        self.poses: list[PoseStamped] = []
        self.clocks: list[int] = []
        self.node.create_subscription(JointState, 'joint_states', self.states.append, 100)
        self.node.create_subscription(PoseStamped, 'ee_pose', self.poses.append, 100)
        self.node.create_subscription(Clock, 'clock', lambda m: self.clocks.append(stamp_ns(m.clock)), 100)
        self.ros = ros

    def send(self, values: list[float]) -> None:
        self.cmd.publish(Float64MultiArray(data=[float(v) for v in values]))

    def step(self, values: list[float]) -> JointState:
        """Send one command and wait for the next state (lockstep)."""
        before = len(self.states)
        self.send(values)
        assert self.ros.spin_until(lambda: len(self.states) > before), 'no state after a command'
        return self.states[-1]


def _sim(ros: Harness, **params: object) -> SimNode:
    """A simulator node, in lockstep unless ``mode`` is given (the default mode is realtime)."""
    params = {'mode': 'lockstep', **params}
    return ros.add(SimNode(context=ros.context,
                           parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))


def test_stamps_and_step_count() -> None:
    assert stamp_of(0, 0.01) == 0 and stamp_of(3000, 0.01) == 30_000_000_000
    assert stamp_of(7, 0.004) == 28_000_000
    assert max_steps(0.0, 0.01) is None and max_steps(2.0, 0.01) == 200 and max_steps(0.015, 0.01) == 1


def test_lockstep_publishes_t0_then_one_state_per_command(ros: Harness, capfd) -> None:
    driver = Driver(ros)
    sim = _sim(ros, duration=0.03)
    assert ros.spin_until(lambda: driver.states and driver.poses)
    first = driver.states[0]
    assert stamp_ns(first.header.stamp) == 0 and list(first.name) == list(YOUBOT_JOINT_NAMES)
    np.testing.assert_allclose(first.position, YOUBOT_Q0, atol=1e-12)
    assert driver.poses[0].header.frame_id == 'odom'
    states = [driver.step([0.1] + [0.0] * (N - 1)) for _ in range(3)]
    assert [stamp_ns(s.header.stamp) for s in states] == [10_000_000, 20_000_000, 30_000_000]
    assert states[-1].position[0] == pytest.approx(0.003, abs=1e-6)
    # duration 0.03 s reached: the next command is ignored (the sim says so when it arrives)
    driver.send([0.1] + [0.0] * (N - 1))
    seen: list[str] = []
    assert ros.spin_until(lambda: seen.append(capfd.readouterr().err) or 'duration reached' in ''.join(seen))
    assert stamp_ns(driver.states[-1].header.stamp) == 30_000_000 and sim.steps == 3
    assert max(driver.clocks) == 30_000_000


def test_initial_state_is_republished_until_a_command_arrives(ros: Harness) -> None:
    driver = Driver(ros)
    sim = ros.add(SimNode(context=ros.context, republish_period=0.05,
                          parameter_overrides=[Parameter('mode', value='lockstep')]))
    assert ros.spin_until(lambda: len(driver.states) >= 2, timeout=10.0)
    assert all(stamp_ns(s.header.stamp) == 0 for s in driver.states)
    # Step on for several re-publication periods (distinct commands: an equal one at k = 1 would be
    # taken for a late answer to a copy): every state after the first step is the next stamp.
    start = time.monotonic()
    while time.monotonic() - start < 0.3 or sim.steps < 5:
        driver.step([0.001 * (sim.steps + 1)] + [0.0] * (N - 1))
    stamps = [stamp_ns(s.header.stamp) for s in driver.states]
    after = stamps[stamps.index(10_000_000):]
    assert after == [stamp_of(k, 0.01) for k in range(1, sim.steps + 1)]


@pytest.mark.parametrize('bad', [[float('nan')] + [0.3] * (N - 1), [0.3] * (N - 1) + [float('inf')],
                                 [0.3] * (N - 1), [0.3] * (N + 1), []])
def test_bad_command_applies_zero_velocity(ros: Harness, bad: list[float]) -> None:
    driver = Driver(ros)
    _sim(ros)
    assert ros.spin_until(lambda: bool(driver.states))
    q0 = np.array(driver.states[0].position)
    state = driver.step(bad)  # still steps in lockstep
    assert stamp_ns(state.header.stamp) == 10_000_000
    np.testing.assert_allclose(state.position, q0, atol=1e-9)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-9)


def test_reset_service_republishes_t0(ros: Harness) -> None:
    driver = Driver(ros)
    sim = _sim(ros)
    assert ros.spin_until(lambda: bool(driver.states))
    for _ in range(3):
        driver.step([0.2] * N)
    assert sim.steps == 3
    client = driver.node.create_client(Trigger, '/pjm_sim/reset')
    assert ros.spin_until(client.service_is_ready)
    count = len(driver.states)
    future = client.call_async(Trigger.Request())
    assert ros.spin_until(lambda: future.done() and len(driver.states) > count)
    assert future.result().success and sim.steps == 0
    state = driver.states[count]
    assert stamp_ns(state.header.stamp) == 0
    np.testing.assert_allclose(state.position, YOUBOT_Q0, atol=1e-12)


def test_realtime_holds_the_command_then_zeros_after_the_timeout(ros: Harness) -> None:
    driver = Driver(ros)
    _sim(ros, mode='realtime', command_timeout=0.3)
    assert ros.spin_until(lambda: len(driver.states) >= 5)  # steps on its own, with zero velocity
    assert abs(driver.states[-1].position[0]) < 1e-9
    sent = time.monotonic()
    driver.send([0.2] + [0.0] * (N - 1))
    assert ros.spin_until(lambda: driver.states[-1].position[0] > 1e-4)
    # the command is held, then the base stops: x no longer changes
    assert ros.spin_until(lambda: time.monotonic() - sent > 0.5
                          and abs(driver.states[-1].position[0] - driver.states[-3].position[0]) < 1e-9
                          and abs(driver.states[-1].velocity[0]) < 1e-9)
    held = driver.states[-1].position[0]
    # 0.2 m/s for at most 0.3 s of wall time (sim time never runs ahead of wall time at RTF 1)
    assert 0.0 < held <= 0.2 * 0.3 + 0.2 * 0.02
    # and for more than one step (Ts = 0.01 s): how many steps the wall timer makes in the 0.3 s depends
    # on the machine's load (4 were seen at load 24), so the bound asks for two, not for the whole hold
    assert held >= 0.2 * 0.01 * 1.5
    stamps = [stamp_ns(s.header.stamp) for s in driver.states]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)


def test_late_first_command_does_not_leave_the_loop_one_behind(ros: Harness):
    """t = 0 is re-published while the controller is busy; its late answers must not each step."""
    from rclpy.executors import SingleThreadedExecutor

    from pjm_control.nodes.controller import ControllerNode
    from pjm_sim.nodes.reference import ReferenceNode

    sim = ros.add(SimNode(context=ros.context, republish_period=0.2,
                          parameter_overrides=[Parameter('mode', value='lockstep')]))
    slow = SingleThreadedExecutor(context=ros.context)
    controller = ControllerNode(context=ros.context, parameter_overrides=[Parameter('autostart', value=True)])
    reference = ReferenceNode(context=ros.context, parameter_overrides=[Parameter('sample_time', value=0.01)])
    for node in (controller, reference):
        slow.add_node(node)
    try:
        # Only the simulator runs: it re-publishes t = 0 a few times, unanswered.
        assert ros.spin_until(lambda: sim.republished >= 3, timeout=20.0)
        deadline = time.monotonic() + 20.0
        while sim.steps < 100 and time.monotonic() < deadline:
            ros.executor.spin_once(timeout_sec=0.0)
            slow.spin_once(timeout_sec=0.0)
        assert sim.steps >= 100
        for _ in range(50):  # let the last command in flight arrive
            ros.executor.spin_once(timeout_sec=0.0)
            slow.spin_once(timeout_sec=0.0)
        assert abs(sim.steps - controller.controller.k) <= 1
    finally:
        slow.shutdown()
        controller.destroy_node()
        reference.destroy_node()


PANDA_ARM = [f'panda_joint{i}' for i in range(1, 8)]
PANDA_FINGERS = ['panda_finger_joint1', 'panda_finger_joint2']


def test_command_joints_set_the_command_and_the_others_are_held(ros: Harness) -> None:
    driver = Driver(ros)
    sim = _sim(ros, urdf_path='franka_panda/panda.urdf', ee_link='panda_grasptarget', command_joints=PANDA_ARM,
               q0_joints=['panda_joint4'] + PANDA_FINGERS, q0=[-2.0, 0.02, 0.02])
    assert sim.command_joints == PANDA_ARM and sim.joint_names == PANDA_ARM + PANDA_FINGERS
    assert ros.spin_until(lambda: bool(driver.states))
    assert list(driver.states[0].name) == PANDA_ARM + PANDA_FINGERS  # held joints are published too
    np.testing.assert_array_equal(driver.states[0].position, [0, 0, 0, -2.0, 0, 0, 0, 0.02, 0.02])
    for _ in range(3):
        state = driver.step([0.3] * 7)
    np.testing.assert_allclose(state.position[:7], np.array([0, 0, 0, -2.0, 0, 0, 0]) + 0.009, atol=1e-6)
    np.testing.assert_allclose(state.position[7:], [0.02, 0.02], atol=1e-12)
    state = driver.step([0.3] * 9)  # every movable joint: the wrong length, refused (zero velocity)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-9)
    assert sim.state.jacobian.shape == (3, 7)


def test_an_unavailable_lifecycle_transition_by_id_is_refused(ros: Harness) -> None:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    driver = Driver(ros)
    _sim(ros, mode='realtime')  # active from the start
    client = driver.node.create_client(ChangeState, '/pjm_sim/change_state')
    assert ros.spin_until(client.service_is_ready)
    answers = []
    for transition in (Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_CONFIGURE, 99,
                       Transition.TRANSITION_DEACTIVATE):
        request = ChangeState.Request()
        request.transition.id = transition
        future = client.call_async(request)
        assert ros.spin_until(future.done)
        answers.append(future.result().success)
    assert answers == [False, False, False, True]  # the node survived the refusals and deactivates
