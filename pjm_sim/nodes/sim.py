"""``pjm_sim``: the PyBullet plant as an rclpy node, and the graph's clock source.

Publishes, for every state, /clock, /joint_states (position, velocity of every movable joint,
commanded or held), /ee_pose (frame ``frame_id``) and /pjm/true_jacobian (3 x n_c over the
``command_joints``, in their order; diagnostics only), all with the
same stamp: the sim time of the state. State k is stamped ``round(k * Ts * 1e9)`` ns exactly
(:func:`pjm_control.interface.step_stamp_ns`), the same stamps the ROS-free engine records; the node itself runs on its
own sim time and ignores ``use_sim_time``.

Modes:

* ``realtime`` (default, what a driver does when started alone): a wall timer steps every
  Ts / real_time_factor with the last command, or with zero velocity once the last command is
  older than ``command_timeout`` (wall time; logged once per spell) -- so the state topics flow
  with no controller at all.
* ``lockstep`` (the experiment mode that ``pjm run``, the launch file and the README recipe
  select): one ``Simulator.step`` per received command. The initial state (t = 0)
  is published once the state topics have subscribers and the command topic a publisher (with
  ``wait_for_recorder``: also a subscriber of /pjm/true_jacobian -- only a recorder subscribes
  it -- and every subscriber the graph shows on the state topics has matched), and
  re-published every 0.5 s of wall time until the first command arrives (a command lost
  while the graph discovers itself). With ``duration`` > 0 the plant never steps past
  t = duration; later commands are ignored (logged once). With ``wait_for_recorder`` the match
  must also have held for ``SETTLE_S`` of wall time, so the other nodes have discovered the
  recorder too and it records their outputs from t = 0.

Viewer topics (:data:`pjm_control.interface.VIEW_TOPICS`, computed by :mod:`pjm_sim.visualization`):
/robot_description once at start-up (transient local, so RViz or Foxglove joining later get it), and,
where ``tf2_msgs`` is importable (a ROS install), /tf_static once and /tf with every state. The
messages are published as the CDR bytes the ROS-free engine records (:mod:`pjm_sim.recording`), so
both engines' bags hold the same bytes. Without ``tf2_msgs`` (the PyPI wheels) the recorder derives
/tf and /tf_static from /joint_states and /robot_description instead.

The command carries one value per ``command_joints`` entry, in that order (empty: every movable
joint, URDF order); the other joints are held. A Float64MultiArray names no joints, so this node
can check the command's length only; ``pjm run`` compares the controller's joint_names with
command_joints before anything runs. A command with NaN/inf or the wrong length is logged
(throttled) and replaced by zero velocity (in lockstep it still steps); an entry beyond a joint's
velocity limit is clipped by the plant and logged (throttled). A command publisher whose QoS
cannot match the reliable subscription (e.g. best effort) is logged through rclpy's
incompatible-QoS event. ``~/reset`` (std_srvs/Trigger) rebuilds the plant and publishes t = 0
again.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, String
from std_srvs.srv import Trigger

from pjm_control import interface as itf
from pjm_control.errors import ControlError
from pjm_control.nodes._ros import (
    declare_snapshot,
    float_array,
    matrix_msg,
    qos_profile,
    spin_node,
    stamp_msg,
    steady_clock,
    tf_message_class,
)
from pjm_sim.plant import SimState, Simulator, SimulatorError
from pjm_sim.recording import MessageFactory, TfSerializer
from pjm_sim.run_config import SIM_NODE, SimParams
from pjm_sim.visualization import RobotModel

__all__ = ['REPUBLISH_PERIOD_S', 'SETTLE_S', 'SimNode', 'main', 'max_steps']


REPUBLISH_PERIOD_S = 0.5
SETTLE_S = 0.5
_SUPERVISE_S = 0.05
_THROTTLE_S = 2.0


def max_steps(duration: float, sample_time: float) -> int | None:
    """Steps that keep t <= duration (None: unlimited)."""
    if duration <= 0.0:
        return None
    return int(math.floor(duration / sample_time + 1e-9))


class SimNode(Node):
    """The simulator node.

    Args:
        autostart: In lockstep, publish t = 0 by itself once the topics have matched. The
            in-process graph passes False and calls :meth:`start` when every endpoint has
            matched.
        republish_period: Wall seconds between re-publications of the state while no command
            has arrived (lockstep); None never re-publishes.
        **kwargs: Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).
    """

    def __init__(self, *, autostart: bool = True, republish_period: float | None = REPUBLISH_PERIOD_S,
                 **kwargs: Any) -> None:
        super().__init__(SIM_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        self._params = declare_snapshot(self, SimParams, read_only=True)
        p = self._params
        self._ts = p.sample_time
        self._max_steps = max_steps(p.duration, self._ts)
        self._wait_for_recorder = p.wait_for_recorder
        self._lockstep = p.mode == 'lockstep'
        self._autostart = autostart
        self._republish = republish_period
        self._sim = Simulator(p)
        self._model = RobotModel.from_urdf(self._sim.urdf_path, frame_id=p.frame_id)
        self._names = list(self._sim.joint_names)
        self._commanded_names = list(self._sim.command_joints)
        self._n = self._sim.n_commands
        self._cmd_limits = self._sim.commanded(self._sim.velocity_limits)
        self._zero = np.zeros(self._n)
        self._state: SimState = self._sim.reset()
        self._k = 0
        self._started = False
        self._commanded = False  # a command arrived since the start / last reset
        self._extra_t0 = 0  # re-publications of t = 0 before the first command
        self._first_cmd: np.ndarray | None = None
        self._last_publish = 0.0
        self._finished_logged = False
        self._last_cmd: np.ndarray = self._zero
        self._last_cmd_time = -math.inf
        self._timed_out = True  # realtime: no fresh command (the first command is not a recovery)
        self._matched_since: float | None = None

        pub = qos_profile(itf.QOS_PUBLISH)
        self._clock_pub = self.create_publisher(Clock, itf.topic(itf.CLOCK).relative, pub)
        self._js_pub = self.create_publisher(JointState, itf.topic(itf.JOINT_STATES).relative, pub)
        self._pose_pub = self.create_publisher(PoseStamped, itf.topic(itf.EE_POSE).relative, pub)
        self._jac_pub = self.create_publisher(Float64MultiArray, itf.topic(itf.TRUE_JACOBIAN).relative, pub)
        self._cmd_sub = self.create_subscription(Float64MultiArray, itf.topic(itf.COMMANDS).relative,
                                                 self._on_command, qos_profile(itf.QOS_COMMAND),
                                                 event_callbacks=SubscriptionEventCallbacks(
                                                     incompatible_qos=self._on_incompatible_qos))
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._publish_view()
        if self._lockstep:
            self._timer = self.create_timer(_SUPERVISE_S, self._supervise, clock=steady_clock())
        else:
            self._timer = self.create_timer(self._ts / p.real_time_factor, self._tick, clock=steady_clock())
        held = [n for n in self._names if n not in self._commanded_names]
        self.get_logger().info(f'{self._n} commanded joints {self._commanded_names}'
                               + (f', held {held}' if held else '') + f', Ts = {self._ts:g} s, {p.mode}'
                               + (f', duration {p.duration:g} s' if self._max_steps is not None else ''))

    # ------------------------------------------------------------------ API

    @property
    def params(self) -> SimParams:
        """The parameter snapshot."""
        return self._params

    @property
    def steps(self) -> int:
        """Plant steps since the last reset."""
        return self._k

    @property
    def state(self) -> SimState:
        """The current plant state."""
        return self._state

    @property
    def sim_time(self) -> float:
        """Sim time of the current state, s."""
        return self._k * self._ts

    @property
    def joint_names(self) -> list[str]:
        """Every movable joint of the simulated robot, the order of /joint_states."""
        return list(self._names)

    @property
    def command_joints(self) -> list[str]:
        """The commanded joints, in the order of the command's values (``command_joints``)."""
        return list(self._commanded_names)

    def start(self) -> None:
        """Publish the current state now (idempotent start of the loop)."""
        self._started = True
        self._publish_state()

    def destroy_node(self) -> None:
        """Close the physics client, then destroy the node."""
        self._sim.close()
        super().destroy_node()

    # ------------------------------------------------------------------ callbacks

    def _on_command(self, msg: Float64MultiArray) -> None:
        if not self._started:
            return
        omega = self._checked(msg.data)
        if not self._lockstep:
            self._last_cmd, self._last_cmd_time = omega, time.monotonic()
            return
        if self._is_late_duplicate(omega):
            return
        if not self._commanded:
            self._commanded = True
            self._first_cmd = omega
        if self._done():
            return
        self._step(omega)

    def _is_late_duplicate(self, omega: np.ndarray) -> bool:
        """A controller answers every re-published t = 0 state; when the first answer was only late,
        the extra copies arrive after the first step. Stepping on them would leave the loop one
        command behind for the rest of the run, so at k = 1 they are dropped (at most one per
        re-publication, and only when bit-identical to the first command)."""
        if self._k != 1 or self._extra_t0 <= 0 or not np.array_equal(omega, self._first_cmd):
            return False
        self._extra_t0 -= 1
        self.get_logger().info('dropped a late duplicate of the first command (t = 0 was re-published)')
        return True

    def _supervise(self) -> None:
        if not self._started:
            if self._autostart and self._settled():
                self.start()
            return
        if (self._republish is not None and not self._commanded
                and time.monotonic() - self._last_publish >= self._republish):
            self._extra_t0 += 1
            self._publish_state()

    def _tick(self) -> None:
        if not self._started:
            self.start()
            return
        if self._done():
            return
        fresh = time.monotonic() - self._last_cmd_time <= self._params.command_timeout
        if fresh == self._timed_out:
            self._timed_out = not fresh
            if fresh:
                self.get_logger().info('receiving commands')
            else:
                self.get_logger().warn(f'no command for {self._params.command_timeout:g} s '
                                       f'(command_timeout): applying zero velocity')
        self._step(self._last_cmd if fresh else self._zero)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._state = self._sim.reset()
        self._k = 0
        self._commanded = False
        self._extra_t0 = 0
        self._finished_logged = False
        self._last_cmd, self._last_cmd_time = self._zero, -math.inf
        self._timed_out = True
        if self._started:
            self._publish_state()
        self.get_logger().info('reset: t = 0')
        response.success = True
        response.message = 'simulator reset to t = 0'
        return response

    def _on_incompatible_qos(self, info: QoSRequestedIncompatibleQoSInfo) -> None:
        policy = getattr(info.last_policy_kind, 'name', info.last_policy_kind)
        self.get_logger().error(
            f'a publisher of {self._cmd_sub.topic_name} offers an incompatible QoS ({policy}; '
            f'{info.total_count} so far): its commands never arrive; publish them reliable',
            throttle_duration_sec=_THROTTLE_S)

    # ------------------------------------------------------------------ internals

    def _settled(self) -> bool:
        """Matched (and, waiting for a recorder, matched for ``SETTLE_S`` of wall time)."""
        if not self._matched():
            self._matched_since = None
            return False
        if not self._wait_for_recorder:
            return True
        now = time.monotonic()
        if self._matched_since is None:
            self._matched_since = now
        return now - self._matched_since >= SETTLE_S

    def _matched(self) -> bool:
        if not (self._js_pub.get_subscription_count() > 0 and self._pose_pub.get_subscription_count() > 0
                and self._cmd_sub.get_publisher_count() > 0):
            return False
        if not self._wait_for_recorder:
            return True
        pubs = (self._clock_pub, self._js_pub, self._pose_pub, self._jac_pub)
        return self._jac_pub.get_subscription_count() > 0 and all(
            p.get_subscription_count() >= self.count_subscribers(p.topic_name) for p in pubs)

    def _done(self) -> bool:
        if self._max_steps is None or self._k < self._max_steps:
            return False
        if not self._finished_logged:
            self._finished_logged = True
            self.get_logger().info(f'duration reached at t = {self.sim_time:g} s: ignoring commands')
        return True

    def _checked(self, data: Any) -> np.ndarray:
        omega = np.asarray(data, dtype=np.float64)
        if omega.shape != (self._n,):
            self.get_logger().error(f'command has {omega.size} values, expected {self._n} '
                                    f'(command_joints {self._commanded_names}): applying zero velocity',
                                    throttle_duration_sec=_THROTTLE_S)
            return self._zero
        if not np.isfinite(omega).all():
            self.get_logger().error(f'command {omega.tolist()} is not finite: applying zero velocity',
                                    throttle_duration_sec=_THROTTLE_S)
            return self._zero
        limits = self._cmd_limits
        over = np.flatnonzero(np.abs(omega) > limits)
        if over.size:
            self.get_logger().warn(
                'command beyond the velocity limit, clipped: ' + ', '.join(
                    f'{self._commanded_names[i]} {omega[i]:.6g} -> +-{limits[i]:g}' for i in over[:3])
                + (f' (+{over.size - 3} more)' if over.size > 3 else ''), throttle_duration_sec=_THROTTLE_S)
        return omega

    def _step(self, omega: np.ndarray) -> None:
        self._state = self._sim.step(omega)
        self._k += 1
        self._publish_state()

    def _publish_view(self) -> None:
        """Create the viewer publishers; publish /robot_description and /tf_static (latched)."""
        latched = qos_profile(itf.QOS_LATCHED)
        description = self.create_publisher(String, itf.topic(itf.ROBOT_DESCRIPTION).relative, latched)
        description.publish(MessageFactory.description_bytes(self._model.description))
        self._tf_pub: Any = None
        tf_class = tf_message_class()
        if tf_class is None:
            self.get_logger().info('tf2_msgs is not importable: no live /tf (the recorder derives it for the bag)')
            return
        static = self.create_publisher(tf_class, itf.topic(itf.TF_STATIC).relative, latched)
        transforms = self._model.static_transforms()
        static.publish(TfSerializer()(0, transforms))
        self._tf_bytes = TfSerializer()
        self._tf_pub = self.create_publisher(tf_class, itf.topic(itf.TF).relative, qos_profile(itf.QOS_PUBLISH))

    def _publish_state(self) -> None:
        s = self._state
        stamp_ns = itf.step_stamp_ns(self._k, self._ts)
        stamp = stamp_msg(stamp_ns)
        self._clock_pub.publish(Clock(clock=stamp))
        self._js_pub.publish(JointState(header=Header(stamp=stamp), name=self._names,
                                        position=float_array(s.q), velocity=float_array(s.dq)))
        x, y, z = s.ee_position.tolist()
        qx, qy, qz, qw = s.ee_orientation.tolist()
        self._pose_pub.publish(PoseStamped(
            header=Header(stamp=stamp, frame_id=self._params.frame_id),
            pose=Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))))
        self._jac_pub.publish(matrix_msg(s.jacobian))
        if self._tf_pub is not None:
            self._tf_pub.publish(self._tf_bytes(stamp_ns, self._model.transforms(dict(zip(self._names, s.q.tolist())))))
        self._last_publish = time.monotonic()


def main(args: list[str] | None = None) -> int:
    """Run the simulator node until Ctrl-C."""
    return spin_node(SimNode, args, (ControlError, SimulatorError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
