"""The bag messages of one core-engine step, packed from its row (:class:`StepMessages`).

Every interface topic as the nodes publish it, in the same order (the core engine's
/pjm/unexcited_ee_pose, :mod:`pjm_sim.engines.twin`, after the sim's state topics and truth), and the viewer topics
(:data:`~pjm_control.interface.VIEW_TOPICS`, from :mod:`pjm_sim.visualization`): at k = 0
/robot_description and /tf_static, at every state /tf, every ``marker_period`` /pjm/markers. The
bytes are those of :class:`~pjm_sim.recording.MessageFactory`'s messages through rosbags, packed
straight from the numbers by :mod:`pjm_sim.recording`'s checked serializers (no message objects per
step); the numbers come from the step's row (:class:`~pjm_sim.engines.steps.StepLayout`), the same
float64 values the loop computed. With task pose (doc/pose.md) the Jacobians are 6 x n, the
:data:`~pjm_control.interface.POSE_TOPICS` follow the interface topics (in that order) and /tf carries
the goal frame in a second message (:func:`~pjm_sim.visualization.goal_transform`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from pjm_control import interface as itf
from pjm_sim.engines.steps import FloatArray, StepLayout
from pjm_sim.recording import (
    ClockSerializer,
    JointStateSerializer,
    MarkerSerializer,
    MatrixSerializer,
    MessageFactory,
    PointStampedSerializer,
    PoseStampedSerializer,
    TfSerializer,
    Vector3StampedSerializer,
    VectorSerializer,
)
from pjm_sim.run_config import RunConfig
from pjm_sim.scenarios import Reference
from pjm_sim.visualization import MarkerTrail, RobotModel, goal_transform, marker_every

__all__ = ['StepMessages']

_Pack = Callable[[int, dict[str, FloatArray]], bytes]
_SIM_TOPICS = (itf.CLOCK, itf.JOINT_STATES, itf.EE_POSE, itf.TRUE_JACOBIAN)


def _step_messages(frame: str, ref_frame: str, names: Sequence[str]) -> list[tuple[str, _Pack]]:
    """(topic, CDR bytes of one state from its fields) of every interface topic, in publishing order."""
    clock, joint_state, pose = ClockSerializer(), JointStateSerializer(), PoseStampedSerializer()
    point, v3 = PointStampedSerializer(), Vector3StampedSerializer()
    vector, matrix = VectorSerializer(), MatrixSerializer()
    return [
        (itf.CLOCK, lambda stamp, f: clock(stamp)),
        (itf.JOINT_STATES, lambda stamp, f: joint_state(stamp, names, f['q'], f['dq'])),
        (itf.EE_POSE, lambda stamp, f: pose(stamp, frame, f['ee_position'], f['ee_orientation'])),
        (itf.TRUE_JACOBIAN, lambda stamp, f: matrix(f['true_jacobian'])),
        (itf.REFERENCE, lambda stamp, f: point(stamp, ref_frame, f['chi_d'])),
        (itf.REFERENCE_VELOCITY, lambda stamp, f: v3(stamp, ref_frame, f['nu_d'])),
        (itf.COMMANDS, lambda stamp, f: vector(f['omega'])),
        (itf.JACOBIAN, lambda stamp, f: matrix(f['J_hat'])),
        (itf.ERROR, lambda stamp, f: v3(stamp, frame, f['error'])),
        (itf.GAINS, lambda stamp, f: v3(stamp, frame, f['gains'])),
        (itf.FREN_INPUT, lambda stamp, f: v3(stamp, frame, f['fren_input'])),
        (itf.EXCITATION, lambda stamp, f: vector(f['excitation'])),
    ]


def _pose_messages(frame: str, ref_frame: str) -> list[tuple[str, _Pack]]:
    """(topic, CDR bytes) of the task-pose topics: the goal pose and the controller's orientation rows."""
    pose, v3 = PoseStampedSerializer(), Vector3StampedSerializer()
    return [
        (itf.REFERENCE_POSE, lambda stamp, f: pose(stamp, ref_frame, f['chi_d'], f['goal_orientation'])),
        (itf.ORIENTATION_ERROR, lambda stamp, f: v3(stamp, frame, f['orientation_error'])),
        (itf.ORIENTATION_GAINS, lambda stamp, f: v3(stamp, frame, f['orientation_gains'])),
        (itf.ORIENTATION_FREN_INPUT, lambda stamp, f: v3(stamp, frame, f['orientation_fren_input'])),
    ]


