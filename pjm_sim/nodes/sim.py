"""``pjm_sim``: the PyBullet plant as a managed (lifecycle) rclpy node, and the graph's clock source.

State k goes out on /clock, /joint_states, /ee_pose, /pjm/true_jacobian (and /pjm/true_ee_pose for a
measuring plant, /tf where ``tf2_msgs`` is importable), /robot_description and /tf_static once, transient
local, as the bytes the ROS-free engine records (:mod:`pjm_sim.sim_messages`). Lifecycle and modes
(doc/ros2_workflow.md): *activate* publishes the state and starts stepping; ``realtime`` activates at
start-up and steps on a wall timer (:class:`~pjm_sim.command_check.CommandHold`), ``lockstep`` once per
command (:class:`~pjm_sim.lockstep.StepGate`: start, late duplicates, ``duration``) once its topics
matched (and :data:`~pjm_sim.nodes.RECORDER_READY` with ``wait_for_recorder``).
:data:`~pjm_sim.nodes.RECORDER_FAILED` stops the run for good; bad commands apply zero velocity
(:mod:`pjm_sim.command_check`); ``~/reset`` (std_srvs/Trigger) restarts at t = 0.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_msgs.msg import Empty, Float64MultiArray, String
from std_srvs.srv import Trigger

from pjm_control import interface as itf
from pjm_control.errors import ControlError
from pjm_control.nodes.ros_adapters import (
    LogThrottle,
    declare_snapshot,
    guard_change_state,
    message_class,
    qos_profile,
    spin_node,
    steady_clock,
    tf_message_class,
)
from pjm_sim.command_check import CommandHold, check_command
from pjm_sim.lockstep import Decision, StepGate
from pjm_sim.nodes import RECORDER_FAILED, RECORDER_READY
from pjm_sim.plant import SimState, Simulator, SimulatorError
from pjm_sim.run_config import SIM_NODE, SimParams
from pjm_sim.sim_messages import SimMessages, start_line
from pjm_sim.visualization import RobotModel

__all__ = ['REPUBLISH_PERIOD_S', 'SimNode', 'main']

REPUBLISH_PERIOD_S = 0.5
_START_POLL_S = 0.05
_THROTTLE_S = 2.0


class SimNode(LifecycleNode):
    """The simulator node.

    Args:
        autostart: Activate itself (realtime: at start-up; lockstep: once the graph is ready). The
            in-process graph passes False and calls ``trigger_activate()`` when every endpoint matched.
        republish_period: Wall seconds between re-publications of t = 0 while no command has come
            (lockstep); None never re-publishes.
        **kwargs: Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``, ``parameter_overrides``...).
    """

    def __init__(self, *, autostart: bool = True, republish_period: float | None = REPUBLISH_PERIOD_S,
                 **kwargs: Any) -> None:
        super().__init__(SIM_NODE, automatically_declare_parameters_from_overrides=True, **kwargs)
        p = self._params = declare_snapshot(self, SimParams, read_only=True)
        self._lockstep, self._autostart = p.mode == 'lockstep', autostart
        self._gate = StepGate(duration=p.duration, sample_time=p.sample_time, republish_period=republish_period)
        self._sim = Simulator(p)
        self._model = RobotModel.from_urdf(self._sim.urdf_path, frame_id=p.frame_id)
        self._names, self._commanded_names = list(self._sim.joint_names), list(self._sim.command_joints)
        self._limits = self._sim.commanded(self._sim.velocity_limits)
        self._zero = np.zeros(self._sim.n_commands)
        self._hold = CommandHold(timeout=p.command_timeout, zero=self._zero)
        self._command_log = LogThrottle(_THROTTLE_S)
        self._messages = SimMessages(sim=self._sim, params=p, model=self._model)
        self._active = self._recorder_ready = False
        self._restart()

        pub, latched = qos_profile(itf.QOS_PUBLISH), qos_profile(itf.QOS_LATCHED)
        self._pubs = [self.create_publisher(message_class(itf.topic(name).msgtype), itf.topic(name).relative, pub)
                      for name in self._messages.topics]
        description = self.create_publisher(String, itf.topic(itf.ROBOT_DESCRIPTION).relative, latched)
        tf_class = tf_message_class()
        self._tf_pub = None if tf_class is None else self.create_publisher(tf_class, itf.topic(itf.TF).relative, pub)
        static = None if tf_class is None else self.create_publisher(tf_class, itf.topic(itf.TF_STATIC).relative,
                                                                      latched)
        self._cmd_sub = self.create_subscription(
            Float64MultiArray, itf.topic(itf.COMMANDS).relative, self._on_command, qos_profile(itf.QOS_COMMAND),
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos))
        if p.wait_for_recorder:
            self.create_subscription(Empty, RECORDER_READY, self._on_recorder_ready, latched)
        self.create_subscription(String, RECORDER_FAILED, self._on_recorder_failed, latched)
        self.create_service(Trigger, '~/reset', self._on_reset)
        period = _START_POLL_S if self._lockstep else p.sample_time / p.real_time_factor
        self.create_timer(period, self._supervise if self._lockstep else self._tick, clock=steady_clock())

        description.publish(self._messages.description())
        if static is not None:
            static.publish(self._messages.static_tf())
        self.get_logger().info(start_line(sim=self._sim, params=p, live_tf=tf_class is not None))
        guard_change_state(self)
        self.trigger_configure()
        if autostart and not self._lockstep:
            self.trigger_activate()

    @property
    def params(self) -> SimParams:
        """The parameter snapshot."""
        return self._params

    @property
    def active(self) -> bool:
        """The node is active: it publishes states and steps."""
        return self._active

    @property
    def steps(self) -> int:
        """Plant steps since the last reset."""
        return self._gate.k

    @property
    def republished(self) -> int:
        """Re-publications of t = 0 (lockstep, before the first command) whose late answer has not come."""
        return self._gate.republished

    @property
    def sim_time(self) -> float:
        """Sim time of the current state, s."""
        return self._gate.k * self._params.sample_time

    @property
    def joint_names(self) -> list[str]:
        """Every movable joint of the simulated robot, the order of /joint_states."""
        return list(self._names)

    @property
    def command_joints(self) -> list[str]:
        """The commanded joints, in the order of the command's values (``command_joints``)."""
        return list(self._commanded_names)

    @property
    def state(self) -> SimState:
        """The current plant state."""
        return self._state

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish the current state and start stepping."""
        self._active = True
        self._publish_state()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop stepping (the state stays where it is)."""
        self._active = False
        return super().on_deactivate(state)

    def destroy_node(self) -> None:
        """Close the physics client, then destroy the node."""
        self._sim.close()
        super().destroy_node()

    def _on_command(self, msg: Float64MultiArray) -> None:
        if not self._active:
            return
        verdict = check_command(msg.data, limits=self._limits, names=self._commanded_names)
        if (verdict.error or verdict.warning) and self._command_log.due():  # a flood of bad ones costs little
            (self.get_logger().error if verdict.error else self.get_logger().warn)(verdict.error or verdict.warning)
        if self._lockstep:
            self._act(self._gate.command(verdict.omega), verdict.omega)
        else:
            self._hold.put(verdict.omega, now=time.monotonic())

    def _on_recorder_ready(self, msg: Empty) -> None:
        self._recorder_ready = True

    def _on_recorder_failed(self, msg: String) -> None:
        self._autostart = False
        self.get_logger().error(f'the recorder stopped ({msg.data}): stopping the run at t = {self.sim_time:g} s')
        if self._active:
            self.trigger_deactivate()

    def _supervise(self) -> None:
        if not self._active:
            if self._autostart and self._ready():
                self._autostart = False  # once: a later deactivate is the operator's
                self.trigger_activate()
        elif self._gate.republish_due(now=time.monotonic()):
            self._publish_state()

    def _tick(self) -> None:
        if not self._active:
            return
        omega = self._zero
        if not self._gate.done:  # else the tick only tells the end, once
            omega, fresh = self._hold.current(now=time.monotonic())
            if fresh is not None:
                (self.get_logger().info('receiving commands') if fresh else self.get_logger().warn(
                    f'no command for {self._params.command_timeout:g} s (command_timeout): applying zero velocity'))
        self._act(self._gate.tick(), omega)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._restart()
        if self._active:
            self._publish_state()
        self.get_logger().info('reset: t = 0')
        response.success, response.message = True, 'simulator reset to t = 0'
        return response

    def _on_incompatible_qos(self, info: QoSRequestedIncompatibleQoSInfo) -> None:
        policy = getattr(info.last_policy_kind, 'name', info.last_policy_kind)
        self.get_logger().error(
            f'a publisher of {self._cmd_sub.topic_name} offers an incompatible QoS ({policy}; '
            f'{info.total_count} so far): its commands never arrive; publish them reliable',
            throttle_duration_sec=_THROTTLE_S)

    def _restart(self) -> None:
        """t = 0: a fresh plant, no command yet."""
        self._state = self._sim.reset()
        self._gate.restart()
        self._hold.restart()

    def _act(self, decision: Decision, omega: np.ndarray) -> None:
        if decision is Decision.STEP:
            self._state = self._sim.step(omega)
            self._publish_state()
        elif decision is Decision.DUPLICATE:
            self.get_logger().info('dropped a late duplicate of the first command (t = 0 was re-published)')
        elif decision is Decision.END:
            self.get_logger().info(f'duration reached at t = {self.sim_time:g} s: ignoring commands')

    def _ready(self) -> bool:
        """Lockstep start: the controller and the reference listen (and a recorder, if waited for)."""
        js, pose = self._pubs[1:3]
        listened = js.get_subscription_count() and pose.get_subscription_count() and self._cmd_sub.get_publisher_count()
        return bool(listened) and (not self._params.wait_for_recorder or self._recorder_ready and all(
            p.get_subscription_count() >= self.count_subscribers(p.topic_name) for p in self._pubs))

    def _publish_state(self) -> None:
        for pub, msg in zip(self._pubs, self._messages.state(self._gate.k, self._state)):
            pub.publish(msg)
        if self._tf_pub is not None:
            self._tf_pub.publish(self._messages.tf(self._gate.k, self._state))
        self._gate.published(now=time.monotonic())


def main(args: list[str] | None = None) -> int:
    """Run the simulator node until Ctrl-C."""
    return spin_node(SimNode, args, (ControlError, SimulatorError, ValueError))


if __name__ == '__main__':
    raise SystemExit(main())
