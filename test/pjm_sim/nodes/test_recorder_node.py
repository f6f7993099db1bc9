"""The ``pjm_recorder`` node: every interface topic into a bag that reads back with rosbags."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Vector3, Vector3Stamped
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String

from executables import executable
from pjm_control.errors import ParameterError
from pjm_control.interface import (
    POSE_TOPICS,
    QOS_LATCHED,
    QOS_PUBLISH,
    TOPICS,
)
from pjm_control.nodes.ros_adapters import matrix_msg, qos_profile, stamp_msg, tf_message_class, vector_msg
from pjm_sim.nodes.recorder import META_PARAMS, RecorderNode
from pjm_sim.recording import BagExistsError, TfSerializer, deserialize, read_bag
from pjm_sim.visualization import GOAL_FRAME, Transform, goal_transform
from ros_harness import Harness

COUNT = 5


def _messages(k: int) -> dict[str, object]:
    ns = k * 10_000_000
    header = Header(stamp=stamp_msg(ns), frame_id='odom')
    v = Vector3(x=0.1 * k, y=-0.2, z=0.3)
    pose = PoseStamped(header=header)
    pose.pose.position = Point(x=0.4 + k, y=0.0, z=0.3)
    pose.pose.orientation.w = 1.0
    rng = np.random.default_rng(k)
    return {
        '/clock': Clock(clock=stamp_msg(ns)),
        '/joint_states': JointState(header=Header(stamp=stamp_msg(ns)), name=['a', 'b'],
                                    position=[float(k), 2.0], velocity=[0.5, -0.5]),
        '/ee_pose': pose,
        '/pjm/true_jacobian': matrix_msg(rng.normal(size=(3, 8))),
        '/velocity_controller/commands': vector_msg(rng.normal(size=8)),
        '/pjm/jacobian': matrix_msg(rng.normal(size=(3, 8))),
        '/pjm/error': Vector3Stamped(header=header, vector=v),
        '/pjm/gains': Vector3Stamped(header=header, vector=v),
        '/pjm/fren_input': Vector3Stamped(header=header, vector=v),
        '/pjm/excitation': vector_msg(rng.normal(size=8)),
        '/pjm/reference': PointStamped(header=header, point=Point(x=1.0, y=2.0, z=float(k))),
        '/pjm/reference_velocity': Vector3Stamped(header=header, vector=v),
    }


def _recorder(ros: Harness, bag: Path, **extra: object) -> RecorderNode:
    overrides = [Parameter('bag_path', value=str(bag))] + [Parameter(k, value=v) for k, v in extra.items()]
    return ros.add(RecorderNode(context=ros.context, parameter_overrides=overrides))


def test_every_interface_topic_reads_back(ros: Harness, tmp_path: Path) -> None:
    params = tmp_path / 'params.yaml'
    params.write_text('pjm_sim:\n  ros__parameters:\n    sample_time: 0.01\n')
    bag = tmp_path / 'bag'
    recorder = _recorder(ros, bag, metadata_file=str(params))
    source = ros.add(rclpy.create_node('source', context=ros.context))
    sample = _messages(0)
    pubs = {t: source.create_publisher(type(m), t.lstrip('/'), qos_profile(QOS_PUBLISH)) for t, m in sample.items()}
    assert ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()))
    sent = [_messages(k) for k in range(COUNT)]
    for msgs in sent:
        for topic, msg in msgs.items():
            pubs[topic].publish(msg)
    # the viewer topics are subscribed too, but this test publishes none
    assert ros.spin_until(lambda: min(recorder.message_count[t.name] for t in TOPICS) >= COUNT)
    recorder.set_custom_metadata('pjm/engine', 'test')
    recorder.close()
    recorder.close()  # idempotent
    contents = read_bag(bag)
    assert set(contents.topics) == {t.name for t in TOPICS}
    assert {t: len(s) for t, s in contents.topics.items()} == {t.name: COUNT for t in TOPICS}
    assert contents.custom_metadata[META_PARAMS] == params.read_text()
    assert contents.custom_metadata['pjm/engine'] == 'test'
    np.testing.assert_array_equal(contents['/pjm/reference']['xyz'][:, 2], np.arange(COUNT))
    np.testing.assert_array_equal(contents['/joint_states']['position'][:, 0], np.arange(COUNT))
    np.testing.assert_array_equal(contents['/pjm/error'].stamps_ns, np.arange(COUNT) * 10_000_000)
    for k in range(COUNT):
        np.testing.assert_array_equal(contents['/pjm/jacobian']['data'][k],
                                      np.array(sent[k]['/pjm/jacobian'].data).reshape(3, 8))
        np.testing.assert_array_equal(contents['/velocity_controller/commands']['data'][k],
                                      np.array(sent[k]['/velocity_controller/commands'].data))


def test_a_topic_subset(ros: Harness, tmp_path: Path) -> None:
    recorder = _recorder(ros, tmp_path / 'bag', topics=['pjm/error', '/clock'], storage='sqlite3')
    assert set(recorder.message_count) == {'/pjm/error', '/clock'}
    recorder.close()
    contents = read_bag(tmp_path / 'bag')
    assert set(contents.topics) == {'/pjm/error', '/clock'}
    assert [p.suffix for p in (tmp_path / 'bag').glob('*.db3')] == ['.db3']


def test_refuses_an_existing_bag(ros: Harness, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'keep.txt').write_text('old run')
    with pytest.raises(BagExistsError):
        _recorder(ros, bag)
    assert (bag / 'keep.txt').read_text() == 'old run'
    exe = executable('pjm_recorder')
    proc = subprocess.run([str(exe), '--ros-args', '-p', f'bag_path:={bag}'], env=os.environ.copy(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and 'exists' in lines[0] and 'Traceback' not in proc.stderr, proc.stderr
    assert sorted(p.name for p in bag.iterdir()) == ['keep.txt']


@pytest.mark.parametrize('reliability, recorded', [('best_effort', True), ('reliable', False)])
def test_state_reliability_decides_whether_a_best_effort_driver_is_recorded(
        ros: Harness, tmp_path: Path, reliability: str, recorded: bool) -> None:
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rec = _recorder(ros, tmp_path / 'bag', state_reliability=reliability, topics=['/joint_states'])
    driver = ros.add(rclpy.create_node('driver', context=ros.context))
    pub = driver.create_publisher(JointState, 'joint_states',
                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    msg = JointState(header=Header(stamp=stamp_msg(0)), name=['a'], position=[1.0], velocity=[0.0])
    if recorded:
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
        assert ros.spin_until(lambda: (pub.publish(msg), rec.message_count['/joint_states'] > 0)[1])
    else:  # sentinel: a reliable writer of the same node, discovered with it, matches
        reliable = driver.create_publisher(JointState, 'joint_states', QoSProfile(depth=10))
        assert ros.spin_until(lambda: reliable.get_subscription_count() > 0)
        assert pub.get_subscription_count() == 0  # reliable readers do not match best-effort writers


def test_a_recorder_that_cannot_write_stops_the_run(ros: Harness, tmp_path: Path, monkeypatch) -> None:
    """A full disk stops the recording, tells the graph (latched, so a late node hears it too) and
    the simulator stops stepping instead of running on unrecorded."""
    from std_msgs.msg import String

    from pjm_sim.nodes import RECORDER_FAILED
    from pjm_sim.nodes.sim import SimNode
    from pjm_sim.recording import BagWriter, DiskFullError

    def full(self: BagWriter, topic: str, stamp: int, data: bytes) -> None:
        raise DiskFullError.at(self.path)

    monkeypatch.setattr(BagWriter, 'write_raw', full)
    recorder = _recorder(ros, tmp_path / 'bag')
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter('mode', value='realtime')]))
    assert ros.spin_until(lambda: recorder.failure is not None, timeout=30.0), 'no write reached the recorder'
    assert 'is full' in recorder.failure
    assert ros.spin_until(lambda: not sim.active, timeout=30.0), 'the simulator ran on unrecorded'
    heard: list[str] = []
    late = ros.add(rclpy.create_node('late_listener', context=ros.context))
    late.create_subscription(String, RECORDER_FAILED, lambda m: heard.append(m.data),
                             qos_profile(QOS_LATCHED))
    assert ros.spin_until(lambda: bool(heard)), 'the failure is not latched'
    assert heard == [recorder.failure]


_URDF = ('<robot name="r"><link name="base"/><link name="l1"/><joint name="a" type="revolute"><parent link="base"/>'
         '<child link="l1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')


@pytest.mark.skipif(tf_message_class() is not None, reason='tf2_msgs importable: the simulator publishes /tf')
def test_task_pose_goal_frames_follow_the_robot_frames_when_the_description_comes_late(
        ros: Harness, tmp_path: Path) -> None:
    """The flaky ros-engine bag of issue 24: /robot_description reached the recorder after the first states,
    whose robot /tf then came after their goal frames. The order is the core engine's: per state, robot first.
    Sim time without /clock: every bag time is 0, as the states of one sim time step share theirs."""
    bag = tmp_path / 'bag'
    recorder = _recorder(ros, bag, topics=['/joint_states', '/tf', '/robot_description', '/pjm/reference_pose'],
                         use_sim_time=True)
    source = ros.add(rclpy.create_node('source', context=ros.context))
    joints = source.create_publisher(JointState, 'joint_states', qos_profile(QOS_PUBLISH))
    goals = source.create_publisher(PoseStamped, 'pjm/reference_pose', qos_profile(QOS_PUBLISH))
    assert ros.spin_until(lambda: joints.get_subscription_count() > 0 and goals.get_subscription_count() > 0)
    for k in range(3):
        joints.publish(JointState(header=Header(stamp=stamp_msg(k * 10_000_000)), name=['a'], position=[0.1 * k],
                                  velocity=[0.0]))
        goal = PoseStamped(header=Header(stamp=stamp_msg(k * 10_000_000), frame_id='odom'))
        goal.pose.position, goal.pose.orientation.w = Point(x=0.4, y=0.0, z=0.3), 1.0
        goals.publish(goal)
    assert ros.spin_until(lambda: recorder.message_count['/pjm/reference_pose'] == 3
                          and recorder.message_count['/joint_states'] == 3)
    description = source.create_publisher(String, 'robot_description', qos_profile(QOS_LATCHED))
    description.publish(String(data=_URDF))
    assert ros.spin_until(lambda: recorder.message_count['/tf'] == 6)
    recorder.close()
    with Reader(bag) as reader:
        tf = [deserialize(raw, 'tf2_msgs/msg/TFMessage').transforms for c, _, raw in reader.messages()
              if c.topic == '/tf']
    assert [([t.child_frame_id for t in m], m[0].header.stamp.nanosec) for m in tf] == [
        (frames, k * 10_000_000) for k in range(3) for frames in (['l1'], [GOAL_FRAME])]


def test_the_graph_s_recorder_takes_the_controller_s_task(ros: Harness, tmp_path: Path) -> None:
    """pjm_graph: with the controller's task pose the recorder also records the task-pose topics; a
    ``task`` of its own must agree (one line)."""
    pose = {t.name for t in POSE_TOPICS}
    default = _recorder(ros, tmp_path / 'position')
    assert not pose & set(default.message_count) and default.bag_path.name == 'position'
    graph_s = ros.add(RecorderNode(context=ros.context, task='pose',
                                   parameter_overrides=[Parameter('bag_path', value=str(tmp_path / 'pose'))]))
    assert pose <= set(graph_s.message_count) and graph_s.get_parameter('task').value == 'pose'
    with pytest.raises(ParameterError, match=r"^task: 'position' but pjm_controller\.task is 'pose': make them "
                                             r"agree \(or leave it out\)$"):
        RecorderNode(context=ros.context, task='pose', parameter_overrides=[
            Parameter('bag_path', value=str(tmp_path / 'refused')), Parameter('task', value='position')])
    assert not (tmp_path / 'refused').exists()


@pytest.mark.parametrize('task', ['position', 'pose'])
def test_a_live_goal_frame_is_left_out_and_the_robot_s_tf_is_kept(ros: Harness, tmp_path: Path, task: str) -> None:
    """Where tf2_msgs is importable the recorder subscribes /tf, which then also carries the reference node's
    goal frame: the bag keeps the robot's /tf and no live goal frame (task pose: the derived one, once per
    state). The PyPI wheels have no /tf subscription: the messages go in as the subscription hands them over."""
    topics = ['/tf', '/pjm/reference_pose'] if task == 'pose' else ['/tf']
    recorder = _recorder(ros, tmp_path / 'bag', topics=topics, use_sim_time=True)
    tf = TfSerializer()
    link = Transform(parent='odom', child='l1', translation=(0.0, 0.0, 0.1), rotation=(0.0, 0.0, 0.0, 1.0))
    goal = PoseStamped(header=Header(stamp=stamp_msg(0), frame_id='odom'))
    goal.pose.position, goal.pose.orientation.w = Point(x=0.4, y=0.0, z=0.3), 1.0
    live_goal = goal_transform('odom', (0.4, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0))
    recorder._write('/tf', bytes(tf(0, [live_goal])))  # the reference node's, first
    recorder._write('/tf', bytes(tf(0, [link])))
    if task == 'pose':
        recorder._write('/pjm/reference_pose', serialize_message(goal))
    recorder.close()
    with Reader(tmp_path / 'bag') as reader:
        frames = [[t.child_frame_id for t in deserialize(raw, 'tf2_msgs/msg/TFMessage').transforms]
                  for c, _, raw in reader.messages() if c.topic == '/tf']
    assert frames == ([['l1'], [GOAL_FRAME]] if task == 'pose' else [['l1']])
