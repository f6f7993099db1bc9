"""Recursive least squares with exponential forgetting and a covariance bound."""

from __future__ import annotations

import numpy as np

from pjm_control.estimators.base import FloatArray

__all__ = ['RLSEstimator']


class RLSEstimator:
    """Recursive least squares for every row of J_hat, with exponential forgetting.

    The rows share the regressor omega(k), so they share one n x n covariance P (Åström and
    Wittenmark, *Adaptive Control*, 2nd ed. 1995, Sec. 2.2, eqs. (2.21)-(2.22); applied to the
    Jacobian of uncalibrated visual servoing by Piepmeier, McMurray and Lipkin, IEEE Trans. Robot.
    Autom. 20(1), 2004):

    * ``K(k) = P(k-1) omega(k) / (lambda + omega(k)^T P(k-1) omega(k))``
    * ``J_hat(k) = J_hat(k-1) + [nu(k) - J_hat(k-1) omega(k)] K(k)^T``
    * ``P(k) = [P(k-1) - K(k) omega(k)^T P(k-1)] / lambda``

    J_hat(k) then minimises ``sum_i lambda^(k-i) ||nu(i) - J omega(i)||^2 + lambda^k
    tr((J - J_hat(0)) P(0)^-1 (J - J_hat(0))^T)`` (batch least squares with the same forgetting
    and J_hat(0) as prior). With lambda < 1 and no excitation, P grows like lambda^-k in the
    unexcited directions (wind-up). The bound keeps ``trace(P) / n <= covariance_bound`` by scaling P
    down when the update would exceed it (the constant-trace idea of Goodwin and Sin, *Adaptive
    Filtering, Prediction and Control*, 1984, Sec. 3.7), so a burst after a quiet stretch cannot
    throw J_hat far.

    Args:
        n_joints: n, the columns of J_hat.
        forgetting: lambda in (0, 1].
        initial_covariance: P(0) = p0 I, > 0, (s/rad)^2 (1 / the square of omega's unit).
        covariance_bound: Largest trace(P) / n, same unit; 0 = unbounded (plain RLS).
    """

    name = 'rls'

    def __init__(self, *, n_joints: int, forgetting: float, initial_covariance: float,
                 covariance_bound: float) -> None:
        self._n = n_joints
        self._lambda = forgetting
        self._p0 = initial_covariance
        self._trace_max = covariance_bound * n_joints if covariance_bound > 0.0 else np.inf
        self._P: FloatArray = initial_covariance * np.eye(n_joints)

    @property
    def covariance(self) -> FloatArray:
        """P(k) (a copy)."""
        return self._P.copy()

    def update(self, J_hat: FloatArray, omega: FloatArray, nu: FloatArray) -> FloatArray:
        """One RLS step with forgetting; then the trace bound."""
        P = self._P
        Pw = P @ omega
        gain = Pw / (self._lambda + float(omega @ Pw))
        J_new = J_hat + np.multiply.outer(nu - J_hat @ omega, gain)
        P = (P - np.multiply.outer(gain, Pw)) / self._lambda
        P = 0.5 * (P + P.T)
        trace = float(np.trace(P))
        if trace > self._trace_max:
            P *= self._trace_max / trace
        self._P = P
        return J_new

    def reset(self) -> None:
        """P back to p0 I."""
        self._P = self._p0 * np.eye(self._n)
