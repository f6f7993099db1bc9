"""``pjm_controller``: the PJM/FREN controller as an rclpy node.

Subscribes /joint_states and /ee_pose (best effort: also matches a best-effort driver),
/pjm/reference and /pjm/reference_velocity (reliable). It never subscribes /pjm/true_jacobian.

One control step per state: messages are buffered by header stamp, and the step for stamp t
runs when /joint_states, /ee_pose, /pjm/reference and /pjm/reference_velocity stamped t are all
there and t is newer than the last step's stamp -- deterministic in lockstep whatever order the
four arrive in. A complete set at the last step's stamp (the simulator re-publishing a state
whose command got lost during discovery) re-publishes that step's outputs instead of stepping.
/joint_states stamped before the last step (the clock went back: the simulator was reset)
restarts the controller at J_hat(0).

Publishes /velocity_controller/commands (n joint velocities in joint_names order, for a
ros2_control JointGroupVelocityController) and the diagnostics /pjm/jacobian (J_hat(k) after
the update of step k), /pjm/error, /pjm/gains, /pjm/fren_input, stamped like the state, in the
frame of /ee_pose.

Safety: a wall-time watchdog publishes zero velocity (once, with a warning) when no step
happened within ``state_timeout`` (armed by the first step, re-armed by the next good one), and
a non-finite state gives a zero command.
Parameter changes are validated as a whole snapshot (ControllerParams.from_dict over the
running one); a refused change keeps the old value and returns the reason. ``~/reset``
(std_srvs/Trigger) restarts at J_hat(0).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, PoseStamped, Vector3, Vector3Stamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import Trigger

from pjm_control.controller import ControlOutput, PJMController
from pjm_control.errors import ControlError, InvalidInputError
from pjm_control.nodes._ros import (
    COMMAND_QOS,
    PUBLISH_QOS,
    STATE_QOS,
    check_changes,
    declare_snapshot,
    matrix_msg,
    run_node,
    stamp_ns,
    steady_clock,
    vector_msg,
)
from pjm_control.controller_params import CONTROLLER_NODE, ControllerParams

__all__ = ['ControllerNode', 'main']


_JS, _POSE, _REF, _REFV = range(4)
_MAX_PENDING = 256  # buffered stamps (a few are in flight in lockstep)
_THROTTLE_S = 2.0


class ControllerNode(Node):
    """The PJM/FREN controller node.

    Args:
        state_qos: QoS of the state subscriptions (default best effort).
        resend_on_repeat: Re-publish the outputs of the last step when its state arrives again.
        **kwargs: Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).
    """

    def __init__(self, *, state_qos: QoSProfile | None = None, resend_on_repeat: bool = True,
                 **kwargs: Any) -> None:
        super().__init__(CONTROLLER_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        self._params = declare_snapshot(self, ControllerParams)
        self._state_timeout = self._params.state_timeout
        self._controller = PJMController(self._params)
        self._warn_tuning(self._params)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._resend = resend_on_repeat
        self._pending: dict[int, list[Any]] = {}
        self._last_stamp: int | None = None
        self._last_out: tuple[Any, ...] | None = None
        self._last_step_wall: float | None = None  # watchdog armed after the first step
        self._stale = False
        self._joint_map: tuple[tuple[str, ...], np.ndarray] | None = None
        self._zero = vector_msg(np.zeros(self._params.n_joints))

        self._cmd_pub = self.create_publisher(Float64MultiArray, 'velocity_controller/commands', PUBLISH_QOS)
        self._jac_pub = self.create_publisher(Float64MultiArray, 'pjm/jacobian', PUBLISH_QOS)
        self._err_pub = self.create_publisher(Vector3Stamped, 'pjm/error', PUBLISH_QOS)
        self._gain_pub = self.create_publisher(Vector3Stamped, 'pjm/gains', PUBLISH_QOS)
        self._fren_pub = self.create_publisher(Vector3Stamped, 'pjm/fren_input', PUBLISH_QOS)
        sq = state_qos or STATE_QOS
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, sq)
        self.create_subscription(PoseStamped, 'ee_pose', lambda m: self._put(_POSE, m), sq)
        self.create_subscription(PointStamped, 'pjm/reference', lambda m: self._put(_REF, m), COMMAND_QOS)
        self.create_subscription(Vector3Stamped, 'pjm/reference_velocity',
                                 lambda m: self._put(_REFV, m), COMMAND_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        period = min(0.1, self._state_timeout / 2.0)
        self._watchdog = self.create_timer(period, self._check_stale, clock=steady_clock())

    # ------------------------------------------------------------------ properties

    @property
    def params(self) -> ControllerParams:
        """The running parameter snapshot."""
        return self._params

    @property
    def controller(self) -> PJMController:
        """The ROS-free controller."""
        return self._controller

    # ------------------------------------------------------------------ callbacks

    def _on_joint_state(self, msg: JointState) -> None:
        t = stamp_ns(msg.header.stamp)
        if self._last_stamp is not None and t < self._last_stamp:
            self.get_logger().warn(f'time went back ({self._last_stamp} -> {t} ns): restarting at J_hat(0)')
            self._restart()
        self._put(_JS, msg)

    def _put(self, slot: int, msg: Any) -> None:
        t = stamp_ns(msg.header.stamp)
        entry = self._pending.get(t)
        if entry is None:
            if len(self._pending) >= _MAX_PENDING:
                del self._pending[min(self._pending)]
                self.get_logger().warn(
                    f'{_MAX_PENDING} stamps without a complete set (joint_states, ee_pose, reference, '
                    f'reference_velocity of one stamp): dropping the oldest; do the publishers share stamps?',
                    throttle_duration_sec=_THROTTLE_S)
            entry = self._pending[t] = [None, None, None, None]
        entry[slot] = msg
        if None in entry:
            return
        del self._pending[t]
        if self._last_stamp is None or t > self._last_stamp:
            self._step(t, *entry)
            for old in [s for s in self._pending if s <= t]:
                del self._pending[old]
        elif t == self._last_stamp and self._resend and self._last_out is not None:
            self._publish(*self._last_out)

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        try:
            new = check_changes(ControllerParams, self._params, params)
            if new is not self._params:
                self._controller.set_params(new)
        except (ControlError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if new is not self._params:
            self._warn_tuning(new)
            self._joint_map = None
            self._params = new
        if new.state_timeout != self._state_timeout:
            self._state_timeout = new.state_timeout
            self._watchdog.cancel()
            self.destroy_timer(self._watchdog)
            self._watchdog = self.create_timer(min(0.1, self._state_timeout / 2.0), self._check_stale,
                                               clock=steady_clock())
        return SetParametersResult(successful=True)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._controller.reset()
        self._last_out = None
        self._last_step_wall = None
        self._stale = False
        self.get_logger().info('reset: J_hat(0), k = 0')
        response.success = True
        response.message = 'controller reset to J_hat(0), k = 0'
        return response

    def _check_stale(self) -> None:
        if self._stale or self._last_step_wall is None \
                or time.monotonic() - self._last_step_wall <= self._state_timeout:
            return
        # Once per stale spell: a velocity controller holds it, and a lockstep plant is not
        # driven on by a stream of zeros.
        self._stale = True
        self._cmd_pub.publish(self._zero)
        self.get_logger().warn(f'no control step for {self._state_timeout:g} s: commanding zero velocity')

    # ------------------------------------------------------------------ step

    def _restart(self) -> None:
        self._controller.reset()
        self._last_stamp = None
        self._last_out = None
        self._pending = {t: e for t, e in self._pending.items() if e[_JS] is None}

    def _joint_order(self, names: list[str]) -> np.ndarray | None:
        key = tuple(names)
        if self._joint_map is not None and self._joint_map[0] == key:
            return self._joint_map[1]
        index = {n: i for i, n in enumerate(key)}
        missing = [n for n in self._params.joint_names if n not in index]
        if missing:
            self.get_logger().error(f'/joint_states lacks joints {missing}: no step',
                                    throttle_duration_sec=_THROTTLE_S)
            return None
        order = np.array([index[n] for n in self._params.joint_names], dtype=np.intp)
        self._joint_map = (key, order)
        return order

    def _step(self, t: int, js: JointState, pose: PoseStamped, ref: PointStamped,
              refv: Vector3Stamped) -> None:
        order = self._joint_order(js.name)
        if order is None:
            return
        if len(js.position) != len(js.name):
            self.get_logger().error('/joint_states position and name differ in length: no step',
                                    throttle_duration_sec=_THROTTLE_S)
            return
        q = np.asarray(js.position, dtype=np.float64)[order]
        p, r, v = pose.pose.position, ref.point, refv.vector
        chi = np.array((p.x, p.y, p.z))
        chi_d = np.array((r.x, r.y, r.z))
        nu_d = np.array((v.x, v.y, v.z))
        try:
            out = self._controller.step(q, chi, chi_d, nu_d)
        except InvalidInputError as exc:
            self._cmd_pub.publish(self._zero)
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

    def _publish(self, stamp: Any, frame_id: str, out: ControlOutput) -> None:
        header = Header(stamp=stamp, frame_id=frame_id)
        self._cmd_pub.publish(vector_msg(out.omega))
        self._jac_pub.publish(matrix_msg(out.J_hat))
        self._err_pub.publish(_vector3_stamped(header, out.error))
        self._gain_pub.publish(_vector3_stamped(header, out.gains))
        self._fren_pub.publish(_vector3_stamped(header, out.fren_input))

    def _warn_tuning(self, params: ControllerParams) -> None:
        if params.allow_unsafe_tuning:
            for violation in params.tuning_violations():
                self.get_logger().warn(f'allow_unsafe_tuning: {violation}')


def _vector3_stamped(header: Header, v: np.ndarray) -> Vector3Stamped:
    x, y, z = v.tolist()
    return Vector3Stamped(header=header, vector=Vector3(x=x, y=y, z=z))


def main(args: list[str] | None = None) -> int:
    """Run the controller node until Ctrl-C."""
    return run_node(CONTROLLER_NODE, lambda: ControllerNode(), args, (ControlError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
