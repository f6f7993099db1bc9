"""Pseudo-Jacobian-matrix (PJM) estimation and its diagnostics.

Vocabulary (Morales-Diaz et al., 2023):

* ``J_hat`` -- the estimated m x n end-effector Jacobian, eq. (2)-(3).
* ``eta`` -- step parameter of the update, eq. (4); one value per task axis (Table 2 gives
  eta_x, eta_y, eta_z), so row i of ``J_hat`` uses ``eta[i]``.
* ``mu`` -- weight parameter of the update, eq. (4); ``mu > 0`` keeps the update defined when
  omega = 0.
* ``omega`` -- joint velocity, eq. (1); ``nu`` -- end-effector velocity, eq. (1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'estimation_error',
    'p_deviation',
    'p_matrix',
    'pjm_update',
    'residual_contraction',
]

FloatArray = NDArray[np.float64]


def pjm_update(
    J_hat: FloatArray, omega: FloatArray, nu: FloatArray, *, eta: FloatArray | float, mu: float
) -> FloatArray:
    """One PJM update, eq. (4).

    ``J_hat(k+1) = J_hat(k) + eta [nu(k+1) - J_hat(k) omega(k)] omega(k)^T / (mu + ||omega(k)||^2)``

    where ``nu(k+1) = J*(k) omega(k)`` is the measured end-effector velocity over the same sample
    interval as ``omega(k)``. ``eta`` is a scalar or one value per row (task axis).

    Args:
        J_hat: Current estimate, shape (m, n).
        omega: Joint velocity over the interval, shape (n,).
        nu: End-effector velocity over the interval, shape (m,).
        eta: Step parameter(s), scalar or shape (m,).
        mu: Weight parameter, ``mu > 0``.

    Returns:
        The new estimate (a new array; ``J_hat`` is not modified).
    """
    residual = nu - J_hat @ omega
    scale = np.asarray(eta, dtype=np.float64) / (mu + float(omega @ omega))
    return J_hat + np.multiply.outer(scale * residual, omega)


def residual_contraction(omega_norm_sq: float, *, eta: float, mu: float) -> float:
    """Factor by which one update shrinks the prediction residual along omega, eqs. (16)-(17).

    ``1 - Theta_k ||omega||^2`` with ``Theta_k = eta / (mu + ||omega||^2)``. The Lyapunov
    condition (23) asks ``1 - Theta_k ||omega||^2 / 2 > 0``.
    """
    return 1.0 - eta * omega_norm_sq / (mu + omega_norm_sq)


def estimation_error(J_true: FloatArray, J_hat: FloatArray) -> float:
    """Frobenius norm of the estimation error ``epsilon = J* - J_hat``, eq. (2)/(14)."""
    return float(np.linalg.norm(J_true - J_hat))


def p_matrix(J_true: FloatArray, J_hat_dagger: FloatArray) -> FloatArray:
    """``P_k = J*(k) J_hat_dagger(k)`` of Corollary 2, eq. (11)/(13)."""
    return J_true @ J_hat_dagger


def p_deviation(J_true: FloatArray, J_hat_dagger: FloatArray) -> float:
    """Spectral norm ``||I - P_k||_2`` bounded in eq. (11) (the paper reports [0, 1.85])."""
    P = p_matrix(J_true, J_hat_dagger)
    return float(np.linalg.norm(np.eye(P.shape[0]) - P, 2))
