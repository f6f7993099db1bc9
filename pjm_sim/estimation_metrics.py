"""What report.json says about the estimator (issue 21): which one ran, the relative error
||J* - J_hat||_F / ||J*||_F, when ||epsilon||_F falls below eq. (41)'s 0.143, how much excitation
the run had, and how well J_hat predicts motions it was not trained on.

Every key is computed from the bag alone (:class:`~pjm_sim.analysis.RunData`) and is ``null``
where the bag cannot tell (its coverage, or a topic it lacks). The definitions (doc/estimators.md):

* ``relative_estimation_error_final`` / ``_at_s``: ||epsilon||_F / ||J*||_F at the last step and
  at the last step with t <= 1, 2, 5, 10, 20 s (null past the run's end). Dimensionless, so
  robots of different size compare (||epsilon||_F itself mixes m/m and m/rad columns).
* ``estimation_error_first_below_0_143_s``: first t with ||epsilon||_F < 0.143, eq. (41)'s level.
* ``excitation_eigenvalue_min``: over consecutive windows of :data:`WINDOW_S`, the smallest
  eigenvalue of the window's mean of omega omega^T ((rad/s)^2, mixed with (m/s)^2 for prismatic
  joints), omega measured from /joint_states as the update sees it: ``min`` / ``median`` /
  ``final`` over the windows. Zero means a direction of joint space the window never moved in,
  whose column of J* no estimator can learn from that window.
* ``held_out_prediction_error``: J_hat(k - H) predicting nu(k) from omega(k), with H = one window:
  the steps k were not used by that estimate. ``rms_m_s`` over the run; ``relative`` =
  sqrt(sum ||nu - J_hat omega||^2 / sum ||nu||^2) over the run and over the last window
  (``relative_final``; null when the end effector hardly moved there).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pjm_control.controller_params import ControllerParams
    from pjm_sim.analysis import RunData

__all__ = ['EQ41_LEVEL', 'ESTIMATOR_KEYS', 'REPORT_TIMES_S', 'WINDOW_S', 'estimator_metrics', 'estimator_text',
           'markdown_rows', 'relative_error_series']

FloatArray = NDArray[np.float64]

EQ41_LEVEL = 0.143
"""||epsilon||_F level of eq. (41)."""
REPORT_TIMES_S = (1.0, 2.0, 5.0, 10.0, 20.0)
"""Times at which report.json gives the relative error."""
ESTIMATOR_KEYS = ('estimator', 'relative_estimation_error_final', 'relative_estimation_error_at_s',
                  'estimation_error_first_below_0_143_s', 'excitation_eigenvalue_min', 'held_out_prediction_error')
"""The keys :func:`estimator_metrics` adds to report.json."""
WINDOW_S = 1.0
"""Window of the excitation measure and horizon of the held-out prediction, s."""
_STILL = 1e-12
"""Mean ||nu||^2 ((m/s)^2) below which a window counts as motionless (relative error undefined)."""


def relative_error_series(data: RunData) -> FloatArray | None:
    """||J* - J_hat||_F / ||J*||_F per step, or None if either Jacobian was not recorded."""
    if data.J_hat is None or data.J_true is None:
        return None
    eps = np.linalg.norm(data.J_true - data.J_hat, axis=(1, 2))
    return np.asarray(eps / np.linalg.norm(data.J_true, axis=(1, 2)), dtype=np.float64)


def _velocities(data: RunData) -> tuple[FloatArray, FloatArray] | None:
    """omega(k), nu(k) for k = 1..K-1 from /joint_states and /ee_pose (what the update sees)."""
    q = data.controlled_q()
    if q is None or data.t.size < 2:
        return None
    dt = np.diff(data.t)[:, None]
    return np.diff(q, axis=0) / dt, np.diff(data.ee, axis=0) / dt


def _window_steps(data: RunData) -> int:
    ts = float(np.median(np.diff(data.t))) if data.t.size > 1 else 0.0
    return max(1, int(round(WINDOW_S / ts))) if ts > 0 else 1


def _excitation(omega: FloatArray, window: int) -> dict[str, float | None]:
    out: dict[str, float | None] = {'window_s': WINDOW_S, 'min': None, 'median': None, 'final': None}
    count = omega.shape[0] // window
    if count == 0:
        return out
    blocks = omega[:count * window].reshape(count, window, -1)
    gram = np.einsum('bki,bkj->bij', blocks, blocks) / window
    low = np.linalg.eigvalsh(gram)[:, 0].clip(min=0.0)  # rounding can make a zero one slightly negative
    out.update(min=float(low.min()), median=float(np.median(low)), final=float(low[-1]))
    return out


def _ratio(err_sq: FloatArray, nu_sq: FloatArray) -> float | None:
    return float(np.sqrt(err_sq.sum() / nu_sq.sum())) if nu_sq.size and nu_sq.mean() > _STILL else None


def _held_out(data: RunData, omega: FloatArray, nu: FloatArray, window: int) -> dict[str, float | None]:
    out: dict[str, float | None] = {'horizon_s': WINDOW_S, 'rms_m_s': None, 'relative': None, 'relative_final': None}
    if data.J_hat is None or omega.shape[0] <= window:
        return out
    # step k (row k-1 of omega, nu) predicted by J_hat(k - H), which used intervals up to k - H only
    J_old = data.J_hat[:-1 - window] if window else data.J_hat[:-1]
    err_sq = np.sum((nu[window:] - np.einsum('kij,kj->ki', J_old, omega[window:])) ** 2, axis=1)
    nu_sq = np.sum(nu[window:] ** 2, axis=1)
    out.update(rms_m_s=float(np.sqrt(err_sq.mean())), relative=_ratio(err_sq, nu_sq),
               relative_final=_ratio(err_sq[-window:], nu_sq[-window:]))
    return out


def estimator_metrics(data: RunData, eps: FloatArray | None) -> dict[str, Any]:
    """The report.json keys of this module (see the module docstring); ``eps`` is ||epsilon||_F per step."""
    whole, final = data.coverage.whole, data.coverage.final
    rel = relative_error_series(data)
    out: dict[str, Any] = {
        'estimator': data.config.controller.estimator if data.has_params else 'unknown',
        'relative_estimation_error_final': float(rel[-1]) if rel is not None and final else None,
        'relative_estimation_error_at_s': {f'{t:g}': None for t in REPORT_TIMES_S},
        'estimation_error_first_below_0_143_s': None,
        'excitation_eigenvalue_min': _excitation(np.zeros((0, 1)), 1),
        'held_out_prediction_error': _held_out(data, np.zeros((0, 1)), np.zeros((0, 3)), 1),
    }
    if not whole:
        return out
    if rel is not None:
        out['relative_estimation_error_at_s'] = {f'{t:g}': _at(data.t, rel, t) for t in REPORT_TIMES_S}
    if eps is not None:
        below = np.flatnonzero(eps < EQ41_LEVEL)
        out['estimation_error_first_below_0_143_s'] = float(data.t[below[0]]) if below.size else None
    velocities = _velocities(data)
    if velocities is not None:
        window = _window_steps(data)
        out['excitation_eigenvalue_min'] = _excitation(velocities[0], window)
        out['held_out_prediction_error'] = _held_out(data, *velocities, window)
    return out


def _at(t: FloatArray, series: FloatArray, when: float) -> float | None:
    """The value at the last step with t <= when (None past the run's end)."""
    if when > float(t[-1]) + 1e-9:
        return None
    return float(series[int(np.searchsorted(t, when + 1e-9, side='right')) - 1])


def estimator_text(c: ControllerParams) -> str:
    """The estimator and its settings, for report.md's parameter table."""
    if c.estimator == 'pjm':
        return 'pjm (eq. 4, eta and mu above)'
    if c.estimator == 'broyden':
        return f'broyden: step {c.broyden_step}, min speed {c.broyden_min_speed}'
    if c.estimator == 'rls':
        return (f'rls: forgetting {c.rls_forgetting}, P(0) = {c.rls_initial_covariance} I, '
                f'trace(P)/n <= {c.rls_covariance_bound or "unbounded"}')
    return (f'kalman: process noise {c.kalman_process_noise}, measurement noise {c.kalman_measurement_noise}, '
            f'P(0) = {c.kalman_initial_covariance} I')


def _f(v: Any) -> str:
    return 'n/a' if v is None else f'{v:.3g}'


def markdown_rows(report: Mapping[str, Any]) -> list[str]:
    """Rows of report.md's results table (quantity | this run | paper)."""
    at = report.get('relative_estimation_error_at_s') or {}
    exc = report.get('excitation_eigenvalue_min') or {}
    held = report.get('held_out_prediction_error') or {}
    below = report.get('estimation_error_first_below_0_143_s')
    return [
        f"| estimator | {report.get('estimator', 'unknown')} | pjm |",
        f"| ‖epsilon‖_F / ‖J*‖_F final; at {', '.join(f'{k} s' for k in at)} | "
        f"{_f(report.get('relative_estimation_error_final'))}; {', '.join(_f(v) for v in at.values())} | - |",
        f"| ‖epsilon‖_F first below 0.143 (eq. 41) at | {'never' if below is None else f'{below:.4g} s'} | - |",
        f"| excitation: smallest eigenvalue of the {_f(exc.get('window_s'))} s mean of omega omega^T, min / "
        f"median / final window | {_f(exc.get('min'))} / {_f(exc.get('median'))} / {_f(exc.get('final'))} | - |",
        f"| held-out prediction error, J_hat {_f(held.get('horizon_s'))} s old: RMS; relative over the run / "
        f"last window | {_f(held.get('rms_m_s'))} m/s; {_f(held.get('relative'))} / "
        f"{_f(held.get('relative_final'))} | - |",
    ]
