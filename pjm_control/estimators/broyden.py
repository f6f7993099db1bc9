"""Broyden's rank-one secant update of the Jacobian (uncalibrated visual servoing)."""

from __future__ import annotations

import numpy as np

from pjm_control.estimators.base import FloatArray

__all__ = ['BroydenEstimator']


class BroydenEstimator:
    """Broyden's rank-one update as used for online Jacobian estimation by Jägersand, Fuentes and
    Nelson, "Experimental evaluation of uncalibrated visual servoing for precision manipulation",
    ICRA 1997 (eq. 4 there), after C. G. Broyden, Math. Comp. 19 (1965):

    ``J_hat(k) = J_hat(k-1) + alpha [nu(k) - J_hat(k-1) omega(k)] omega(k)^T / (omega(k)^T omega(k))``

    The correction is rank one (its column space is the residual, its row space omega(k)), and with
    ``alpha = 1`` the new estimate meets the secant condition ``J_hat(k) omega(k) = nu(k)`` while
    changing J_hat least in the Frobenius norm. It is eq. (4) with mu = 0 and one step for every
    row; without mu the division needs a guard: an interval with ``||omega(k)|| < min_speed`` leaves
    J_hat unchanged (its nu is dominated by rounding, not by the Jacobian).

    Args:
        step: alpha in (0, 2): the residual along omega(k) shrinks by the factor 1 - alpha.
        min_speed: Smallest ||omega(k)|| that updates, > 0 (m/s or rad/s, the joints' mixed units).
    """

    name = 'broyden'

    def __init__(self, *, step: float, min_speed: float) -> None:
        self._step = step
        self._min_sq = min_speed * min_speed

    def update(self, J_hat: FloatArray, omega: FloatArray, nu: FloatArray) -> FloatArray:
        """One rank-one secant update (J_hat itself, unchanged, below ``min_speed``)."""
        norm_sq = float(omega @ omega)
        if norm_sq < self._min_sq:
            return J_hat
        residual = nu - J_hat @ omega
        return J_hat + np.multiply.outer(residual * (self._step / norm_sq), omega)

    def reset(self) -> None:
        """Nothing to reset."""
