"""Offline analysis of a recorded run: from the bag alone to report.json.

The bag is the single source: `pjm run` and `pjm report` both call :func:`analyse`, so the report
a run writes and the one recomputed later are equal. Reading and aligning the bag (and which of
the run's steps it covers) is :mod:`pjm_sim.run_data`'s job, whose names this module re-exports;
here are the metrics of report.json computed from that :class:`~pjm_sim.run_data.RunData`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pjm_sim.estimation_metrics import estimator_metrics
from pjm_sim.excitation_cost import excitation_cost_metrics
from pjm_sim.pose_metrics import ORIENTATION_TOLERANCE_RAD, pose_metrics
from pjm_sim.recording import META_RECOVERED_FROM
from pjm_sim.run_config import META_ENGINE, META_INIT, META_INTERRUPTED, META_WALL
from pjm_sim.run_data import REQUIRED, AnalysisError, Coverage, RunData, coverage, load_run

__all__ = ['EPSILON_LIMIT', 'EPSILON_THRESHOLD', 'NEVER', 'REQUIRED', 'AnalysisError', 'Coverage', 'RunData',
           'analyse', 'coverage', 'estimation_metrics', 'estimation_series', 'excitation_metrics', 'load_run',
           'metrics', 'peak_joint_velocity', 'prediction_residual', 'reference_step_times', 'rms_window']

FloatArray = NDArray[np.float64]
NEVER = 'never settled'
"""How every text renders an axis whose settling time is null in report.json."""
EPSILON_LIMIT = 0.143
"""lim ||epsilon(k)|| of the paper's eq. (41), the level marked in Fig. 1."""
EPSILON_THRESHOLD = 0.16
"""The ||epsilon|| the paper says its initialization guarantees (text after eq. 10, Fig. 1)."""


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
    # p_deviation(J*, damped_pinv(J_hat, xi)) of every step at once: numpy's stacked matmul, solve and
    # SVD run the same BLAS/LAPACK call per matrix, so every value has the bits of the per-step loop.
    J_hat = data.J_hat
    A = J_hat @ np.swapaxes(J_hat, -1, -2)
    diag = np.arange(A.shape[-1])
    A[:, diag, diag] += data.config.controller.xi
    P = data.J_true @ np.swapaxes(np.linalg.solve(A, J_hat), -1, -2)
    dev = np.linalg.norm(np.eye(P.shape[-1]) - P, 2, axis=(1, 2))
    return eps, dev


def prediction_residual(data: RunData) -> FloatArray | None:
    """||nu(k) - J_hat(k-1) omega(k)|| for k = 1..K-1 (m/s), as the PJM update sees it (eq. 4).

    omega(k) = (q(k) - q(k-1)) / dt from /joint_states and nu(k) = (chi(k) - chi(k-1)) / dt from
    /ee_pose (the measured omega of ``omega_source: measured``), J_hat(k-1) from /pjm/jacobian.
    """
    q = data.controlled_q()
    if data.J_hat is None or q is None or data.t.size < 2:
        return None
    dt = np.diff(data.t)[:, None]
    omega = np.diff(q, axis=0) / dt
    nu = np.diff(data.ee, axis=0) / dt
    predicted = np.einsum('kij,kj->ki', data.J_hat[:-1], omega)
    return np.asarray(np.linalg.norm(nu - predicted, axis=1), dtype=np.float64)


def estimation_metrics(data: RunData, est: tuple[FloatArray, FloatArray] | None) -> dict[str, Any]:
    """The model-quality keys of report.json (issue 11): min ||epsilon||, when it first falls
    below the paper's 0.16, per-column ||J*[:, j] - J_hat[:, j]|| at the end, the prediction
    residual RMS. Null where the bag cannot tell (:class:`Coverage`)."""
    whole, final = data.coverage.whole, data.coverage.final
    out: dict[str, Any] = {'estimation_error_min': None, 'estimation_error_first_below_0_16_s': None,
                           'estimation_error_columns_final': None, 'prediction_residual_rms_m_s': None}
    if est is not None and whole:
        below = np.flatnonzero(est[0] < EPSILON_THRESHOLD)
        out['estimation_error_min'] = float(est[0].min())
        out['estimation_error_first_below_0_16_s'] = float(data.t[below[0]]) if below.size else None
    if est is not None and final and data.J_true is not None and data.J_hat is not None:
        cols = np.linalg.norm(data.J_true[-1] - data.J_hat[-1], axis=0)
        out['estimation_error_columns_final'] = {n: float(v) for n, v in zip(data.joint_names, cols)}
    residual = prediction_residual(data)
    if residual is not None and residual.size and whole:
        out['prediction_residual_rms_m_s'] = float(np.sqrt(np.mean(residual ** 2)))
    return out


