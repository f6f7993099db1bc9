"""The ROS-free engine of ``pjm run``: plant, reference and controller in one loop, recorded.

For N = :meth:`~pjm_sim.run_config.RunConfig.step_count` and k = 0..N (states 0..N, N plant steps)::

    state = sim.reset(); ref = make_reference(scenario, state.ee_position)
    chi_d, nu_d = ref(k Ts); out = controller.step(q_c(state.q), state.ee_position, chi_d, nu_d)
    record everything at stamp k Ts; if k < N: state = sim.step(out.omega)

The same trajectory as the node graph (:mod:`pjm_sim.engines.ros`), bit for bit, and the same viewer
topics (:data:`~pjm_control.interface.VIEW_TOPICS`, from :mod:`pjm_sim.visualization`): at k = 0
/robot_description and /tf_static, at every state /tf, every ``marker_period`` /pjm/markers.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from pjm_control import interface as itf
from pjm_control.controller import ControlOutput, PJMController
from pjm_sim.engines.common import RunResult, check_joint_names, check_sample_times
from pjm_sim.engines.twin import FloatArray, TwinInterrupted, unexcited_poses
from pjm_sim.plant import SimState, Simulator
from pjm_sim.recording import (
    BagWriter,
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
from pjm_sim.run_config import META_INTERRUPTED, META_STEPS, META_WALL, RunConfig
from pjm_sim.scenarios import Reference, make_reference
from pjm_sim.visualization import MarkerTrail, RobotModel, marker_every

__all__ = ['run_core']


def _twin(config: RunConfig, stop: threading.Event | None) -> tuple[tuple[FloatArray, FloatArray] | None,
                                                                     threading.Event | None]:
    """The unexcited twin's poses (:mod:`pjm_sim.engines.twin`); interrupted, None and a set stop
    event, so that the run records its first state only and ends as interrupted."""
    try:
        return unexcited_poses(config, stop=stop), stop
    except (TwinInterrupted, KeyboardInterrupt):
        stopped = threading.Event()
        stopped.set()
        return None, stopped


def run_core(config: RunConfig, bag_path: Path, *, metadata: dict[str, str] | None = None,
             progress: Callable[[float], None] | None = None,
             stop: threading.Event | None = None) -> RunResult:
    """Run the scenario without ROS and record it to ``bag_path``.

    ``stop`` (or a KeyboardInterrupt) ends the loop between steps; the bag is closed either way.
    """
    check_sample_times(config)
    ts = config.sim.sample_time
    n_steps = config.step_count()
    controller = PJMController(config.controller)
    interrupted = False
    k = 0
    t0 = time.perf_counter()
    with Simulator(config.sim) as sim:
        check_joint_names(config, sim.command_joints)  # before the bag exists: a refusal leaves nothing behind
        record = _Recording(config, RobotModel.from_urdf(sim.urdf_path, frame_id=config.sim.frame_id))
        if record.twin_pose is not None:
            record.twin, stop = _twin(config, stop)
        q_c = sim.commanded  # the controller's joints, as its node maps /joint_states by name
        state = sim.reset()
        reference = make_reference(config.scenario, state.ee_position, sample_time=ts)
        record.start(reference, n_steps)
        with BagWriter(bag_path, topics=record.topics, storage=config.recorder.storage,
                       custom_metadata=metadata) as bag:
            try:
                for k in range(n_steps + 1):
                    chi_d, nu_d = reference(k * ts)
                    out = controller.step(q_c(state.q), state.ee_position, chi_d, nu_d)
                    record(bag, itf.step_stamp_ns(k, ts), sim.joint_names, state, chi_d, nu_d, out,
                           truth=sim.true_state)
                    if stop is not None and stop.is_set():
                        interrupted = True
                        break
                    if k < n_steps:
                        state = sim.step(out.omega)
                    if progress is not None and k % 50 == 0:
                        progress(k / max(n_steps, 1))
            except KeyboardInterrupt:
                interrupted = True
            wall = time.perf_counter() - t0
            bag.set_custom_metadata(META_WALL, repr(wall))
            bag.set_custom_metadata(META_STEPS, str(k))
            bag.set_custom_metadata(META_INTERRUPTED, 'true' if interrupted else 'false')
    if progress is not None:
        progress(1.0)
    return RunResult(k, k * ts, wall, interrupted)


_StepMessage = Callable[[int, Sequence[str], SimState, object, object, ControlOutput], bytes]


def _step_messages(frame: str, ref_frame: str) -> list[tuple[str, _StepMessage]]:
    """(topic, CDR bytes of one state) of every interface topic, in publishing order; a topic that is
    not recorded is never computed (the true Jacobian only when /pjm/true_jacobian is)."""
    clock, joint_state, pose = ClockSerializer(), JointStateSerializer(), PoseStampedSerializer()
    point, v3 = PointStampedSerializer(), Vector3StampedSerializer()
    vector, matrix = VectorSerializer(), MatrixSerializer()
    return [
        (itf.CLOCK, lambda stamp, names, state, chi_d, nu_d, out: clock(stamp)),
        (itf.JOINT_STATES, lambda stamp, names, state, chi_d, nu_d, out: joint_state(stamp, names, state.q, state.dq)),
        (itf.EE_POSE, lambda stamp, names, state, chi_d, nu_d, out: pose(stamp, frame, state.ee_position,
                                                                          state.ee_orientation)),
        (itf.TRUE_JACOBIAN, lambda stamp, names, state, chi_d, nu_d, out: matrix(state.jacobian)),
        (itf.REFERENCE, lambda stamp, names, state, chi_d, nu_d, out: point(stamp, ref_frame, chi_d)),
        (itf.REFERENCE_VELOCITY, lambda stamp, names, state, chi_d, nu_d, out: v3(stamp, ref_frame, nu_d)),
        (itf.COMMANDS, lambda stamp, names, state, chi_d, nu_d, out: vector(out.omega)),
        (itf.JACOBIAN, lambda stamp, names, state, chi_d, nu_d, out: matrix(out.J_hat)),
        (itf.ERROR, lambda stamp, names, state, chi_d, nu_d, out: v3(stamp, frame, out.error)),
        (itf.GAINS, lambda stamp, names, state, chi_d, nu_d, out: v3(stamp, frame, out.gains)),
        (itf.FREN_INPUT, lambda stamp, names, state, chi_d, nu_d, out: v3(stamp, frame, out.fren_input)),
        (itf.EXCITATION, lambda stamp, names, state, chi_d, nu_d, out: vector(out.excitation)),
    ]


_SIM_TOPICS = (itf.CLOCK, itf.JOINT_STATES, itf.EE_POSE, itf.TRUE_JACOBIAN, itf.TRUE_EE_POSE)


class _Recording:
    """Writes one step's interface messages, as the nodes publish them, on the recorder's topics.

    The bytes are those of :class:`MessageFactory`'s messages through rosbags, packed straight from
    the numbers by :mod:`pjm_sim.recording`'s checked serializers (no message objects per step).
    """

    def __init__(self, config: RunConfig, model: RobotModel) -> None:
        self.factory = MessageFactory()
        self.frame = config.sim.frame_id
        self.ref_frame = config.scenario.frame_id
        self.topics = config.recorded_topics()
        self.model = model
        self.ts = config.sim.sample_time
        self.view = [t for t in (itf.ROBOT_DESCRIPTION, itf.TF_STATIC, itf.TF, itf.MARKERS) if t in self.topics]
        self.marker_every = marker_every(config.scenario.marker_period, config.sim.sample_time)
        self.trail: MarkerTrail | None = None
        self.messages = [m for m in _step_messages(self.frame, self.ref_frame) if m[0] in self.topics]
        self.truth_pose = PoseStampedSerializer() if itf.TRUE_EE_POSE in self.topics else None
        self.twin_pose = (PoseStampedSerializer() if config.recorder.unexcited_twin
                          and itf.UNEXCITED_EE_POSE in self.topics else None)
        self.twin: tuple[FloatArray, FloatArray] | None = None
        self.tf_bytes = TfSerializer()
        self.marker_bytes = MarkerSerializer()

    def start(self, reference: Reference, n_steps: int) -> None:
        """Plan the markers of a run of ``n_steps`` steps along ``reference`` (chi_d(k Ts))."""
        if self.marker_every and itf.MARKERS in self.view:
            ts = self.ts
            self.trail = MarkerTrail(every=self.marker_every, n_steps=n_steps,
                                     reference=lambda k: reference(k * ts)[0])

    def __call__(self, bag: BagWriter, stamp: int, names: Sequence[str], state: SimState,
                 chi_d: object, nu_d: object, out: ControlOutput, truth: SimState) -> None:
        messages = [(topic, pack(stamp, names, state, chi_d, nu_d, out)) for topic, pack in self.messages]
        if self.truth_pose is not None:  # after the sim's other state topics, as the sim node publishes it
            sim_topics = (itf.CLOCK, itf.JOINT_STATES, itf.EE_POSE, itf.TRUE_JACOBIAN)
            at = sum(1 for m in messages if m[0] in sim_topics)
            messages.insert(at, (itf.TRUE_EE_POSE, self.truth_pose(stamp, self.frame, truth.ee_position,
                                                                   truth.ee_orientation)))
        if self.twin is not None and self.twin_pose is not None:
            self._add_twin(messages, stamp, self.twin_pose, self.twin)
        if self.view:
            self._view(messages, stamp, names, state)
        bag.write_step(stamp, messages)

    def _add_twin(self, messages: list[tuple[str, bytes]], stamp: int, pack: PoseStampedSerializer,
                  twin: tuple[FloatArray, FloatArray]) -> None:
        """/pjm/unexcited_ee_pose of this state, after the truth (or the sim's state topics)."""
        k = round(stamp / (self.ts * 1e9))
        at = 1 + max((i for i, m in enumerate(messages) if m[0] in _SIM_TOPICS), default=-1)
        messages.insert(at, (itf.UNEXCITED_EE_POSE, pack(stamp, self.frame, twin[0][k], twin[1][k])))

    def _view(self, messages: list[tuple[str, bytes]], stamp: int, names: Sequence[str], state: SimState) -> None:
        """Add the viewer topics of one state (:mod:`pjm_sim.visualization`) to ``messages``."""
        f, model = self.factory, self.model
        if stamp == 0 and itf.ROBOT_DESCRIPTION in self.view:
            messages.append((itf.ROBOT_DESCRIPTION, f.description_bytes(model.description)))
        if stamp == 0 and itf.TF_STATIC in self.view:
            messages.append((itf.TF_STATIC, self.tf_bytes(stamp, model.static_transforms())))
        if itf.TF in self.view:
            messages.append((itf.TF, self.tf_bytes(stamp, model.transforms(dict(zip(names, state.q.tolist()))))))
        k = round(stamp / (self.ts * 1e9))
        if self.trail is not None and self.trail.due(k):
            messages.append((itf.MARKERS, self.marker_bytes(stamp, self.ref_frame,
                                                            self.trail.update(k, state.ee_position))))
