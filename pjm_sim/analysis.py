"""Offline analysis of a recorded run: from the bag alone to report.json.

The bag is the single source: `pjm run` and `pjm report` both call :func:`analyse`, so the report
a run writes and the one recomputed later are equal. What is needed beyond the topics (the
effective parameters, engine, wall time) travels in the bag's custom metadata; a bag recorded
elsewhere without it is still analysed, with defaults and a note for what is missing.

Alignment: stamped topics are keyed by header stamp (a repeated stamp -- e.g. the simulator
re-publishing its initial state while the graph discovers itself -- keeps the last message).
Header-less arrays travel with a stamped companion from the same publisher callback and are
paired with it in order: /pjm/true_jacobian with /joint_states, /velocity_controller/commands and
/pjm/jacobian with /pjm/error. The time base is the controller's steps (/pjm/error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf
from pjm_control.errors import ParameterError
from pjm_control.estimator import p_deviation
from pjm_control.law import damped_pinv
from pjm_control.param_spec import parse_ros_yaml
from pjm_sim.recording import BagContents, TopicSeries, read_bag
from pjm_sim.run_config import META_ENGINE, META_INIT, META_INTERRUPTED, META_PARAMS, META_WALL, RunConfig

__all__ = ['AnalysisError', 'RunData', 'analyse', 'load_run', 'metrics']

FloatArray = NDArray[np.float64]
REQUIRED = (itf.ERROR, itf.COMMANDS, itf.JOINT_STATES, itf.EE_POSE, itf.REFERENCE)


class AnalysisError(Exception):
    """The bag lacks what the analysis needs."""


@dataclass
class RunData:
    """A run as aligned arrays, one row per controller step k.

    Attributes:
        t: Step times, s. error, reference, reference_velocity, ee, gains, fren_input: (K, 3).
        q, dq, omega: (K, n). J_hat: (K, 3, n). J_true: (K, 3, n) or None if not recorded.
        joint_names: Joint order of q and omega. config: Effective parameters (defaults if
        the bag carries none). metadata: The bag's custom metadata. notes: What was missing.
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


def _keyed(series: TopicSeries, name: str) -> dict[int, np.ndarray]:
    return dict(zip(series.stamps_ns.tolist(), series[name]))


def _paired(stamped: TopicSeries, plain: TopicSeries, name: str) -> dict[int, np.ndarray] | None:
    if len(plain) != len(stamped) or len(plain) == 0:
        return None
    return dict(zip(stamped.stamps_ns.tolist(), plain[name]))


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


def load_run(bag: BagContents | str | Path) -> RunData:
    """Read and align a recorded run.

    Raises:
        AnalysisError: a required topic is missing or empty.
    """
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    for topic in REQUIRED:
        if topic not in contents or len(contents[topic]) == 0:
            raise AnalysisError(f'the bag has no {topic} messages: it is not a pjm run '
                                f'(record the interface topics, see README)')
    notes: list[str] = []
    config, has_params = _config_from(dict(contents.custom_metadata), notes)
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
    error = _keyed(err_s, 'xyz')
    omega = _paired(err_s, cmd_s, 'data')
    if omega is None:
        raise AnalysisError(
            f'/velocity_controller/commands ({len(cmd_s)}) and /pjm/error ({len(err_s)}) differ in '
            f'count, so commands cannot be paired with steps: the recording lost messages, or the '
            f'controller watchdog sent zero commands on stale input')
    J_hat = _paired(err_s, jac_s, 'data') if jac_s is not None else None
    J_true = _paired(js, tj_s, 'data') if tj_s is not None else None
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
    stamps = [s for s in stamps if s in q and s in ee and s in ref]
    nan3 = np.full(3, np.nan)

    def stack(d: dict[int, np.ndarray], default: np.ndarray | None = None) -> FloatArray:
        return np.array([d.get(s, default) for s in stamps], dtype=np.float64)

    return RunData(
        t=np.array(stamps, dtype=np.float64) / 1e9,
        error=stack(error), reference=stack(ref), reference_velocity=stack(ref_v, np.zeros(3)),
        ee=stack(ee), gains=stack(gains, nan3), fren_input=stack(fren, nan3),
        q=stack(q), dq=stack(dq), omega=stack(omega),
        J_hat=stack(J_hat) if J_hat is not None else None,
        J_true=stack(J_true) if J_true is not None and all(s in J_true for s in stamps) else None,
        joint_names=contents.joint_names, config=config, metadata=dict(contents.custom_metadata),
        has_params=has_params, notes=notes)


