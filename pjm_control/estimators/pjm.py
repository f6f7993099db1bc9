"""The paper's PJM update, eq. (4), behind the estimator interface."""

from __future__ import annotations

import numpy as np

from pjm_control.estimator import pjm_update
from pjm_control.estimators.base import FloatArray

__all__ = ['PJMEstimator']


class PJMEstimator:
    """Eq. (4) of Morales-Diaz et al. (2023), exactly :func:`pjm_control.estimator.pjm_update`.

    ``J_hat(k) = J_hat(k-1) + eta [nu(k) - J_hat(k-1) omega(k)] omega(k)^T / (mu + ||omega(k)||^2)``

    Stateless: eta (one value per task axis, Table 2) and mu are the only settings.

    Args:
        eta: Step parameter per row (eta_x, eta_y, eta_z).
        mu: Weight parameter, > 0.
    """

    name = 'pjm'

    def __init__(self, *, eta: tuple[float, ...], mu: float) -> None:
        self._eta = np.array(eta)
        self._mu = mu

    def update(self, J_hat: FloatArray, omega: FloatArray, nu: FloatArray) -> FloatArray:
        """Eq. (4)."""
        return pjm_update(J_hat, omega, nu, eta=self._eta, mu=self._mu)

    def reset(self) -> None:
        """Nothing to reset."""
