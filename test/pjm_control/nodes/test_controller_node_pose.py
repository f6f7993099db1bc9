"""The ``pjm_controller`` node under ``task: pose`` (doc/pose.md) over real rclpy topics, with a fake graph:
it steps on /pjm/reference_pose, publishes what the ROS-free pose controller computes (6 x n /pjm/jacobian,
position rows on /pjm/error, orientation rows on the orientation topics), and its task is fixed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Quaternion, Vector3, Vector3Stamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

from pjm_control import interface as itf
from pjm_control.interface import QOS_PUBLISH
from pjm_control.nodes.controller import ControllerNode
from pjm_control.nodes.ros_adapters import overrides_of, qos_profile, stamp_msg
from pjm_control.pose_controller import PoseController, make_controller
from pjm_sim.run_config import RunConfig
from ros_harness import Harness

CONFIG = RunConfig.load(Path(__file__).resolve().parents[3] / 'config' / 'robots' / 'youbot_pose.yaml')
PARAMS = CONFIG.controller.replace(state_timeout=30.0, autostart=True)
Q0 = np.array([0.0, 0.0, 0.0, 2.9, 0.96, -1.3, 3.0, 2.9])
CHI0 = np.array([0.45, 0.0, 0.33, 0.0, 0.7071067811865476, 0.0, 0.7071067811865476])  # x y z, qx qy qz qw
GOAL = np.array([0.5, 0.1, 0.3, 0.0966, 0.7, 0.0, 0.7075])
GOAL[3:] /= np.linalg.norm(GOAL[3:])


def _pose(header: Header, chi: np.ndarray) -> PoseStamped:
    x, y, z, qx, qy, qz, qw = (float(v) for v in chi)
    msg = PoseStamped(header=header)
    msg.pose.position, msg.pose.orientation = Point(x=x, y=y, z=z), Quaternion(x=qx, y=qy, z=qz, w=qw)
    return msg


class PoseGraph:
    """Publishes the pose controller's inputs and collects its outputs."""

    def __init__(self, ros: Harness) -> None:
        self.node = node = ros.add(rclpy.create_node('fake_pose_graph', context=ros.context))
        self.js = node.create_publisher(JointState, 'joint_states', 10)
        self.pose = node.create_publisher(PoseStamped, 'ee_pose', 10)
        self.ref = node.create_publisher(PointStamped, 'pjm/reference', 10)
        self.ref_pose = node.create_publisher(PoseStamped, 'pjm/reference_pose', 10)
        self.refv = node.create_publisher(Vector3Stamped, 'pjm/reference_velocity', 10)
        self.out: dict[str, list[object]] = {}
        for name, cls in ((itf.COMMANDS, Float64MultiArray), (itf.JACOBIAN, Float64MultiArray),
                          (itf.ERROR, Vector3Stamped), (itf.GAINS, Vector3Stamped),
                          (itf.ORIENTATION_ERROR, Vector3Stamped), (itf.ORIENTATION_GAINS, Vector3Stamped),
                          (itf.ORIENTATION_FREN_INPUT, Vector3Stamped)):
            self.out[name] = []
            node.create_subscription(cls, name.lstrip('/'), self.out[name].append, 100)
        self.ros = ros

    def wait_matched(self) -> None:
        assert self.ros.spin_until(lambda: all(p.get_subscription_count() > 0
                                               for p in (self.js, self.pose, self.ref_pose, self.refv))
                                   and self.node.count_publishers(itf.ORIENTATION_ERROR) > 0)

    def send(self, k: int, q: np.ndarray, chi: np.ndarray, goal: np.ndarray, *, pose_reference: bool = True) -> None:
        header = Header(stamp=stamp_msg(k * 10_000_000), frame_id='odom')
        self.js.publish(JointState(header=header, name=list(PARAMS.joint_names), position=[float(v) for v in q]))
        self.pose.publish(_pose(header, chi))
        if pose_reference:
            self.ref_pose.publish(_pose(header, goal))
        else:  # the position task's reference: not what a pose controller steps on
            self.ref.publish(PointStamped(header=header, point=Point(x=float(goal[0]), y=float(goal[1]),
                                                                     z=float(goal[2]))))
        self.refv.publish(Vector3Stamped(header=header, vector=Vector3()))


def _node(ros: Harness) -> ControllerNode:
    return ros.add(ControllerNode(context=ros.context, parameter_overrides=overrides_of(PARAMS),
                                  state_qos=qos_profile(QOS_PUBLISH)))


def _xyz(msg: object) -> list[float]:
    v = msg.vector  # type: ignore[attr-defined]
    return [v.x, v.y, v.z]


def test_the_pose_controller_node_publishes_what_the_pose_controller_computes(ros: Harness) -> None:
    node = _node(ros)
    graph = PoseGraph(ros)
    graph.wait_matched()
    assert isinstance(node.controller, PoseController)
    core = make_controller(PARAMS)
    q1, chi1 = Q0 + 0.002, CHI0 + np.array([0.001, 0.0, -0.001, 0.0, 0.0, 0.0, 0.0])
    chi1[3:] /= np.linalg.norm(chi1[3:])
    nu = np.zeros(6)
    expected = [core.step(Q0, CHI0, GOAL, nu), core.step(q1, chi1, GOAL, nu)]
    graph.send(0, Q0, CHI0, GOAL, pose_reference=False)  # a /pjm/reference does not complete a pose step
    graph.send(1, Q0, CHI0, GOAL)
    graph.send(2, q1, chi1, GOAL)
    out = graph.out
    assert ros.spin_until(lambda: len(out[itf.ORIENTATION_FREN_INPUT]) == 2 and len(out[itf.COMMANDS]) == 2)
    stamps = [m.header.stamp.nanosec for m in out[itf.ORIENTATION_ERROR]]  # type: ignore[attr-defined]
    assert stamps == [10_000_000, 20_000_000] and node.controller.k == 2
    n = len(PARAMS.joint_names)
    for i, e in enumerate(expected):
        assert np.array(out[itf.COMMANDS][i].data).tobytes() == e.omega.tobytes()  # type: ignore[attr-defined]
        J = np.array(out[itf.JACOBIAN][i].data).reshape(6, n)  # type: ignore[attr-defined]
        assert J.tobytes() == e.J_hat.tobytes()
        assert _xyz(out[itf.ERROR][i]) == e.error[:3].tolist()
        assert _xyz(out[itf.GAINS][i]) == e.gains[:3].tolist()
        assert _xyz(out[itf.ORIENTATION_ERROR][i]) == e.error[3:].tolist()
        assert _xyz(out[itf.ORIENTATION_GAINS][i]) == e.gains[3:].tolist()
        assert _xyz(out[itf.ORIENTATION_FREN_INPUT][i]) == e.fren_input[3:].tolist()
    assert np.linalg.norm(expected[0].error[3:]) > 0.1  # the goal orientation is away from the pose


def test_the_task_is_fixed_at_start_up(ros: Harness) -> None:
    node = _node(ros)
    result = node.set_parameters([Parameter('task', value='position')])[0]
    assert not result.successful and 'task' in result.reason and 'restart' in result.reason
    assert '\n' not in result.reason and node.params.task == 'pose'
