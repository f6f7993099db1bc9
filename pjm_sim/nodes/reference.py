"""``pjm_reference``: chi_d(t) and nu_d(t) of a scenario, on the state's own time.

Anchors the scenario at the first /ee_pose it receives (chi0) and answers every /ee_pose
(repeats included) with /pjm/reference and /pjm/reference_velocity stamped with that pose's
stamp -- the reference follows sim time through the state stamps, no wall time is involved.

Time: the reference is evaluated at :func:`pjm_control.interface.step_time` of the stamp with
``sample_time`` (k Ts exactly, as in the ROS-free engine; the stamp in seconds when 0).
A pose stamped before the previous one (the simulator was reset) re-anchors the scenario.

/pjm/reference_pose (the goal pose of task pose, doc/pose.md): chi_d and the goal orientation
R_goal (:meth:`~pjm_sim.scenarios.Reference.orientation`, anchored at the first /ee_pose's orientation
R_0), same stamp, after the two others; published whatever the controller's task (a position
controller ignores it and the recorder records it only for task pose). The same goal pose goes out live on
/tf as the goal frame (:data:`~pjm_sim.visualization.GOAL_FRAME`, child of ``frame_id``; one TFMessage per
goal pose, after it) where ``tf2_msgs`` is importable, so that RViz shows it; the recorder leaves it out of
the bag, which has the goal frame derived from /pjm/reference_pose, once per state (doc/pose.md).

/pjm/markers (goal, planned path, end-effector trace; :class:`pjm_sim.visualization.MarkerTrail`)
every ``marker_period`` of sim time, published as the CDR bytes the ROS-free engine records; it needs
``sample_time`` > 0 (the path is planned over the states 0..duration / Ts): with 0, no markers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseStamped,
    Quaternion,
    Transform,
    TransformStamped,
    Vector3,
    Vector3Stamped,
)
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from pjm_control import interface as itf
from pjm_control.errors import ControlError
from pjm_control.nodes.ros_adapters import (
    declare_snapshot,
    qos_profile,
    spin_node,
    stamp_ns,
    tf_message_class,
    vector3,
)
from pjm_sim.recording import MarkerSerializer
from pjm_sim.run_config import REFERENCE_NODE, ScenarioParams
from pjm_sim.scenarios import Reference, make_reference
from pjm_sim.visualization import MarkerTrail, goal_transform, marker_every

__all__ = ['ReferenceNode', 'goal_frame', 'main']


def goal_frame(goal: PoseStamped) -> TransformStamped:
    """The goal frame's transform (:func:`~pjm_sim.visualization.goal_transform`) of one goal pose: the
    values, stamp and frames of the /tf message the recorder derives from it."""
    p, o = goal.pose.position, goal.pose.orientation
    t = goal_transform(goal.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w))
    (x, y, z), (qx, qy, qz, qw) = t.translation, t.rotation
    return TransformStamped(header=goal.header, child_frame_id=t.child, transform=Transform(
        translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(x=qx, y=qy, z=qz, w=qw)))


class ReferenceNode(Node):
    """The reference node.

    Args:
        state_qos: QoS of the /ee_pose subscription (default best effort).
        **kwargs: Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).
    """

    def __init__(self, *, state_qos: QoSProfile | None = None, **kwargs: Any) -> None:
        super().__init__(REFERENCE_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        self._params = declare_snapshot(self, ScenarioParams, read_only=True)
        self._ts = self._params.sample_time
        self._reference: Reference | None = None
        self._last_stamp = -1
        pub = qos_profile(itf.QOS_PUBLISH)
        self._ref_pub = self.create_publisher(PointStamped, itf.topic(itf.REFERENCE).relative, pub)
        self._vel_pub = self.create_publisher(Vector3Stamped, itf.topic(itf.REFERENCE_VELOCITY).relative, pub)
        self._pose_pub = self.create_publisher(PoseStamped, itf.topic(itf.REFERENCE_POSE).relative, pub)
        self._tf_class = tf_message_class()  # the live goal frame, where tf2_msgs is importable
        self._tf_pub = None if self._tf_class is None else self.create_publisher(
            self._tf_class, itf.topic(itf.TF).relative, pub)
        self._marker_every = marker_every(self._params.marker_period, self._ts) if self._ts > 0.0 else 0
        self._trail: MarkerTrail | None = None
        self._marker_bytes = MarkerSerializer()
        self._marker_pub = self.create_publisher(MarkerArray, itf.topic(itf.MARKERS).relative, pub)
        self.create_subscription(PoseStamped, itf.topic(itf.EE_POSE).relative, self._on_pose,
                                 state_qos or qos_profile(itf.QOS_STATE))

    @property
    def reference(self) -> Reference | None:
        """The anchored reference (None before the first pose)."""
        return self._reference

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = stamp_ns(msg.header.stamp)
        if self._reference is None or stamp < self._last_stamp:
            self._anchor(msg)
        self._last_stamp = stamp
        t = itf.step_time(stamp, self._ts)
        chi_d, nu_d = self._reference(t)
        header = Header(stamp=msg.header.stamp, frame_id=self._params.frame_id)
        x, y, z = chi_d.tolist()
        self._ref_pub.publish(PointStamped(header=header, point=Point(x=x, y=y, z=z)))
        self._vel_pub.publish(Vector3Stamped(header=header, vector=vector3(nu_d)))
        qx, qy, qz, qw = self._reference.orientation(t)
        goal = PoseStamped(header=header, pose=Pose(position=Point(x=x, y=y, z=z),
                                                    orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))
        self._pose_pub.publish(goal)
        if self._tf_pub is not None and self._tf_class is not None:
            self._tf_pub.publish(self._tf_class(transforms=[goal_frame(goal)]))
        if self._trail is not None:
            k = round(stamp / (self._ts * 1e9))
            if self._trail.due(k):
                p = msg.pose.position
                markers = self._trail.update(k, (p.x, p.y, p.z))
                self._marker_pub.publish(self._marker_bytes(stamp, self._params.frame_id, markers))

    def _anchor(self, msg: PoseStamped) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        self._reference = reference = make_reference(self._params, np.array((p.x, p.y, p.z)),
                                                     sample_time=self._ts or None,
                                                     orientation0=(o.x, o.y, o.z, o.w))
        if self._marker_every:
            ts = self._ts
            self._trail = MarkerTrail(every=self._marker_every,
                                      n_steps=int(round(self._params.duration / ts)),
                                      reference=lambda k: reference(k * ts)[0])
        self.get_logger().info(f'{self._params.scenario}: anchored at chi0 = '
                               f'({p.x:.4f}, {p.y:.4f}, {p.z:.4f}) m, t = {stamp_ns(msg.header.stamp)} ns')


def main(args: list[str] | None = None) -> int:
    """Run the reference node until Ctrl-C."""
    return spin_node(ReferenceNode, args, (ControlError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
