"""What the ``pjm_sim`` node publishes, as CDR bytes (ROS-free): its state topics, /tf and the latched ones.

The bytes are those the ROS-free engine records (:mod:`pjm_sim.recording`'s packers and
:class:`~pjm_sim.recording.MessageFactory`), so a bag recorded from the node's topics matches the core
engine's. State k is stamped :func:`pjm_control.interface.step_stamp_ns`; the state topics go out in
the order of :data:`STATE_TOPICS` (then /pjm/true_ee_pose for a measuring plant,
:attr:`~pjm_sim.run_config.SimParams.measures`). The node (:mod:`pjm_sim.nodes.sim`) only publishes them.
"""

from __future__ import annotations

from pjm_control import interface as itf
from pjm_sim import recording as rec
from pjm_sim.plant import SimState, Simulator
from pjm_sim.run_config import SimParams
from pjm_sim.visualization import RobotModel

__all__ = ['STATE_TOPICS', 'SimMessages', 'start_line']

STATE_TOPICS = (itf.CLOCK, itf.JOINT_STATES, itf.EE_POSE, itf.TRUE_JACOBIAN)
"""The state topics every plant publishes, in publishing order (a measuring plant adds /pjm/true_ee_pose)."""


class SimMessages:
    """The bytes of one simulator's messages.

    Args:
        sim: The plant (joint names, the truth of a measuring plant, the pose Jacobian).
        params: The node's parameters (``frame_id``, ``sample_time``, ``task``, the measurement knobs).
        model: The robot's viewer model (/robot_description, /tf_static, /tf).
    """

    def __init__(self, *, sim: Simulator, params: SimParams, model: RobotModel) -> None:
        self._sim, self._params, self._model = sim, params, model
        self._names = list(sim.joint_names)
        self.topics = STATE_TOPICS + ((itf.TRUE_EE_POSE,) if params.measures else ())
        """The topics of :meth:`state`, in its order."""
        self._clock, self._joints = rec.ClockSerializer(), rec.JointStateSerializer()
        self._pose, self._matrix, self._tf = rec.PoseStampedSerializer(), rec.MatrixSerializer(), rec.TfSerializer()

    def description(self) -> bytes:
        """/robot_description (published once, latched)."""
        return rec.MessageFactory.description_bytes(self._model.description)

    def static_tf(self) -> bytes:
        """/tf_static (published once, latched)."""
        return self._tf(0, self._model.static_transforms())

    def state(self, k: int, s: SimState) -> list[bytes]:
        """State ``k`` (the plant's ``s``) on :attr:`topics`."""
        p = self._params
        t, frame = itf.step_stamp_ns(k, p.sample_time), p.frame_id
        # /pjm/true_jacobian: 3 x n, or with task pose the 6 x n position-over-angular rows at the true q,
        # as the core engine records it (doc/pose.md)
        jacobian = self._sim.pose_jacobian(self._sim.true_state.q) if p.task == 'pose' else s.jacobian
        data = [self._clock(t), self._joints(t, self._names, s.q, s.dq),
                self._pose(t, frame, s.ee_position, s.ee_orientation), self._matrix(jacobian)]
        if p.measures:
            truth = self._sim.true_state
            data.append(self._pose(t, frame, truth.ee_position, truth.ee_orientation))
        return data

    def tf(self, k: int, s: SimState) -> bytes:
        """/tf of state ``k``: every link frame at the plant's q."""
        q = dict(zip(self._names, s.q.tolist()))
        return self._tf(itf.step_stamp_ns(k, self._params.sample_time), self._model.transforms(q))


def start_line(*, sim: Simulator, params: SimParams, live_tf: bool) -> str:
    """The node's start-up log line: the commanded (and held) joints, Ts, the mode, the duration (when > 0),
    and a note when /tf cannot go out (``live_tf`` false: no ``tf2_msgs``)."""
    commanded = list(sim.command_joints)
    held = [n for n in sim.joint_names if n not in commanded]
    return (f'{len(commanded)} commanded joints {commanded}' + (f', held {held}' if held else '')
            + f', Ts = {params.sample_time:g} s, {params.mode}'
            + (f', duration {params.duration:g} s' if params.duration > 0.0 else '')
            + ('' if live_tf else '; tf2_msgs is not importable: no live /tf'))
