"""Online Jacobian estimators side by side (issue 21): one interface, one registry.

Every estimator turns the latest interval's joint velocity omega(k) and end-effector velocity
nu(k) into the new estimate J_hat(k) (:class:`~pjm_control.estimators.base.JacobianEstimator`):

* ``pjm`` -- the paper's pseudo-Jacobian-matrix update, eq. (4) (:mod:`~pjm_control.estimators.pjm`);
* ``broyden`` -- Broyden's rank-one secant update (:mod:`~pjm_control.estimators.broyden`);
* ``rls`` -- recursive least squares with exponential forgetting and a covariance bound
  (:mod:`~pjm_control.estimators.rls`);
* ``kalman`` -- a Kalman filter on the Jacobian entries as a random walk
  (:mod:`~pjm_control.estimators.kalman`).

:func:`create` builds one by name from keyword settings (``ControllerParams.jacobian_estimator``
passes the controller's parameters).
"""

from __future__ import annotations

from pjm_control.estimators.base import JacobianEstimator
from pjm_control.estimators.broyden import BroydenEstimator
from pjm_control.estimators.kalman import KalmanEstimator
from pjm_control.estimators.pjm import PJMEstimator
from pjm_control.estimators.rls import RLSEstimator

__all__ = [
    'ESTIMATORS',
    'BroydenEstimator',
    'JacobianEstimator',
    'KalmanEstimator',
    'PJMEstimator',
    'RLSEstimator',
    'create',
]

ESTIMATORS = ('pjm', 'broyden', 'rls', 'kalman')
"""Names of ``pjm_controller.estimator``; ``pjm`` (the paper) is the default."""


def create(name: str, *, n_joints: int, eta: tuple[float, ...], mu: float, broyden_step: float,
           broyden_min_speed: float, rls_forgetting: float, rls_initial_covariance: float,
           rls_covariance_bound: float, kalman_process_noise: float, kalman_measurement_noise: float,
           kalman_initial_covariance: float) -> JacobianEstimator:
    """The estimator ``name`` with its settings (the others are ignored).

    Raises:
        ValueError: ``name`` is not one of :data:`ESTIMATORS` (the parameter schema refuses it
            first, with the field named).
    """
    if name == 'pjm':
        return PJMEstimator(eta=eta, mu=mu)
    if name == 'broyden':
        return BroydenEstimator(step=broyden_step, min_speed=broyden_min_speed)
    if name == 'rls':
        return RLSEstimator(n_joints=n_joints, forgetting=rls_forgetting,
                            initial_covariance=rls_initial_covariance, covariance_bound=rls_covariance_bound)
    if name == 'kalman':
        return KalmanEstimator(n_joints=n_joints, process_noise=kalman_process_noise,
                               measurement_noise=kalman_measurement_noise,
                               initial_covariance=kalman_initial_covariance)
    raise ValueError(f'estimator {name!r} is not one of {", ".join(ESTIMATORS)}')