def reference_step_times(data: RunData) -> list[float]:
    """Times at which chi_d jumps (moves much more than nu_d accounts for); always starts with t[0]."""
    t = data.t
    if t.size < 2:
        return [float(t[0])]
    moved = np.linalg.norm(np.diff(data.reference, axis=0), axis=1)
    expected = np.linalg.norm(data.reference_velocity[1:], axis=1) * np.diff(t)
    jumps = np.flatnonzero(moved > 10.0 * expected + 1e-6) + 1
    return [float(t[0])] + [float(t[i]) for i in jumps]


def _settling(t: FloatArray, e: FloatArray, t_step: float, tol: float) -> float | None:
    idx = np.flatnonzero(t >= t_step - 1e-12)
    if idx.size == 0:
        return None
    bad = idx[np.abs(e[idx]) > tol]
    if bad.size == 0:
        return float(t[idx[0]])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


def _axes(values: list[float | None]) -> dict[str, float | None]:
    return dict(zip('xyz', values))


def estimation_series(data: RunData) -> tuple[FloatArray, FloatArray] | None:
    """||J* - J_hat||_F and ||I - J* J_hat_dagger||_2 per step, or None if not recorded."""
    if data.J_hat is None or data.J_true is None:
        return None
    eps = np.linalg.norm(data.J_true - data.J_hat, axis=(1, 2))
    xi = data.config.controller.xi
    dev = np.array([p_deviation(Jt, damped_pinv(Jh, xi)) for Jt, Jh in zip(data.J_true, data.J_hat)])
    return eps, dev


def metrics(data: RunData, *, tolerance: float = 0.01) -> dict[str, Any]:
    """The report.json dictionary (SI units; see README for each key)."""
    cfg = data.config
    t = data.t
    ts = cfg.sim.sample_time if data.has_params else float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if data.has_params:
        scenario = cfg.scenario.scenario
        t_step = cfg.scenario.disturbance_time if scenario == 'disturbance' else 0.0
        t_step = t_step if t_step <= t[-1] else 0.0
    else:  # a bag from elsewhere: find the reference steps in the data itself
        scenario = 'unknown'
        t_step = reference_step_times(data)[-1]
    settle = [_settling(t, data.error[:, i], t_step, tolerance) for i in range(3)]
    half = t >= 0.5 * (t[0] + t[-1])
    rms = np.sqrt(np.mean(data.error[half] ** 2, axis=0))
    sat = cfg.controller.omega_sat
    est = estimation_series(data)
    wall = _float_or_none(data.metadata.get(META_WALL))
    duration = float(t[-1] - t[0])
    out: dict[str, Any] = {
        'scenario': scenario,
        'engine': data.metadata.get(META_ENGINE, 'unknown'),
        'init': data.metadata.get(META_INIT, cfg.controller.init_method if data.has_params else 'unknown'),
        'sample_time_s': ts,
        'duration_s': duration,
        'settling_tolerance_m': tolerance,
        'settling_time_s': _axes(settle),
        'final_abs_error_m': _axes([float(v) for v in np.abs(data.error[-1])]),
        'rms_error_m': _axes([float(v) for v in rms]),
        'max_abs_joint_velocity': {n: float(v) for n, v in zip(data.joint_names, np.abs(data.omega).max(axis=0))},
        'saturated_fraction': float(np.mean(np.any(np.abs(data.omega) >= sat * (1 - 1e-9), axis=1))),
        'estimation_error_final': float(est[0][-1]) if est else None,
        'estimation_error_max': float(est[0].max()) if est else None,
        'p_deviation_max': float(est[1].max()) if est else None,
        'wall_time_s': wall,
        'real_time_factor': duration / wall if wall else None,
        'reference_step_time_s': t_step,
        'settling_time_after_step_s': _axes([None if s is None else round(s - t_step, 9) for s in settle]),
        'steps': int(t.size),
        'interrupted': data.metadata.get(META_INTERRUPTED, 'false') == 'true',
        'notes': list(data.notes),
    }
    return out


def _float_or_none(text: str | None) -> float | None:
    try:
        v = float(text) if text is not None else None
    except ValueError:
        return None
    return v if v is not None and math.isfinite(v) else None


def analyse(bag: str | Path, *, tolerance: float = 0.01) -> tuple[RunData, dict[str, Any]]:
    """Load a bag and compute its report dictionary."""
    data = load_run(bag)
    return data, metrics(data, tolerance=tolerance)