def excitation_metrics(data: RunData) -> dict[str, Any]:
    """When the excitation acted (first and last step with a non-zero part, s) and the RMS error per
    axis over those steps (m): what exciting costs the task. Null when it never acted."""
    out: dict[str, Any] = {'excitation_window_s': None, 'rms_error_while_exciting_m': _axes([None] * 3)}
    if data.excitation is None or not data.coverage.whole:
        return out
    active = np.flatnonzero(np.any(data.excitation != 0.0, axis=1))
    if active.size == 0:
        return out
    lo, hi = int(active[0]), int(active[-1])
    rms = np.sqrt(np.mean(data.task_errors()[0][lo:hi + 1] ** 2, axis=0))
    out['excitation_window_s'] = [float(data.t[lo]), float(data.t[hi])]
    out['rms_error_while_exciting_m'] = _axes([float(v) for v in rms])
    return out


def rms_window(t: FloatArray, t_step: float) -> tuple[float, float]:
    """The window of ``rms_error_m``: the second half of the time after the last reference step
    (the second half of the run when the reference never jumps), in s."""
    start = max(float(t_step), float(t[0]))
    return 0.5 * (start + float(t[-1])), float(t[-1])


def metrics(data: RunData, *, tolerance: float = 0.01,
            orientation_tolerance: float = ORIENTATION_TOLERANCE_RAD) -> dict[str, Any]:
    """The report.json dictionary (SI units; see README for each key); ``orientation_tolerance`` (rad) is the
    settling band of a task-pose run's orientation (doc/pose.md)."""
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
    error, error_source = data.task_errors()
    settle = [_settling(t, error[:, i], t_step, tolerance) for i in range(3)]
    window = t >= rms_window(t, t_step)[0]
    rms = np.sqrt(np.mean(error[window] ** 2, axis=0))
    sat = cfg.controller.omega_sat
    est = estimation_series(data)
    wall = _float_or_none(data.metadata.get(META_WALL))
    duration = float(t[-1] - t[0])
    whole, final = data.coverage.whole, data.coverage.final

    def run_wide(value: Any) -> Any:
        return value if whole else None

    def last(value: Any) -> Any:
        return value if final else None

    out: dict[str, Any] = {
        'scenario': scenario,
        'engine': data.metadata.get(META_ENGINE, 'unknown'),
        'init': data.metadata.get(META_INIT, cfg.controller.init_method if data.has_params else 'unknown'),
        'sample_time_s': ts,
        'duration_s': duration,
        'settling_tolerance_m': tolerance,
        'settling_time_s': _axes([run_wide(v) for v in settle]),
        'final_abs_error_m': _axes([last(float(v)) for v in np.abs(error[-1])]),
        'task_error_source': error_source,
        'rms_error_m': _axes([run_wide(float(v)) for v in rms]),
        'max_abs_joint_velocity': {n: run_wide(float(v))
                                   for n, v in zip(data.joint_names, np.abs(data.omega).max(axis=0))},
        'saturated_fraction': run_wide(float(np.mean(np.any(np.abs(data.omega) >= sat * (1 - 1e-9), axis=1)))),
        'estimation_error_final': last(float(est[0][-1])) if est else None,
        'estimation_error_max': run_wide(float(est[0].max())) if est else None,
        'p_deviation_max': run_wide(float(est[1].max())) if est else None,
        **estimation_metrics(data, est),
        **excitation_metrics(data),
        **excitation_cost_metrics(data),
        **estimator_metrics(data, est[0] if est else None),
        **pose_metrics(data, t_step=t_step, window=window, whole=whole, final=final,
                       tolerance=orientation_tolerance),
        'wall_time_s': wall,
        'real_time_factor': duration / wall if wall else None,
        'reference_step_time_s': t_step,
        'settling_time_after_step_s': _axes([None if s is None or not whole else round(s - t_step, 9)
                                             for s in settle]),
        'steps': int(t.size),
        'interrupted': data.metadata.get(META_INTERRUPTED, 'false') == 'true',
        'recovered': META_RECOVERED_FROM in data.metadata,
        'recovered_until_s': float(t[-1]) if META_RECOVERED_FROM in data.metadata else None,
        'notes': list(data.notes),
    }
    return out


def peak_joint_velocity(report: Mapping[str, Any]) -> float | None:
    """max over joints of ``max_abs_joint_velocity`` (None when the bag cannot tell)."""
    values = [v for v in report['max_abs_joint_velocity'].values() if v is not None]
    return max(values) if values else None


def _float_or_none(text: str | None) -> float | None:
    try:
        v = float(text) if text is not None else None
    except ValueError:
        return None
    return v if v is not None and math.isfinite(v) else None


def analyse(bag: str | Path, *, tolerance: float = 0.01,
            orientation_tolerance: float = ORIENTATION_TOLERANCE_RAD) -> tuple[RunData, dict[str, Any]]:
    """Load a bag and compute its report dictionary."""
    data = load_run(bag)
    return data, metrics(data, tolerance=tolerance, orientation_tolerance=orientation_tolerance)