class StepMessages:
    """One step's ``(topic, CDR bytes)`` pairs, in the order the nodes publish them, on the recorded topics.

    Args:
        config: The run's parameters (frames, recorded topics, marker period, Ts).
        model: The robot's viewer model (/robot_description, /tf_static, /tf).
        layout: The rows' layout.
        joint_names: The names of /joint_states (every movable joint).
    """

    def __init__(self, config: RunConfig, model: RobotModel, layout: StepLayout, joint_names: Sequence[str]) -> None:
        self.factory = MessageFactory()
        self.frame = config.sim.frame_id
        self.ref_frame = config.scenario.frame_id
        self.topics = config.recorded_topics()
        self.model = model
        self.layout = layout
        self.names = tuple(joint_names)
        self.ts = config.sim.sample_time
        self.view = [t for t in (itf.ROBOT_DESCRIPTION, itf.TF_STATIC, itf.TF, itf.MARKERS) if t in self.topics]
        self.marker_every = marker_every(config.scenario.marker_period, config.sim.sample_time)
        self.trail: MarkerTrail | None = None
        packers = _step_messages(self.frame, self.ref_frame, self.names)
        if layout.pose:
            packers += _pose_messages(self.frame, self.ref_frame)
        self.messages = [m for m in packers if m[0] in self.topics]
        self.truth_pose = PoseStampedSerializer() if itf.TRUE_EE_POSE in self.topics else None
        self.twin_pose = PoseStampedSerializer() if layout.twin_pose else None
        self.tf_bytes = TfSerializer()
        self.marker_bytes = MarkerSerializer()

    def start(self, reference: Reference, n_steps: int) -> None:
        """Plan the markers of a run of ``n_steps`` steps along ``reference`` (chi_d(k Ts))."""
        if self.marker_every and itf.MARKERS in self.view:
            ts = self.ts
            self.trail = MarkerTrail(every=self.marker_every, n_steps=n_steps,
                                     reference=lambda k: reference(k * ts)[0])

    def __call__(self, stamp: int, row: FloatArray) -> list[tuple[str, bytes]]:
        """The messages of the state stamped ``stamp`` whose numbers are ``row``."""
        f = self.layout.views(row)
        messages = [(topic, pack(stamp, f)) for topic, pack in self.messages]
        if self.truth_pose is not None:  # after the sim's other state topics, as the sim node publishes it
            at = sum(1 for m in messages if m[0] in _SIM_TOPICS)
            messages.insert(at, (itf.TRUE_EE_POSE, self.truth_pose(stamp, self.frame, f['true_position'],
                                                                   f['true_orientation'])))
        if self.twin_pose is not None:  # after the truth (or the sim's other state topics)
            at = sum(1 for m in messages if m[0] in _SIM_TOPICS or m[0] == itf.TRUE_EE_POSE)
            messages.insert(at, (itf.UNEXCITED_EE_POSE, self.twin_pose(stamp, self.frame, f['twin_position'],
                                                                       f['twin_orientation'])))
        if self.view:
            self._view(messages, stamp, f)
        return messages

    def _view(self, messages: list[tuple[str, bytes]], stamp: int, f: dict[str, FloatArray]) -> None:
        """Add the viewer topics of one state (:mod:`pjm_sim.visualization`) to ``messages``."""
        factory, model = self.factory, self.model
        if stamp == 0 and itf.ROBOT_DESCRIPTION in self.view:
            messages.append((itf.ROBOT_DESCRIPTION, factory.description_bytes(model.description)))
        if stamp == 0 and itf.TF_STATIC in self.view:
            messages.append((itf.TF_STATIC, self.tf_bytes(stamp, model.static_transforms())))
        if itf.TF in self.view:
            messages.append((itf.TF, self.tf_bytes(stamp, model.transforms(dict(zip(self.names, f['q'].tolist()))))))
            if self.layout.pose:  # task pose: the goal frame, its own message (as the recorder derives it)
                goal = np.concatenate([f['chi_d'], f['goal_orientation']])
                messages.append((itf.TF, self.tf_bytes(stamp, [goal_transform(self.ref_frame, goal)])))
        k = round(stamp / (self.ts * 1e9))
        if self.trail is not None and self.trail.due(k):
            messages.append((itf.MARKERS, self.marker_bytes(stamp, self.ref_frame,
                                                            self.trail.update(k, f['ee_position']))))
