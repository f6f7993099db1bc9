"""A recorded run read from its bag alone and aligned step by step (:func:`load_run`, :class:`RunData`).

What is needed beyond the topics (the effective parameters, engine, wall time) travels in the bag's
custom metadata; a bag recorded elsewhere without it is still read, with defaults and a note for
what is missing. The metrics of report.json are :mod:`pjm_sim.analysis`'s.

Alignment: stamped topics are keyed by header stamp (a repeated stamp -- e.g. the simulator
re-publishing its initial state while the graph discovers itself -- keeps the last message).
Header-less arrays travel with a stamped companion from the same publisher callback and are
paired with it in order: /pjm/true_jacobian with /joint_states, /velocity_controller/commands and
/pjm/jacobian with /pjm/error. The time base is the controller's steps (/pjm/error).

Coverage: a run's steps are k = 0..N, stamped k Ts. A bag that does not start at the first step
(a recorder started late), misses steps, or whose topics do not cover the same steps is named
in ``notes`` (:func:`coverage`), and the metrics that need every step (settling times, RMS,
maxima, saturated share) -- or the last one (final values) -- are null, with the reason.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf
from pjm_control.errors import ParameterError
from pjm_control.interface import step_stamp_ns
from pjm_control.param_file import parse_ros_yaml
from pjm_sim.pose_data import PoseSeries, attach_pose
from pjm_sim.recording import META_RECOVERED_FROM, BagContents, TopicSeries, read_bag
from pjm_sim.run_config import META_INTERRUPTED, META_PARAMS, RunConfig

__all__ = ['REQUIRED', 'AnalysisError', 'Coverage', 'RunData', 'coverage', 'load_run']

FloatArray = NDArray[np.float64]
REQUIRED = (itf.ERROR, itf.COMMANDS, itf.JOINT_STATES, itf.EE_POSE, itf.REFERENCE)
"""The topics every analysed bag must hold."""


class AnalysisError(Exception):
    """The bag lacks what the analysis needs."""


@dataclass(frozen=True)
class Coverage:
    """Which of the run's steps the bag holds on every required topic.

    Attributes:
        whole: Every step from the run's first (t = 0) to the bag's last: run-wide metrics hold.
        final: The run's last step is in the bag: final values hold.
        notes: What is missing, one line each.
    """

    whole: bool = True
    final: bool = True
    notes: tuple[str, ...] = ()


@dataclass
class RunData:
    """A run as aligned arrays, one row per controller step k.

    Attributes:
        t: Step times, s. error, reference, reference_velocity, ee, gains, fren_input: (K, 3).
        q, dq: (K, n_s), every joint /joint_states carries (commanded and held), in
        ``state_joint_names`` order. omega: (K, n), J_hat: (K, 3, n), J_true: (K, 3, n) or None if
        not recorded: over the controlled joints, in ``joint_names`` order. config: Effective
        parameters (defaults if the bag carries none). metadata: The bag's custom metadata.
        notes: What was missing. state_joint_names: The names of /joint_states.
        excitation: (K, n), the excitation part of each command (/pjm/excitation; zero with
        excitation off), or None when the bag has none (recorded before issue 11, or left out).
        true_ee: (K, 3), the noise-free, undelayed end-effector position (/pjm/true_ee_pose, recorded
        when a measurement knob of the plant is on), or None.
        pose: A task-pose run's orientation series and 6-row Jacobians (:mod:`pjm_sim.pose_data`; J_hat and
        J_true then hold their position rows), or None.
        unexcited_ee: (K, 3), the true end-effector position of the run's unexcited twin
        (/pjm/unexcited_ee_pose, ``pjm_recorder.unexcited_twin``), or None.
    """

    t: FloatArray
    error: FloatArray
    reference: FloatArray
    reference_velocity: FloatArray
    ee: FloatArray
    gains: FloatArray
    fren_input: FloatArray
    q: FloatArray
    dq: FloatArray
    omega: FloatArray
    J_hat: FloatArray | None
    J_true: FloatArray | None
    joint_names: tuple[str, ...]
    config: RunConfig
    metadata: dict[str, str]
    has_params: bool
    notes: list[str] = field(default_factory=list)
    coverage: Coverage = Coverage()
    state_joint_names: tuple[str, ...] = ()
    excitation: FloatArray | None = None
    true_ee: FloatArray | None = None
    pose: PoseSeries | None = None
    unexcited_ee: FloatArray | None = None

    def task_errors(self) -> tuple[FloatArray, str]:
        """The task error chi - chi_d (K, 3) the report's task metrics use, and its source: against the
        true pose (/pjm/true_ee_pose) where the bag has it at every step, else the controller's
        /pjm/error (the measured pose)."""
        if self.true_ee is not None:
            return self.true_ee - self.reference, itf.TRUE_EE_POSE
        return self.error, itf.ERROR

    def controlled_q(self) -> FloatArray | None:
        """q over the controlled joints (``joint_names`` order), or None if /joint_states lacks one."""
        if set(self.joint_names) <= set(self.state_joint_names):
            return self.q[:, [self.state_joint_names.index(n) for n in self.joint_names]]
        return self.q if self.q.shape[1] == len(self.joint_names) else None


def _keyed(series: TopicSeries, name: str) -> dict[int, np.ndarray]:
    return dict(zip(series.stamps_ns.tolist(), series[name]))


def _paired(stamped: TopicSeries, plain: TopicSeries, name: str, *,
            from_end: list[str] | None = None) -> dict[int, np.ndarray] | None:
    """Pair in order; with ``from_end`` (a bag cut at its start, where the two streams began at
    different messages but end together) pair the last messages, noting it there."""
    m = min(len(plain), len(stamped))
    if m == 0 or (len(plain) != len(stamped) and from_end is None):
        return None
    if len(plain) != len(stamped) and from_end is not None:
        from_end.append(f'{plain.topic} ({len(plain)}) and {stamped.topic} ({len(stamped)}) of a bag cut at its '
                        f'start paired by their last {m} messages')
    return dict(zip(stamped.stamps_ns[len(stamped) - m:].tolist(), plain[name][len(plain) - m:]))


def _gaps(present: list[int], lo: int, hi: int) -> list[tuple[int, int]]:
    """The index ranges [a, b] of lo..hi missing from the sorted ``present``."""
    out: list[tuple[int, int]] = []
    expect = lo
    for k in present:
        if k > hi:
            break
        if k > expect:
            out.append((expect, k - 1))
        expect = max(expect, k + 1)
    if expect <= hi:
        out.append((expect, hi))
    return out


def coverage(topics: dict[str, list[int]], *, sample_time: float | None, last_step_ns: int | None = None,
             stop_ns: int | None = None) -> Coverage:
    """Check that every required topic holds every step of the run.

    Steps are k = 0..N stamped k Ts; on stamps that are not k Ts (e.g. a driver's wall clock) the
    topics are only compared with each other.

    Args:
        topics: Header stamps per required stamped topic.
        sample_time: Ts of the step grid (None: unknown, only the topics are compared).
        last_step_ns: Stamp of the run's last step if known (a complete run of known duration).
        stop_ns: An interrupted run's last step: later stamps are not the run's.
    """
    sets = {t: {s for s in v if stop_ns is None or s <= stop_ns} for t, v in topics.items()}
    union = sorted(set().union(*sets.values()))
    if not union:
        return Coverage(whole=False, final=False, notes=('no step in the bag',))
    ts = sample_time or 0.0
    grid = ts > 0.0 and all(step_stamp_ns(round(s / (ts * 1e9)), ts) == s for s in union)
    index: Callable[[int], int]
    stamp: Callable[[int], int]
    if grid:
        def index(s: int) -> int:
            return int(round(s / (ts * 1e9)))

        def stamp(k: int) -> int:
            return step_stamp_ns(k, ts)
        hi = index(max(union[-1], last_step_ns if last_step_ns is not None else 0))
    else:
        position = {s: k for k, s in enumerate(union)}
        index, stamp, hi = position.__getitem__, union.__getitem__, len(union) - 1
    present = {t: sorted(index(s) for s in v) for t, v in sets.items()}
    notes: list[str] = []
    common = set.intersection(*sets.values())
    first = index(min(common)) if common else hi + 1
    if grid and 0 < first <= hi:
        notes.append(f"the bag does not start at the run's first step (t = 0): every topic is present only "
                     f'from t = {stamp(first) / 1e9:g} s, {first} step(s) are missing')
    lo = first if grid and first <= hi else 0
    whole = lo == 0 and bool(common)
    final = bool(common)
    for t, ks in present.items():
        gaps = _gaps(ks, lo, hi)
        if gaps:
            count = sum(b - a + 1 for a, b in gaps)
            spans = [f'{stamp(a) / 1e9:g} s' if a == b else f'{stamp(a) / 1e9:g}-{stamp(b) / 1e9:g} s'
                     for a, b in gaps[:3]]
            more = f' and {len(gaps) - 3} more' if len(gaps) > 3 else ''
            notes.append(f"{t} lacks {count} of the run's {hi + 1} steps (t = {', '.join(spans)}{more})")
            whole = False
            final = final and gaps[-1][1] < hi
    if not whole:
        notes.append('settling times, RMS errors, max |omega|, the saturated share and the maxima of '
                     '||epsilon|| and ||I - P_k|| are null: the bag does not hold every step of the run')
    if not final:
        notes.append(f"final values are null: the run's last step (t = {stamp(hi) / 1e9:g} s) is not in "
                     f'every topic of the bag')
    return Coverage(whole=whole, final=final, notes=tuple(notes))


def _drop_trailing_watchdog_zeros(notes: list[str], cmd: TopicSeries, steps: int) -> TopicSeries:
    """The controller's stale-input watchdog publishes one zero command and no step outputs, e.g.
    after the plant stopped at the end of a run: such trailing zeros pair with no step."""
    if len(cmd) <= steps:
        return cmd
    extra = cmd['data'][steps:]
    if np.any(extra):
        return cmd
    notes.append(f'{len(extra)} zero command(s) after the last step (stale-input watchdog) not paired')
    return cmd.head(steps)


def _common_prefix(notes: list[str], required: tuple[TopicSeries, ...],
                   optional: TopicSeries | None) -> tuple[list[TopicSeries], TopicSeries | None]:
    """The series cut to their common length (``optional`` may be absent), with a note per cut."""
    n = min(len(x) for x in (*required, optional) if x is not None)
    cut = [_head(notes, x, n) for x in required]
    return cut, (_head(notes, optional, n) if optional is not None else None)


def _head(notes: list[str], series: TopicSeries, n: int) -> TopicSeries:
    if len(series) <= n:
        return series
    notes.append(f'{series.topic}: {len(series) - n} message(s) after the interruption dropped to pair it')
    return series.head(n)


def _config_from(meta: dict[str, str], notes: list[str]) -> tuple[RunConfig, bool]:
    text = meta.get(META_PARAMS)
    if not text:
        notes.append('the bag carries no pjm/params.yaml: default parameters assumed')
        return RunConfig(), False
    try:
        return RunConfig.from_sections(parse_ros_yaml(text, source='bag metadata')), True
    except ParameterError as exc:
        notes.append(f'pjm/params.yaml in the bag is not valid ({exc}): default parameters assumed')
        return RunConfig(), False


def load_run(bag: BagContents | str | Path, *, config: RunConfig | None = None) -> RunData:
    """Read and align a recorded run.

    Args:
        bag: The bag, or its contents (a core run's in-memory series).
        config: The run's parameters, where the caller holds the ones the run was made with (a sweep
            run without a bag): used as they are instead of parsing the metadata's pjm/params.yaml
            (their dump, which parses back to an equal RunConfig), which the metadata may then omit.

    Raises:
        AnalysisError: a required topic is missing or empty.
    """
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    for topic in REQUIRED:
        if topic not in contents or len(contents[topic]) == 0:
            raise AnalysisError(f'the bag has no {topic} messages: it is not a pjm run '
                                f'(record the interface topics, see README)')
    notes: list[str] = []
    config, has_params = (config, True) if config is not None else _config_from(dict(contents.custom_metadata), notes)
    interrupted = contents.custom_metadata.get(META_INTERRUPTED) == 'true'
    err_s, js = contents[itf.ERROR], contents[itf.JOINT_STATES]
    cmd_s = contents[itf.COMMANDS]
    jac_s = contents[itf.JACOBIAN] if itf.JACOBIAN in contents else None
    tj_s = contents[itf.TRUE_JACOBIAN] if itf.TRUE_JACOBIAN in contents else None
    if interrupted:  # a stopped run may end between a publisher's messages: keep the common prefix
        (err_s, cmd_s), jac_s = _common_prefix(notes, (err_s, cmd_s), jac_s)
        (js,), tj_s = _common_prefix(notes, (js,), tj_s)
    cmd_s = _drop_trailing_watchdog_zeros(notes, cmd_s, len(err_s))
    stamps = sorted(set(err_s.stamps_ns.tolist()))
    cut_start = stamps[0] > 0
    error = _keyed(err_s, 'xyz')
    omega = _paired(err_s, cmd_s, 'data', from_end=notes if cut_start else None)
    if omega is None:
        raise AnalysisError(
            f'/velocity_controller/commands ({len(cmd_s)}) and /pjm/error ({len(err_s)}) differ in '
            f'count, so commands cannot be paired with steps: the recording lost messages, or the '
            f'controller watchdog sent zero commands on stale input')
    J_hat = _paired(err_s, jac_s, 'data', from_end=notes if cut_start else None) if jac_s is not None else None
    J_true = _paired(js, tj_s, 'data', from_end=notes if cut_start else None) if tj_s is not None else None
    exc_s = contents[itf.EXCITATION] if itf.EXCITATION in contents and len(contents[itf.EXCITATION]) else None
    if interrupted and exc_s is not None:
        exc_s = _head(notes, exc_s, len(err_s))
    excitation = _paired(err_s, exc_s, 'data', from_end=notes if cut_start else None) if exc_s is not None else None
    if J_hat is None:
        notes.append('no /pjm/jacobian paired with /pjm/error: estimation figures and metrics are missing')
    if J_true is None:
        notes.append('no /pjm/true_jacobian paired with /joint_states: ||epsilon|| and ||I - P_k|| are '
                     'missing (Fig. 1)')
    q, dq = _keyed(js, 'position'), _keyed(js, 'velocity')
    ee = _keyed(contents[itf.EE_POSE], 'xyz')
    ref = _keyed(contents[itf.REFERENCE], 'xyz')
    ref_v = (_keyed(contents[itf.REFERENCE_VELOCITY], 'xyz')
             if itf.REFERENCE_VELOCITY in contents else {})
    gains = _keyed(contents[itf.GAINS], 'xyz') if itf.GAINS in contents else {}
    fren = _keyed(contents[itf.FREN_INPUT], 'xyz') if itf.FREN_INPUT in contents else {}
    ts = config.sim.sample_time if has_params else _median_step(stamps)
    last = None
    if has_params and not interrupted:
        last = step_stamp_ns(config.step_count(), config.sim.sample_time)
    cov = coverage({itf.ERROR: stamps, itf.JOINT_STATES: list(q), itf.EE_POSE: list(ee), itf.REFERENCE: list(ref)},
                   sample_time=ts, last_step_ns=last, stop_ns=stamps[-1] if interrupted else None)
    notes.extend(cov.notes)
    stamps = [s for s in stamps if s in q and s in ee and s in ref]
    if not stamps:
        raise AnalysisError('no step of the bag has /pjm/error, /joint_states, /ee_pose and /pjm/reference '
                            'with the same stamp: the topics do not come from one run')
    if META_RECOVERED_FROM in contents.custom_metadata and stamps:
        notes.append(f'recovered from the unclosed bag {contents.custom_metadata[META_RECOVERED_FROM]} (the run '
                     f'was killed or crashed; that file is untouched): the run ends at {stamps[-1] / 1e9:g} s '
                     f'of sim time')
    nan3 = np.full(3, np.nan)

    def stack(d: dict[int, np.ndarray], default: np.ndarray | None = None) -> FloatArray:
        return np.array([d.get(s, default) for s in stamps], dtype=np.float64)

    omega_k = stack(omega)
    true_ee = _true_ee(contents, stamps, notes)
    data = RunData(
        t=np.array(stamps, dtype=np.float64) / 1e9,
        error=stack(error), reference=stack(ref), reference_velocity=stack(ref_v, np.zeros(3)),
        ee=stack(ee), gains=stack(gains, nan3), fren_input=stack(fren, nan3),
        q=stack(q), dq=stack(dq), omega=omega_k,
        J_hat=stack(J_hat) if J_hat is not None else None,
        J_true=stack(J_true) if J_true is not None and all(s in J_true for s in stamps) else None,
        joint_names=_controlled_names(contents.joint_names, config, has_params, omega_k.shape[-1]),
        config=config, metadata=dict(contents.custom_metadata), has_params=has_params, notes=notes,
        coverage=cov, state_joint_names=contents.joint_names,
        excitation=stack(excitation) if excitation is not None and all(s in excitation for s in stamps) else None,
        true_ee=true_ee, unexcited_ee=_positions_at(contents, itf.UNEXCITED_EE_POSE, stamps))
    return attach_pose(data, contents, stamps)


def _positions_at(contents: BagContents, topic: str, stamps: list[int]) -> FloatArray | None:
    """A pose topic's positions at every step of ``stamps`` (K, 3), or None if it lacks one."""
    if topic not in contents:
        return None
    poses = _keyed(contents[topic], 'xyz')
    if not all(s in poses for s in stamps):
        return None
    return np.array([poses[s] for s in stamps], dtype=np.float64)


def _true_ee(contents: BagContents, stamps: list[int], notes: list[str]) -> FloatArray | None:
    """/pjm/true_ee_pose at every step of ``stamps`` (with a note saying the task errors use it), or None."""
    if itf.TRUE_EE_POSE not in contents:
        return None
    truth = _keyed(contents[itf.TRUE_EE_POSE], 'xyz')
    if not all(s in truth for s in stamps):
        notes.append(f'{itf.TRUE_EE_POSE} lacks steps: task errors are the controller\'s {itf.ERROR} '
                     f'(the measured pose)')
        return None
    notes.append(f'task errors (settling, RMS, final) are against the true pose {itf.TRUE_EE_POSE}; the '
                 f'controller saw the measured {itf.EE_POSE} (noise or delay on)')
    return np.array([truth[s] for s in stamps], dtype=np.float64)


def _controlled_names(state_names: tuple[str, ...], config: RunConfig, has_params: bool,
                      n: int) -> tuple[str, ...]:
    """The joints of the commands: the controller's joint_names (from the bag's parameters), else
    the /joint_states names when as many (every joint commanded), else omega_1..omega_n."""
    if has_params and len(config.controller.joint_names) == n:
        return tuple(config.controller.joint_names)
    if len(state_names) == n:
        return state_names
    return tuple(f'omega_{j + 1}' for j in range(n))


def _median_step(stamps: list[int]) -> float | None:
    """Ts of a bag without parameters: the median stamp difference, s (None below two steps)."""
    return float(np.median(np.diff(stamps))) / 1e9 if len(stamps) > 1 else None
