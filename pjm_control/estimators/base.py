"""The interface every online Jacobian estimator implements."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ['FloatArray', 'JacobianEstimator']

FloatArray = NDArray[np.float64]


class JacobianEstimator(Protocol):
    """J_hat(k) from J_hat(k-1) and the latest interval's omega(k), nu(k).

    ``J_hat`` is m x n (task axes x joints); ``omega`` (n,) the joint velocity and ``nu`` (m,) the
    end-effector velocity over the same sample interval (the controller's timing convention,
    :mod:`pjm_control.controller`). An estimator may keep internal state (a covariance);
    :meth:`reset` returns it to its initial value (the controller calls it with J_hat back at
    J_hat(0)).
    """

    name: str

    def update(self, J_hat: FloatArray, omega: FloatArray, nu: FloatArray) -> FloatArray:
        """The new estimate (a new array; ``J_hat`` is not modified)."""
        ...

    def reset(self) -> None:
        """Back to the initial internal state."""
        ...
