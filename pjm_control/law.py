"""Damped pseudo-inverse and the proportional control law with saturation.

Vocabulary (Morales-Diaz et al., 2023):

* ``xi`` -- damping factor of the pseudo-inverse, eq. (12)/(34), ``xi in (0, 1)``.
* ``K_s`` -- diagonal matrix of per-axis gains from the FREN, eq. (29)/(33), in 1/s.
* ``nu_d`` -- desired end-effector velocity (feed-forward), eq. (33).
* ``omega_sat`` -- per-joint velocity saturation (0.6 m/s or rad/s in Section 2.2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ['control_law', 'damped_pinv', 'saturate']

FloatArray = NDArray[np.float64]


def damped_pinv(J_hat: FloatArray, xi: float) -> FloatArray:
    """Damped pseudo-inverse, eq. (12)/(34): ``J^T (J J^T + xi I)^-1``.

    Computed through an m x m linear solve (3 x 3 for a position task), never an explicit
    n x n inverse. ``J J^T + xi I`` is symmetric positive definite for ``xi > 0``.

    Args:
        J_hat: Estimate, shape (m, n).
        xi: Damping factor, ``xi > 0``.

    Returns:
        The n x m damped pseudo-inverse.
    """
    A = J_hat @ J_hat.T
    A[np.diag_indices_from(A)] += xi
    return np.asarray(np.linalg.solve(A, J_hat).T, dtype=np.float64)  # no copy; numpy's stubs lose the dtype


def control_law(J_hat_dagger: FloatArray, gains: FloatArray, error: FloatArray,
                nu_d: FloatArray) -> FloatArray:
    """Joint velocity command, eqs. (32)-(33): ``omega = -J_hat_dagger (K_s e - nu_d)``.

    Args:
        J_hat_dagger: Damped pseudo-inverse, shape (n, m).
        gains: Diagonal of ``K_s`` (1/s), shape (m,).
        error: ``e(k) = chi(k) - chi_d(k)``, shape (m,), eq. (26).
        nu_d: Desired end-effector velocity, shape (m,).
    """
    return -(J_hat_dagger @ (gains * error - nu_d))


def saturate(omega: FloatArray, limit: FloatArray | float) -> FloatArray:
    """Clip each joint velocity to ``[-limit, +limit]`` (per joint or one value for all)."""
    return np.minimum(np.maximum(omega, -limit), limit)
