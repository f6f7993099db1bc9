"""``pjm_recorder``: the interface topics into one rosbag2 (MCAP or sqlite3), bytes untouched.

Subscribes with ``raw=True`` (reliable, depth 1000) to the listed topics (default: every
interface topic, :data:`pjm_control.interface.TOPICS`) and hands the CDR bytes as they
came to :meth:`BagWriter.write_raw`, timestamped with the node's clock (sim time when
``use_sim_time`` is true). Analyse by header stamp: the bag timestamp is the receive time.

The bag is never overwritten: an existing ``bag_path`` ends the node with a one-line error and
a non-zero exit code. The bag is closed -- metadata written, nothing lost -- on shutdown, Ctrl-C,
SIGTERM or an exception (exit code 0 on a signal, as ROS 2 nodes do). A SIGKILL or crash loses at
most the last 0.5 s (bag time, or wall time when messages stop): :class:`BagWriter` flushes, and
`pjm report` recovers the rest (doc/failures.md). A write that fails (a full disk: a
:class:`~pjm_sim.recording.DiskFullError`) stops the recording, not the node: the error is logged
once with what was recorded, :data:`~pjm_sim.nodes.RECORDER_FAILED` carries the reason to the
graph (``pjm_sim`` stops the run), and the bag stays recoverable with `pjm report`.
Viewer topics (:data:`pjm_control.interface.VIEW_TOPICS`): /robot_description and /tf_static are
subscribed transient local. Where ``tf2_msgs`` cannot be imported (the PyPI wheels), nobody publishes
/tf live, so the recorder derives /tf (one message per /joint_states, at its bag time) and /tf_static
from /joint_states and /robot_description with :mod:`pjm_sim.visualization`: the bytes the ROS-free
engine records for the same state. Task pose (doc/pose.md): when /tf and /pjm/reference_pose are both
recorded, each goal pose also gives a /tf message with the goal frame
(:data:`~pjm_sim.visualization.GOAL_FRAME`), as the core engine records it, and the /tf messages are
written by stamp, the robot's before the goal frame's, whatever arrived first
(:class:`~pjm_sim.goal_frames.TfMerge`: the simulator's /robot_description, for one, may come after the
first states). The reference node's live goal frame on /tf is left out: the bag has the derived one,
once per state, with or without ``tf2_msgs``, and a position bag has none.
``metadata_file``: a parameter file whose text goes into the bag's custom metadata under
``pjm/params.yaml``; several files joined by ``os.pathsep`` (``a.yaml:b.yaml``, the files the other
nodes were given) are merged first as rcl merges them, a later file's key winning, so that
``pjm report`` knows the run's parameters.
"""

from __future__ import annotations

import importlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Empty, String

from pjm_control import interface as itf
from pjm_control.controller_params import CONTROLLER_NODE
from pjm_control.errors import ControlError, ParameterError
from pjm_control.nodes.ros_adapters import declare_snapshot, qos_profile, spin_node, steady_clock, tf_message_class
from pjm_control.param_spec import parse_ros_yaml, to_ros_yaml
from pjm_sim.goal_frames import TfMerge, tf_stamp_and_kind
from pjm_sim.nodes import RECORDER_FAILED, RECORDER_READY
from pjm_sim.recording import FLUSH_PERIOD_NS, BagWriter, RecordingError, TfSerializer, deserialize
from pjm_sim.run_config import META_PARAMS, RECORDER_NODE, RecorderParams
from pjm_sim.visualization import RobotModel, goal_transform

__all__ = ['META_PARAMS', 'SETTLE_S', 'RecorderNode', 'main']

_ANNOUNCE_POLL_S = 0.05
SETTLE_S = 0.5
_MAX_WAITING = 1000  # joint states held for /tf until /robot_description comes (a driver may never send one)
_TF_MAX_WAIT_NS = FLUSH_PERIOD_NS // 2  # bag time a task-pose /tf message waits for its partner at most


