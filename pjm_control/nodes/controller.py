"""``pjm_controller``: the PJM/FREN controller as a managed (lifecycle) rclpy node.

The lifecycle states, as ros2_control controllers use them (README, "The controller's lifecycle"):

* unconfigured: parameters declared and validated (a bad file ends the process with one line);
* configure: builds the ROS-free :class:`~pjm_control.controller.PJMController` (J_hat(0) is
  validated against Corollary 1 here; a rank-deficient description fails the transition);
* activate: resets to J_hat(0), k = 0, and starts stepping and commanding;
* deactivate: commands zero velocity once and stops stepping; cleanup drops the controller.

Every way out of active commands zero velocity once: deactivate, shutdown, an error in a
transition (``on_error``, back to unconfigured) and an exception in a control callback (the
exception then ends the node, as before). A ``change_state`` request the current state has no
transition for -- by label or by id, e.g. activate before configure or anything after shutdown --
is refused (``success = False``, a warning) instead of ending the node
(:func:`~pjm_control.nodes.ros_adapters.guard_change_state`).

``autostart`` configures and activates at start-up (what ``pjm run``, the launch file and the
README's multi-process recipe use). While active, one control step runs per state stamp: the
step for stamp t runs once /joint_states, /ee_pose, /pjm/reference and /pjm/reference_velocity
stamped t are all in and t is newer than the last step (deterministic in lockstep;
:class:`~pjm_control.synchronizer.StampSynchronizer`). Inputs stamped more than
``SYNC_HORIZON_NS`` (1 s) before or after the last /joint_states are dropped and counted, and at
most 256 incomplete stamps are kept (the farthest from /joint_states goes first), so a flood of
bogus stamps neither grows the buffer nor stops the loop; one throttled warning gives the counts.
The two reference topics are taken raw and drained: one executor wake-up takes the message and up
to ``_DRAIN`` queued behind it, files each by its serialized stamp and deserializes only a set that
completes, so a flood costs microseconds a message instead of an executor turn each; their queue
(``_REFERENCE_DEPTH``, KEEP_LAST) keeps the real reference through a busy spell, and the drop
warning is throttled before rclpy's logger is called; control keeps its rate
(benchmarks/bench_flood.py).
A complete set at the last step's stamp re-publishes that step's outputs; /joint_states stamped before the
last step (the simulator was reset) restarts at J_hat(0). A wall-time watchdog commands zero
velocity once when no step happened for ``state_timeout``; a non-finite state commands zero.
Parameter changes are validated as one snapshot; a refused change keeps the old value.
``~/reset`` (std_srvs/Trigger) restarts at J_hat(0). It never subscribes /pjm/true_jacobian.

Joints: q is taken from /joint_states by name, in ``joint_names`` order (the message may carry more
joints, e.g. held gripper fingers), and the command carries exactly ``joint_names``. A joint of
joint_names that /joint_states lacks is refused (an error naming both lists, no step). That the
simulator commands the same joints in the same order cannot be seen from the topics (the command
names no joints); ``pjm run`` checks it before anything runs.

Task pose (``task: pose``, doc/pose.md; fixed at start-up): the reference slot takes
/pjm/reference_pose (the goal pose: chi_d and R_goal) instead of /pjm/reference, the measurement is
/ee_pose's position and orientation, /pjm/jacobian carries 6 x n, /pjm/error, /pjm/gains and
/pjm/fren_input keep the position rows and the orientation rows go out on /pjm/orientation_error,
/pjm/orientation_gains and /pjm/orientation_fren_input (:data:`~pjm_control.interface.POSE_TOPICS`).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import Trigger

from pjm_control import interface as itf
from pjm_control.controller import ControlOutput, PJMController
from pjm_control.controller_params import CONTROLLER_NODE, ControllerParams
from pjm_control.errors import ControlError, InvalidInputError
from pjm_control.nodes.ros_adapters import (
    ArrayMessages,
    LogThrottle,
    check_changes,
    declare_snapshot,
    guard_change_state,
    qos_profile,
    spin_node,
    stamp_ns,
    steady_clock,
    vector3,
    vector_msg,
)
from pjm_control.pose_controller import PoseController, make_controller
from pjm_control.synchronizer import StampSynchronizer, header_stamp_ns

__all__ = ['ControllerNode', 'main']


_JS, _POSE, _REF, _REFV = range(4)
_MAX_PENDING = 256  # buffered stamps (a few are in flight in lockstep)
SYNC_HORIZON_NS = 1_000_000_000  # inputs stamped farther than 1 s from the last /joint_states are dropped
_THROTTLE_S = 2.0
_REFERENCE_DEPTH = 1000  # a flood's 0.5 s at 2,000 messages/s: the real reference outlives a busy spell
_DRAIN = 256  # queued reference messages taken per wake-up beyond the first (the states get their turn)


class ControllerNode(LifecycleNode):
    """The PJM/FREN controller node.

    Args:
        state_qos: QoS of the state subscriptions (default best effort).
        resend_on_repeat: Re-publish the outputs of the last step when its state arrives again.
        **kwargs: Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
            ``parameter_overrides``...).

    Raises:
        ParameterError: a parameter is refused (names the key).
        ControlError: ``autostart`` is set and configuring failed (e.g. J_hat(0) rank deficient).
    """

    def __init__(self, *, state_qos: QoSProfile | None = None, resend_on_repeat: bool = True,
                 **kwargs: Any) -> None:
        super().__init__(CONTROLLER_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        self._params = declare_snapshot(self, ControllerParams)
        self._controller: PJMController | PoseController | None = None
        self._pose = self._params.task == 'pose'
        self._active = False
        self._resend = resend_on_repeat
        self._arrays = ArrayMessages()
        self._drop_warning = LogThrottle(_THROTTLE_S)
        self._reset_loop()
        self._joint_map: tuple[tuple[str, ...], np.ndarray] | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_change_state(self)

        pub = qos_profile(itf.QOS_PUBLISH)
        self._cmd_pub = self.create_lifecycle_publisher(Float64MultiArray, itf.topic(itf.COMMANDS).relative, pub)
        self._jac_pub = self.create_lifecycle_publisher(Float64MultiArray, itf.topic(itf.JACOBIAN).relative, pub)
        self._err_pub = self.create_lifecycle_publisher(Vector3Stamped, itf.topic(itf.ERROR).relative, pub)
        self._gain_pub = self.create_lifecycle_publisher(Vector3Stamped, itf.topic(itf.GAINS).relative, pub)
        self._fren_pub = self.create_lifecycle_publisher(Vector3Stamped, itf.topic(itf.FREN_INPUT).relative, pub)
        self._exc_pub = self.create_lifecycle_publisher(Float64MultiArray, itf.topic(itf.EXCITATION).relative, pub)
        self._orientation_pubs = [self.create_lifecycle_publisher(Vector3Stamped, itf.topic(name).relative, pub)
                                  for name in (itf.ORIENTATION_ERROR, itf.ORIENTATION_GAINS,
                                               itf.ORIENTATION_FREN_INPUT)] if self._pose else []
        sq = state_qos or qos_profile(itf.QOS_STATE)
        rq = qos_profile(replace(itf.QOS_COMMAND, depth=_REFERENCE_DEPTH))
        self.create_subscription(JointState, itf.topic(itf.JOINT_STATES).relative, self._on_joint_state, sq)
        self.create_subscription(PoseStamped, itf.topic(itf.EE_POSE).relative,
                                 lambda m: self._put(_POSE, stamp_ns(m.header.stamp), m), sq)
        self._ref_type: type[PointStamped] | type[PoseStamped] = PoseStamped if self._pose else PointStamped
        ref_topic = itf.REFERENCE_POSE if self._pose else itf.REFERENCE  # task pose: the goal pose carries chi_d
        self._refs = {slot: self.create_subscription(cls, itf.topic(name).relative,
                                                     lambda data, slot=slot: self._on_reference(slot, data), rq,
                                                     raw=True)
                      for slot, cls, name in ((_REF, self._ref_type, ref_topic),
                                              (_REFV, Vector3Stamped, itf.REFERENCE_VELOCITY))}
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._watchdog = self.create_timer(self._watchdog_period(), self._check_stale, clock=steady_clock())
        if self._params.autostart:
            self._autostart()

    # ------------------------------------------------------------------ properties

    @property
    def params(self) -> ControllerParams:
        """The running parameter snapshot."""
        return self._params

    @property
    def controller(self) -> PJMController | PoseController | None:
        """The ROS-free controller (None until configured)."""
        return self._controller

    @property
    def active(self) -> bool:
        """Whether the node is in the active state (stepping and commanding)."""
        return self._active

    # ------------------------------------------------------------------ lifecycle

    def _autostart(self) -> None:
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ControlError(f'{CONTROLLER_NODE}: configure failed (see the log above); fix the '
                               f'J_hat(0) description or set autostart false')
        self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the controller from the current snapshot (validates J_hat(0))."""
        try:
            self._controller = make_controller(self._params)
        except ControlError as exc:
            self.get_logger().error(f'configure: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._warn_tuning(self._params)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start at J_hat(0), k = 0, and command."""
        self._restart()
        self._active = True
        self.get_logger().info('active: J_hat(0), k = 0')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Command zero velocity once, then stop stepping."""
        self._stop()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the controller."""
        self._controller = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Command zero velocity if active."""
        self._stop()
        self._controller = None
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition callback raised: command zero velocity if active, drop the controller."""
        self._stop()
        self._controller = None
        self.get_logger().error(f'error while {state.label}: unconfigured (configure and activate again)')
        return TransitionCallbackReturn.SUCCESS

    def _stop(self) -> None:
        if self._active:
            self._command_zero('leaving the active state')
            self._active = False

    def _command_zero(self, why: str) -> None:
        """Publish zero velocity, even while the lifecycle publishers are deactivated."""
        Publisher.publish(self._cmd_pub, self._zero_command())  # past the lifecycle gate
        self.get_logger().info(f'{why}: commanded zero velocity')

    # ------------------------------------------------------------------ callbacks

    def _on_joint_state(self, msg: JointState) -> None:
        t = stamp_ns(msg.header.stamp)
        if self._last_stamp is not None and t < self._last_stamp:
            self.get_logger().warn(f'time went back ({self._last_stamp} -> {t} ns): restarting at J_hat(0)')
            self._restart()
        self._put(_JS, t, msg)

    def _on_reference(self, slot: int, data: bytes) -> None:
        """A raw reference message and up to ``_DRAIN`` queued behind it, filed by their stamps."""
        sub: Subscription = self._refs[slot]
        for _ in range(_DRAIN):
            self._put(slot, header_stamp_ns(data), data)
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return
            data = taken[0]
        self._put(slot, header_stamp_ns(data), data)

    def _put(self, slot: int, t: int, msg: Any) -> None:
        if not self._active:
            return
        sync = self._sync
        dropped = sync.dropped
        try:
            done = sync.put(slot, t, msg)
            if done is None:
                return
            t = done.stamp_ns
            if self._last_stamp is None or t > self._last_stamp:
                self._step(t, *done.messages)
                sync.drop_through(t)
            elif t == self._last_stamp and self._resend and self._last_out is not None:
                self._publish(*self._last_out)
        except Exception:
            self._command_zero('an exception in a control callback')
            raise
        finally:
            if sync.dropped != dropped and self._drop_warning.due():
                self.get_logger().warn(
                    f'inputs dropped so far: {sync.stale} stamped more than {SYNC_HORIZON_NS / 1e9:g} s before '
                    f'and {sync.future} after the last /joint_states, {sync.evicted} stamps without a complete '
                    f'set (joint_states, ee_pose, reference, reference_velocity) beyond {sync.max_pending}; '
                    f'do the publishers share the simulator\'s stamps?')

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        try:
            new = check_changes(ControllerParams, self._params, params)
            if new.task != self._params.task:
                raise ValueError(f'task: {new.task!r}: the task is fixed at start-up (it chooses the topics); '
                                 f'restart the node with task {new.task}')
            if new is not self._params and self._controller is not None:
                self._controller.set_params(new)
        except (ControlError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if new is self._params:
            return SetParametersResult(successful=True)
        old, self._params = self._params, new
        self._warn_tuning(new)
        self._joint_map = None
        if new.state_timeout != old.state_timeout:
            self.destroy_timer(self._watchdog)
            self._watchdog = self.create_timer(self._watchdog_period(), self._check_stale, clock=steady_clock())
        return SetParametersResult(successful=True)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self._controller is None:
            response.success = False
            response.message = 'not configured: configure and activate the node first'
            return response
        self._restart()
        self.get_logger().info('reset: J_hat(0), k = 0')
        response.success = True
        response.message = 'controller reset to J_hat(0), k = 0'
        return response

    def _check_stale(self) -> None:
        if not self._active or self._stale or self._last_step_wall is None \
                or time.monotonic() - self._last_step_wall <= self._params.state_timeout:
            return
        # Once per stale spell: a velocity controller holds it, and a lockstep plant is not
        # driven on by a stream of zeros.
        self._stale = True
        self._cmd_pub.publish(self._zero_command())
        self.get_logger().warn(f'no control step for {self._params.state_timeout:g} s: commanding zero velocity')

    # ------------------------------------------------------------------ step

    def _watchdog_period(self) -> float:
        return min(0.1, self._params.state_timeout / 2.0)

    def _zero_command(self) -> Float64MultiArray:
        return vector_msg(np.zeros(self._params.n_joints))

    def _reset_loop(self) -> None:
        self._sync: StampSynchronizer[Any] = StampSynchronizer(slots=4, max_pending=_MAX_PENDING,
                                                               horizon_ns=SYNC_HORIZON_NS, anchor_slot=_JS)
        self._last_stamp: int | None = None
        self._last_out: tuple[Any, ...] | None = None
        self._last_step_wall: float | None = None  # the watchdog is armed by the first step
        self._stale = False

    def _restart(self) -> None:
        if self._controller is not None:
            self._controller.reset()
        sync = self._sync
        self._reset_loop()
        sync.clear_slot(_JS)
        self._sync = sync

    def _joint_order(self, names: list[str]) -> np.ndarray | None:
        key = tuple(names)
        if self._joint_map is not None and self._joint_map[0] == key:
            return self._joint_map[1]
        index = {n: i for i, n in enumerate(key)}
        missing = [n for n in self._params.joint_names if n not in index]
        if missing:
            self.get_logger().error(f'joint_names {list(self._params.joint_names)} differ from the joints '
                                    f'/joint_states carries {list(key)}: {missing} missing, no step; set '
                                    f'joint_names to the joints the simulator commands (pjm_sim command_joints)',
                                    throttle_duration_sec=_THROTTLE_S)
            return None
        order = np.array([index[n] for n in self._params.joint_names], dtype=np.intp)
        self._joint_map = (key, order)
        return order

    def _step(self, t: int, js: JointState, pose: PoseStamped, ref_cdr: bytes, refv_cdr: bytes) -> None:
        order = self._joint_order(js.name)
        if order is None or self._controller is None:
            return
        if len(js.position) != len(js.name):
            self.get_logger().error('/joint_states position and name differ in length: no step',
                                    throttle_duration_sec=_THROTTLE_S)
            return
        q = np.asarray(js.position, dtype=np.float64)[order]
        ref = deserialize_message(ref_cdr, self._ref_type)
        refv = deserialize_message(refv_cdr, Vector3Stamped)
        try:
            out = self._controller.step(q, *self._task_inputs(pose, ref, refv))
        except InvalidInputError as exc:
            self._cmd_pub.publish(self._zero_command())
            self.get_logger().error(f'state at {t} ns: {exc}: commanding zero velocity',
                                    throttle_duration_sec=_THROTTLE_S)
            return
        self._last_stamp = t
        self._last_out = (js.header.stamp, pose.header.frame_id, out)
        self._last_step_wall = time.monotonic()
        if self._stale:
            self._stale = False
            self.get_logger().info('control steps resumed')
        self._publish(*self._last_out)

    def _task_inputs(self, pose: PoseStamped, ref: PointStamped | PoseStamped,
                     refv: Vector3Stamped) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The controller's chi, chi_d and nu_d: 3-vectors, or with task pose the 7-vector poses and the
        6-vector feed-forward (zero angular part: the goal orientation only jumps, doc/pose.md)."""
        p, v = pose.pose.position, refv.vector
        if not isinstance(ref, PoseStamped):
            r = ref.point
            return np.array((p.x, p.y, p.z)), np.array((r.x, r.y, r.z)), np.array((v.x, v.y, v.z))
        o, r, g = pose.pose.orientation, ref.pose.position, ref.pose.orientation
        return (np.array((p.x, p.y, p.z, o.x, o.y, o.z, o.w)), np.array((r.x, r.y, r.z, g.x, g.y, g.z, g.w)),
                np.array((v.x, v.y, v.z, 0.0, 0.0, 0.0)))

    def _publish(self, stamp: Any, frame_id: str, out: ControlOutput) -> None:
        header = Header(stamp=stamp, frame_id=frame_id)
        self._cmd_pub.publish(self._arrays.vector(out.omega))
        self._jac_pub.publish(self._arrays.matrix(out.J_hat))
        self._err_pub.publish(Vector3Stamped(header=header, vector=vector3(out.error[:3])))
        self._gain_pub.publish(Vector3Stamped(header=header, vector=vector3(out.gains[:3])))
        self._fren_pub.publish(Vector3Stamped(header=header, vector=vector3(out.fren_input[:3])))
        self._exc_pub.publish(self._arrays.vector(out.excitation))
        for publisher, values in zip(self._orientation_pubs, (out.error, out.gains, out.fren_input)):
            publisher.publish(Vector3Stamped(header=header, vector=vector3(values[3:])))

    def _warn_tuning(self, params: ControllerParams) -> None:
        if params.allow_unsafe_tuning:
            for violation in params.tuning_violations():
                self.get_logger().warn(f'allow_unsafe_tuning: {violation.warning}')


def main(args: list[str] | None = None) -> int:
    """Run the controller node until Ctrl-C or SIGTERM."""
    return spin_node(ControllerNode, args, (ControlError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
