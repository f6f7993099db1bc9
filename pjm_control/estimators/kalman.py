"""A Kalman filter on the Jacobian entries, modelled as a random walk."""

from __future__ import annotations

import numpy as np

from pjm_control.estimators.base import FloatArray

__all__ = ['KalmanEstimator']


class KalmanEstimator:
    """Kalman filter estimation of the Jacobian (Qian and Su, "Online estimation of image Jacobian
    matrix by Kalman-Bucy filter for uncalibrated stereo vision feedback", ICRA 2002).

    State x = vec(J) (row-major), a random walk ``x(k) = x(k-1) + w(k)``, ``w ~ N(0, q I)``;
    measurement ``nu(k) = J(k) omega(k) + v(k) = (I_m kron omega(k)^T) x(k) + v(k)``, ``v ~ N(0, r I)``.
    With the initial covariance ``p0 I`` the state covariance stays ``I_m kron P`` (every row has the
    same regressor), so the filter runs on one n x n P:

    * predict: ``P^-(k) = P(k-1) + q I``
    * ``K(k) = P^-(k) omega(k) / (r + omega(k)^T P^-(k) omega(k))``
    * ``J_hat(k) = J_hat(k-1) + [nu(k) - J_hat(k-1) omega(k)] K(k)^T``
    * ``P(k) = P^-(k) - K(k) omega(k)^T P^-(k)``

    With q = 0 this is RLS without forgetting (lambda = 1) started from ``P(0) = p0 / r``; q > 0 keeps
    the filter alert to a changing Jacobian, and P grows only linearly (by q per step) when
    excitation stops.

    Args:
        n_joints: n, the columns of J_hat.
        process_noise: q >= 0, variance of each entry's step per sample, (m/rad)^2.
        measurement_noise: r > 0, variance of each component of nu, (m/s)^2.
        initial_covariance: p0 > 0, variance of each entry of J_hat(0), (m/rad)^2.
    """

    name = 'kalman'

    def __init__(self, *, n_joints: int, process_noise: float, measurement_noise: float,
                 initial_covariance: float) -> None:
        self._n = n_joints
        self._q = process_noise
        self._r = measurement_noise
        self._p0 = initial_covariance
        self._P: FloatArray = initial_covariance * np.eye(n_joints)

    @property
    def covariance(self) -> FloatArray:
        """P(k), the covariance of each row of J_hat (a copy)."""
        return self._P.copy()

    def update(self, J_hat: FloatArray, omega: FloatArray, nu: FloatArray) -> FloatArray:
        """One predict-update cycle."""
        P = self._P + self._q * np.eye(self._n)
        Pw = P @ omega
        gain = Pw / (self._r + float(omega @ Pw))
        J_new = J_hat + np.multiply.outer(nu - J_hat @ omega, gain)
        P = P - np.multiply.outer(gain, Pw)
        self._P = 0.5 * (P + P.T)
        return J_new

    def reset(self) -> None:
        """P back to p0 I."""
        self._P = self._p0 * np.eye(self._n)
