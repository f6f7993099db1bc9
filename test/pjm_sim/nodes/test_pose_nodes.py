"""``pjm_sim`` and ``pjm_reference`` under task pose (doc/pose.md), over real rclpy topics: the simulator's
6 x n /pjm/true_jacobian with ``task: pose``, and the goal pose on /pjm/reference_pose, checked against
numpy quaternions (test/pose_check.py), none of the package's maths."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Quaternion
from pose_check import qexp, qmul
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

from pjm_control import interface as itf
from pjm_control.nodes.ros_adapters import stamp_msg, stamp_ns
from pjm_sim.nodes.reference import ReferenceNode, goal_frame
from pjm_sim.nodes.sim import SimNode
from pjm_sim.plant import Simulator
from pjm_sim.recording import TfSerializer, deserialize
from pjm_sim.run_config import SimParams
from pjm_sim.visualization import GOAL_FRAME, goal_transform
from ros_harness import Harness


def _true_jacobians(ros: Harness, task: str) -> tuple[Float64MultiArray, np.ndarray]:
    """The first /pjm/true_jacobian of a lockstep simulator with ``task``, and the plant's 6 x n at q0."""
    probe = ros.add(rclpy.create_node(f'probe_{task}', context=ros.context))
    got: list[Float64MultiArray] = []
    probe.create_subscription(Float64MultiArray, itf.TRUE_JACOBIAN.lstrip('/'), got.append, 10)
    probe.create_subscription(JointState, 'joint_states', lambda m: None, 10)
    probe.create_subscription(PoseStamped, 'ee_pose', lambda m: None, 10)
    probe.create_publisher(Float64MultiArray, 'velocity_controller/commands', 10)
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter('mode', value='lockstep'),
                                                                   Parameter('task', value=task)]))
    assert sim.params.task == task
    assert ros.spin_until(lambda: bool(got), timeout=20.0)
    with Simulator(SimParams(mode='lockstep')) as plant:
        state = plant.reset()
        J6 = np.asarray(plant.pose_jacobian(plant.true_state.q))
        assert np.array_equal(J6[:3], state.jacobian)
    return got[0], J6


def test_the_simulator_publishes_the_6_row_true_jacobian_under_task_pose(ros: Harness) -> None:
    msg, J6 = _true_jacobians(ros, 'pose')
    assert [d.size for d in msg.layout.dim] == [6, J6.shape[1]]
    assert np.array(msg.data).tobytes() == J6.reshape(-1).tobytes()


def test_the_simulator_keeps_the_3_row_true_jacobian_by_default(ros: Harness) -> None:
    msg, J6 = _true_jacobians(ros, 'position')
    assert [d.size for d in msg.layout.dim] == [3, J6.shape[1]]
    assert np.array(msg.data).tobytes() == J6[:3].reshape(-1).tobytes()


def test_the_reference_publishes_the_goal_pose(ros: Harness) -> None:
    r = np.array([0.2, -0.15, 0.25])
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=[
        Parameter('sample_time', value=0.01), Parameter('goal_orientation_offset', value=r.tolist())]))
    probe = ros.add(rclpy.create_node('pose_probe', context=ros.context))
    poses = probe.create_publisher(PoseStamped, 'ee_pose', 10)
    got: list[PoseStamped] = []
    points: list[PointStamped] = []
    probe.create_subscription(PoseStamped, itf.REFERENCE_POSE.lstrip('/'), got.append, 10)
    probe.create_subscription(PointStamped, itf.REFERENCE.lstrip('/'), points.append, 10)
    assert ros.spin_until(lambda: poses.get_subscription_count() > 0 and node.count_subscribers(
        itf.REFERENCE_POSE) > 0)
    q0 = np.array([0.0, 0.7071067811865476, 0.0, 0.7071067811865476])  # x y z w
    for k in range(2):
        msg = PoseStamped(header=Header(stamp=stamp_msg(k * 10_000_000), frame_id='odom'))
        msg.pose.position = Point(x=0.45, y=0.0, z=0.33)
        msg.pose.orientation = Quaternion(x=q0[0], y=q0[1], z=q0[2], w=q0[3])
        poses.publish(msg)
    assert ros.spin_until(lambda: len(got) == 2 and len(points) == 2)
    goal = qmul(qexp(r), q0)  # R_goal = Exp(r) R_0
    for msg, point in zip(got, points):
        o, p = msg.pose.orientation, msg.pose.position
        assert msg.header == point.header  # the same stamp and frame as /pjm/reference
        np.testing.assert_allclose([o.x, o.y, o.z, o.w], goal, atol=1e-12)
        assert (p.x, p.y, p.z) == (point.point.x, point.point.y, point.point.z)  # chi_d