def _message_class(msgtype: str) -> type:
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class RecorderNode(Node):
    """The recorder node.

    Args:
        announce_ready: Publish :data:`~pjm_sim.nodes.RECORDER_READY` (what a simulator with
            ``wait_for_recorder`` waits for) once every recorded topic has a publisher
            (:meth:`_announce`); the in-process graph, which checks every match itself, passes False.
        task: The task of the controller beside it (``pjm_graph``): the ``task`` parameter's value
            when none is given; a given one must agree.
        **kwargs: Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).

    Raises:
        ParameterError: no ``bag_path``, an unknown topic, an unreadable ``metadata_file``, a ``task``
            that is not the controller's.
        BagExistsError: ``bag_path`` exists.
    """

    def __init__(self, *, announce_ready: bool = True, task: str | None = None, **kwargs: Any) -> None:
        super().__init__(RECORDER_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        if task is not None and not self.has_parameter('task'):
            self.declare_parameter('task', task)
        self._params = declare_snapshot(self, RecorderParams, read_only=True)
        p = self._params
        if task is not None and p.task != task:
            raise ParameterError('task', f'{p.task!r} but {CONTROLLER_NODE}.task is {task!r}: make them agree '
                                         f'(or leave it out)')
        if not p.bag_path:
            raise ParameterError('bag_path', 'give the bag directory to create')
        topics = {name: itf.topic(name).msgtype for name in p.topic_names()}
        metadata = {META_PARAMS: _params_text(p.metadata_file)} if p.metadata_file else {}
        self._writer = BagWriter(p.bag_path, topics=topics, storage=p.storage, custom_metadata=metadata)
        self._topics = topics
        self._failure: str | None = None
        self._failed_pub = self.create_publisher(String, RECORDER_FAILED, qos_profile(itf.QOS_LATCHED))
        # Without tf2_msgs nobody publishes /tf: derive it from /joint_states and /robot_description.
        self._derive_tf = bool({itf.TF, itf.TF_STATIC} & set(topics)) and tf_message_class() is None
        self._model: RobotModel | None = None
        self._tf_bytes: TfSerializer | None = None
        self._waiting: list[tuple[int, bytes]] = []  # joint states that came before the description
        # Task pose: the goal frame on /tf, one message per goal pose (doc/pose.md), as the core engine records it.
        self._goal_tf = TfSerializer() if {itf.TF, itf.REFERENCE_POSE} <= set(topics) else None
        # ... placed by stamp after the robot's /tf of its state, whatever arrived first (pjm_sim.goal_frames).
        self._tf_merge = None if self._goal_tf is None else TfMerge(
            lambda time, data: self._writer.write_raw(itf.TF, time, data), max_wait_ns=_TF_MAX_WAIT_NS)
        listened = [t for t in topics if not (self._derive_tf and t in (itf.TF, itf.TF_STATIC))]
        if self._derive_tf:
            listened += [t for t in (itf.ROBOT_DESCRIPTION, itf.JOINT_STATES) if t not in listened]
        try:
            for topic in listened:
                self._subscribe(topic)
            if announce_ready:
                self._heard_since: float | None = None
                self._ready_pub = self.create_publisher(Empty, RECORDER_READY, qos_profile(itf.QOS_LATCHED))
                self._announce_timer = self.create_timer(_ANNOUNCE_POLL_S, self._announce, clock=steady_clock())
            # The writer flushes by bag time; this also bounds what a kill loses when messages stop.
            self.create_timer(FLUSH_PERIOD_NS / 1e9, self._flush, clock=steady_clock())
        except BaseException:
            self._writer.close()
            raise
        self.get_logger().info(f'recording {len(topics)} topics to {p.bag_path} ({p.storage})')

    @property
    def bag_path(self) -> Path:
        """The bag directory."""
        return self._writer.path

    @property
    def failure(self) -> str | None:
        """Why the recording stopped (a failed write), or None while it records."""
        return self._failure

    @property
    def message_count(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return self._writer.message_count

    def set_custom_metadata(self, key: str, value: str) -> None:
        """Set one custom metadata entry of the bag (written when it closes)."""
        self._writer.set_custom_metadata(key, value)

    def close(self) -> None:
        """Close the bag (idempotent), with the task-pose /tf messages still waiting for their partner."""
        try:
            if self._tf_merge is not None and self._failure is None:
                self._tf_merge.flush()
        except RecordingError as exc:
            self._fail(exc)
        finally:
            self._writer.close()

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        try:
            self.close()
        finally:
            super().destroy_node()

    def _subscribe(self, topic: str) -> None:
        p = self._params
        best_effort = topic in itf.STATE_TOPICS and p.state_reliability == 'best_effort'
        spec = itf.topic(topic)
        qos = qos_profile(itf.QOS_LATCHED if spec.latched else
                          itf.QOS_RECORD.best_effort() if best_effort else itf.QOS_RECORD)
        self.create_subscription(_message_class(spec.msgtype), topic.lstrip('/'),
                                 lambda data, topic=topic: self._write(topic, data), qos, raw=True)

    def _announce(self) -> None:
        """Publish :data:`~pjm_sim.nodes.RECORDER_READY` once every recorded topic has had a publisher
        for ``SETTLE_S`` (so those publishers have discovered this recorder too): a simulator with
        ``wait_for_recorder`` starts only then, and the bag holds every topic from t = 0."""
        experiment = {t.name for t in (*itf.TOPICS, *itf.OPTIONAL_TOPICS)}  # a viewer topic delays nothing
        waiting = list(dict.fromkeys(s.topic_name for s in self.subscriptions
                                     if s.get_publisher_count() == 0 and s.topic_name in experiment))
        if waiting:
            self._heard_since = None
            self.get_logger().info(f'waiting for publishers on {", ".join(waiting)}', throttle_duration_sec=5.0)
            return
        now = time.monotonic()
        self._heard_since = self._heard_since or now
        if now - self._heard_since < SETTLE_S:
            return
        self.destroy_timer(self._announce_timer)
        self._ready_pub.publish(Empty())
        self.get_logger().info(f'every recorded topic has a publisher: published {RECORDER_READY}')

    def _write(self, topic: str, data: bytes) -> None:
        if self._failure is not None:
            return
        now = self.get_clock().now().nanoseconds
        try:
            if topic == itf.TF:  # live /tf (where tf2_msgs is importable: else it is derived, not subscribed)
                self._live_tf(now, data)
            elif topic in self._topics:
                self._writer.write_raw(topic, now, data)
            if self._derive_tf:
                self._derive(topic, now, data)
            if self._goal_tf is not None and topic == itf.REFERENCE_POSE:
                self._derive_goal(now, data)
        except RecordingError as exc:
            self._fail(exc)

    def _flush(self) -> None:
        if self._failure is None:
            try:
                if self._tf_merge is not None:
                    self._tf_merge.release_stale(self.get_clock().now().nanoseconds)
                self._writer.flush()
            except RecordingError as exc:
                self._fail(exc)

    def _fail(self, exc: RecordingError) -> None:
        """Stop recording, say so once, and tell the graph (:data:`~pjm_sim.nodes.RECORDER_FAILED`)."""
        self._failure = f'{exc}'.splitlines()[0]
        written = sum(self._writer.message_count.values())
        self.get_logger().error(f'recording stopped after {written} messages: {self._failure}; the bag '
                                f'{self._writer.path} stays recoverable with `pjm report`')
        self._failed_pub.publish(String(data=self._failure))

    def _derive_goal(self, now: int, data: bytes) -> None:
        """/tf's goal frame (:func:`~pjm_sim.visualization.goal_transform`) from one /pjm/reference_pose."""
        if self._goal_tf is None:
            return
        msg = deserialize(data, itf.topic(itf.REFERENCE_POSE).msgtype)
        p, o = msg.pose.position, msg.pose.orientation
        stamp = itf.time_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        transform = goal_transform(msg.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w))
        if self._tf_merge is not None:
            self._tf_merge.goal(stamp, now, self._goal_tf(stamp, [transform]))

    def _live_tf(self, now: int, data: bytes) -> None:
        """A live /tf message: the reference node's goal frame is left out (a task-pose bag has the one
        derived from /pjm/reference_pose, a position bag none); the robot's goes by its stamp under task pose."""
        stamp, goal_only = tf_stamp_and_kind(data)
        if not goal_only:
            self._robot_tf(stamp, now, data)

    def _robot_tf(self, stamp: int, now: int, data: bytes) -> None:
        """The robot's /tf of state ``stamp`` (live or derived): by stamp under task pose, else as it came."""
        if self._tf_merge is not None:
            self._tf_merge.robot(stamp, now, data)
        else:
            self._writer.write_raw(itf.TF, now, data)

    def _derive(self, topic: str, now: int, data: bytes) -> None:
        """/tf_static from the description, /tf from each joint state (held until the description came)."""
        if topic == itf.ROBOT_DESCRIPTION and self._model is None:
            text = deserialize(data, itf.topic(topic).msgtype).data
            self._model = RobotModel.from_description(text, frame_id=self._params.tf_frame_id)
            self._tf_bytes = TfSerializer()
            if itf.TF_STATIC in self._topics:
                transforms = self._model.static_transforms()
                self._writer.write_raw(itf.TF_STATIC, now, TfSerializer()(0, transforms))
            waiting, self._waiting = self._waiting, []
            for stamp, raw in waiting:
                self._derive(itf.JOINT_STATES, stamp, raw)
        elif topic == itf.JOINT_STATES and itf.TF in self._topics:
            if self._model is None or self._tf_bytes is None:
                self._waiting.append((now, data))
                del self._waiting[:-_MAX_WAITING]
                return
            msg = deserialize(data, itf.topic(topic).msgtype)
            stamp = itf.time_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
            positions = dict(zip(msg.name, np.asarray(msg.position, dtype=float).tolist()))
            self._robot_tf(stamp, now, self._tf_bytes(stamp, self._model.transforms(positions)))


def _params_text(files: str) -> str:
    """The text of one parameter file, or several (``os.pathsep``-joined) merged into one.

    Raises:
        ParameterError: a file cannot be read or is not a parameter file.
    """
    texts = []
    for name in files.split(os.pathsep):
        try:
            texts.append((name, Path(name).read_text()))
        except OSError as exc:
            raise ParameterError('metadata_file', f'cannot read {name}: {exc}') from None
    if len(texts) == 1:
        return texts[0][1]
    merged: dict[str, dict[str, object]] = {}
    for name, text in texts:
        for node, params in parse_ros_yaml(text, source=name).items():
            merged.setdefault(node, {}).update(params)
    return to_ros_yaml(merged)


def main(args: list[str] | None = None) -> int:
    """Run the recorder node until Ctrl-C; the bag is closed on the way out."""
    return spin_node(RecorderNode, args, (ControlError, RecordingError, OSError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
