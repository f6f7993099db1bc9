"""Orientation maths of the full-pose task (m = 6, issue 24): rotation vectors, log/exp maps, errors.

ROS-free numpy. The task vector of ``task: pose`` is the position chi (3) stacked on an orientation
expressed as rotation vectors (3), all in the world frame:

* :func:`exp_map` -- Exp(r), the rotation by the angle ||r|| about r / ||r|| (Rodrigues' formula);
* :func:`log_map` -- Log(R), the rotation vector of R with angle in [0, pi]. At the pi boundary
  (a half turn) the axis is read off the symmetric part of R, not divided by sin(theta) ~ 0; at
  pi (sin(theta) below 1e-12) both r and -r are the same rotation, and the one whose
  largest-magnitude component is positive is returned;
* :func:`orientation_error` -- e_o = Log(R R_goal^T), the orientation part of e = chi - chi_d
  (eq. 26). The issue writes Log(R_goal R^T), the same rotation vector with the opposite sign
  (Log(A^T) = -Log(A)): it is chi_d - chi. With this sign the controller's law (eqs. 32-33) is
  unchanged: omega = -J_hat_dagger (K_s e - nu_d);
* :func:`rotation_increment` -- Log(R_k R_{k-1}^T), the world-frame rotation of one sample interval;
  divided by Ts it is the measured angular velocity, the lower block of nu in eq. (4).

Why a rotation vector and not a difference of angles: the orientation error is not a vector-space
difference. Log(R R_goal^T) equals R's rotation vector minus R_goal's only to first order in the
error; the data-driven model of eq. (1) (Delta chi = J* Delta q) holds for the angular rows to
first order in the per-step rotation (the exact relation is omega_world = J_omega dq/dt, and the
increment's Log differs from J_omega Delta q by O(||Delta q||^2)); doc/pose.md says where the
paper's proof carries over.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'NEAR_PI',
    'exp_map',
    'log_map',
    'matrix_from_quat',
    'orientation_error',
    'quat_from_rotvec',
    'rotation_increment',
    'rotvec_from_quat',
    'skew',
]

FloatArray = NDArray[np.float64]

NEAR_PI = 1e-3
"""Within this of pi [rad], :func:`log_map` takes the axis from the symmetric part of R."""
_SMALL = 1e-6
"""Below this angle [rad] the series theta / sin(theta) = 1 + theta^2 / 6 is used (exact to 1e-24)."""
_HALF_TURN_SIN = 1e-12
"""Below this sin(theta) the rotation is a half turn to rounding: r and -r are the same, the sign is chosen."""


def skew(v: Sequence[float] | FloatArray) -> FloatArray:
    """The cross-product matrix [v]x: ``skew(a) @ b == np.cross(a, b)``."""
    x, y, z = (float(c) for c in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def exp_map(r: Sequence[float] | FloatArray) -> FloatArray:
    """Exp(r): the rotation matrix of rotation vector ``r`` [rad], Rodrigues' formula."""
    r = np.asarray(r, dtype=np.float64).reshape(3)
    theta = float(np.linalg.norm(r))
    K = skew(r)
    if theta < _SMALL:
        return np.eye(3) + K + 0.5 * (K @ K)
    return np.eye(3) + (math.sin(theta) / theta) * K + ((1.0 - math.cos(theta)) / theta ** 2) * (K @ K)


def log_map(R: FloatArray) -> FloatArray:
    """Log(R): the rotation vector (angle in [0, pi], radians) of a rotation matrix.

    Raises:
        ValueError: ``R`` is not 3 x 3 or not finite.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f'log_map needs a finite 3 x 3 rotation matrix, got shape {R.shape}')
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin(theta) a
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0)))  # cos(theta)
    s = float(np.linalg.norm(w))
    theta = math.atan2(s, c)
    if theta < _SMALL:
        return np.asarray(w * (1.0 + theta * theta / 6.0), dtype=np.float64)
    if theta < math.pi - NEAR_PI:
        return np.asarray(w * (theta / s), dtype=np.float64)
    # Near a half turn: (R + R^T)/2 = cos(theta) I + (1 - cos(theta)) a a^T; take the best-conditioned column.
    S = 0.5 * (R + R.T) - c * np.eye(3)
    i = int(np.argmax(np.diag(S)))
    a = S[:, i] / math.sqrt(max(S[i, i], 1e-300) * (1.0 - c))
    a = a / float(np.linalg.norm(a))
    dot = float(a @ w)  # sin(theta) > 0 tells the sign; at a half turn (|dot| at rounding level) both signs hold
    if (dot < 0.0) if abs(dot) > _HALF_TURN_SIN else a[int(np.argmax(np.abs(a)))] < 0.0:
        a = -a
    return np.asarray(theta * a, dtype=np.float64)


def matrix_from_quat(q: Sequence[float] | FloatArray) -> FloatArray:
    """The rotation matrix of quaternion ``(x, y, z, w)`` (normalised first, as ROS messages may not be)."""
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError(f'quaternion {[x, y, z, w]} has no finite non-zero norm')
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_rotvec(r: Sequence[float] | FloatArray) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of rotation vector ``r`` [rad]."""
    rx, ry, rz = (float(c) for c in r)
    theta = math.sqrt(rx * rx + ry * ry + rz * rz)
    k = 0.5 - theta * theta / 48.0 if theta < _SMALL else math.sin(0.5 * theta) / theta
    return (k * rx, k * ry, k * rz, math.cos(0.5 * theta))


def rotvec_from_quat(q: Sequence[float] | FloatArray) -> FloatArray:
    """Log of a quaternion's rotation, through :func:`matrix_from_quat` and :func:`log_map`."""
    return log_map(matrix_from_quat(q))


def orientation_error(R: FloatArray, R_goal: FloatArray) -> FloatArray:
    """e_o = Log(R R_goal^T): the world-frame rotation vector from the goal to the current orientation.

    The orientation rows of e = chi - chi_d (eq. 26); zero at the goal; -Log(R_goal R^T).
    """
    return log_map(np.asarray(R, dtype=np.float64) @ np.asarray(R_goal, dtype=np.float64).T)


def rotation_increment(R_now: FloatArray, R_before: FloatArray) -> FloatArray:
    """Log(R_k R_{k-1}^T): the world-frame rotation over one sample interval (the eq. 4 data, times Ts)."""
    return log_map(np.asarray(R_now, dtype=np.float64) @ np.asarray(R_before, dtype=np.float64).T)
