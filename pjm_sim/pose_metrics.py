"""The report's orientation metrics of a task-pose run (:func:`pose_metrics`; empty for a position run).

Keys (SI units, per rotation axis x, y, z of the world-frame rotation vector e_o = Log(R R_goal^T)):

* ``orientation_tolerance_rad`` -- the band of the settling times (default 1 degree);
* ``orientation_settling_time_s`` -- first time after the last reference step from which abs(e_o,i) stays
  within the band (null if never);
* ``final_abs_orientation_error_rad``, ``final_orientation_angle_rad`` (= ||e_o|| at the last step);
* ``orientation_rms_error_rad`` -- over the same window as ``rms_error_m``;
* ``pose_estimation_error_final`` / ``_max`` -- ||epsilon|| (Frobenius) of the 6 x n estimate, and per block:
  ``position`` (rows 1-3, what ``estimation_error_*`` report) and ``orientation`` (rows 4-6).

The orientation error is /pjm/orientation_error where the bag has it, else recomputed from /ee_pose
and /pjm/reference_pose.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pjm_control.pose import matrix_from_quat, orientation_error

if TYPE_CHECKING:
    from pjm_sim.pose_data import PoseSeries
    from pjm_sim.run_data import RunData

__all__ = ['ORIENTATION_TOLERANCE_RAD', 'orientation_errors', 'pose_estimation_errors', 'pose_metrics']

FloatArray = NDArray[np.float64]
ORIENTATION_TOLERANCE_RAD = math.radians(1.0)
"""Default band of ``orientation_settling_time_s``: 1 degree."""


def orientation_errors(pose: PoseSeries) -> FloatArray | None:
    """e_o(k), (K, 3): the recorded controller error, else Log(R R_goal^T) from the poses (None without a goal)."""
    if pose.error is not None:
        return pose.error
    if pose.goal is None:
        return None
    return np.array([orientation_error(matrix_from_quat(q), matrix_from_quat(g))
                     for q, g in zip(pose.orientation, pose.goal)])


def pose_estimation_errors(pose: PoseSeries) -> dict[str, FloatArray] | None:
    """||epsilon(k)|| of the 6 x n estimate and of its position and orientation blocks, or None."""
    if pose.J_hat is None or pose.J_true is None:
        return None
    eps = pose.J_true - pose.J_hat
    return {'all': np.linalg.norm(eps, axis=(1, 2)), 'position': np.linalg.norm(eps[:, :3], axis=(1, 2)),
            'orientation': np.linalg.norm(eps[:, 3:], axis=(1, 2))}


def _settling(t: FloatArray, e: FloatArray, t_step: float, tol: float) -> float | None:
    """First time >= t_step from which |e| stays within ``tol`` to the end (None if it never does)."""
    after = t >= t_step
    outside = np.flatnonzero(after & (np.abs(e) > tol))
    if outside.size == 0:
        return float(t[after][0]) if after.any() else None
    i = int(outside[-1]) + 1
    return float(t[i]) if i < t.size else None


def _axes(values: list[float | None]) -> dict[str, float | None]:
    return dict(zip('xyz', values))


def pose_metrics(data: RunData, *, t_step: float, window: NDArray[np.bool_], whole: bool, final: bool,
                 tolerance: float = ORIENTATION_TOLERANCE_RAD) -> dict[str, Any]:
    """The orientation keys of report.json (module docstring); ``{}`` when ``data`` is not a task-pose run.

    Args:
        data: The run.
        t_step: Time of the last reference step (0 without one), s.
        window: Boolean mask of the RMS window over ``data.t``.
        whole: The bag covers every step (run-wide values hold).
        final: The bag holds the last step (final values hold).
        tolerance: Settling band, rad.
    """
    if data.pose is None:
        return {}
    e = orientation_errors(data.pose)
    out: dict[str, Any] = {'orientation_tolerance_rad': tolerance}
    if e is None:
        nothing = _axes([None, None, None])
        out.update(orientation_settling_time_s=nothing, final_abs_orientation_error_rad=nothing,
                   final_orientation_angle_rad=None, orientation_rms_error_rad=nothing)
    else:
        t = data.t
        settle = [_settling(t, e[:, i], t_step, tolerance) if whole else None for i in range(3)]
        rms = np.sqrt(np.mean(e[window] ** 2, axis=0))
        out.update(
            orientation_settling_time_s=_axes(settle),
            final_abs_orientation_error_rad=_axes([float(v) if final else None for v in np.abs(e[-1])]),
            final_orientation_angle_rad=float(np.linalg.norm(e[-1])) if final else None,
            orientation_rms_error_rad=_axes([float(v) if whole else None for v in rms]))
    eps = pose_estimation_errors(data.pose)
    out['pose_estimation_error_final'] = {k: float(v[-1]) if final else None for k, v in eps.items()} if eps else None
    out['pose_estimation_error_max'] = {k: float(v.max()) if whole else None for k, v in eps.items()} if eps else None
    return out