def _goal_pose(k: int) -> PoseStamped:
    goal = PoseStamped(header=Header(stamp=stamp_msg(k * 10_000_000 + 1), frame_id='odom'))
    goal.pose.position = Point(x=0.45, y=-0.1, z=0.33 + k)
    goal.pose.orientation = Quaternion(x=0.1, y=0.7, z=-0.1, w=0.7)
    return goal


def test_the_live_goal_frame_is_the_one_the_recorder_derives() -> None:
    """The reference node's /tf goal frame carries the goal pose, its stamp and frames: the values of the
    message the recorder derives from /pjm/reference_pose (and the core engine records)."""
    goal = _goal_pose(2)
    live = goal_frame(goal)
    derived = deserialize(bytes(TfSerializer()(stamp_ns(goal.header.stamp), [goal_transform('odom', (
        0.45, -0.1, 2.33, 0.1, 0.7, -0.1, 0.7))])), 'tf2_msgs/msg/TFMessage').transforms[0]
    assert live.header == goal.header and live.child_frame_id == derived.child_frame_id == GOAL_FRAME
    assert (live.header.stamp.sec, live.header.stamp.nanosec, live.header.frame_id) == (
        derived.header.stamp.sec, derived.header.stamp.nanosec, derived.header.frame_id)
    t, r = live.transform.translation, live.transform.rotation
    d, e = derived.transform.translation, derived.transform.rotation
    assert (t.x, t.y, t.z, r.x, r.y, r.z, r.w) == (d.x, d.y, d.z, e.x, e.y, e.z, e.w)


def test_the_reference_broadcasts_the_goal_frame_on_tf(ros: Harness) -> None:
    """Live, for RViz: one /tf message with the goal frame per goal pose (where tf2_msgs is importable: a ROS
    install, colcon test; the PyPI wheels have none, and nothing can publish /tf there)."""
    tf2 = pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs is not importable (PyPI): no live /tf')
    node = ros.add(ReferenceNode(context=ros.context, parameter_overrides=[
        Parameter('sample_time', value=0.01), Parameter('goal_orientation_offset', value=[0.2, -0.15, 0.25])]))
    probe = ros.add(rclpy.create_node('tf_probe', context=ros.context))
    poses = probe.create_publisher(PoseStamped, 'ee_pose', 10)
    goals: list[PoseStamped] = []
    frames: list[object] = []
    probe.create_subscription(PoseStamped, itf.REFERENCE_POSE.lstrip('/'), goals.append, 10)
    probe.create_subscription(tf2.TFMessage, 'tf', frames.append, 10)
    assert ros.spin_until(lambda: poses.get_subscription_count() > 0 and node.count_subscribers('/tf') > 0)
    for k in range(2):
        poses.publish(_goal_pose(k))  # an /ee_pose: the goal pose answers it, same stamp
    assert ros.spin_until(lambda: len(goals) == 2 and len(frames) == 2)  # the positive sentinel
    for goal, tf in zip(goals, frames):
        assert tf.transforms == [goal_frame(goal)]
