"""One control step of the full-pose task (``task: pose``, m = 6): the paper's loop on six rows.

The same step as :class:`pjm_control.controller.PJMController` (its timing convention, its first
step, its estimator and excitation), with the task vector position plus orientation:

* measurement chi(k) = (p, quaternion) -- a 7-vector (x, y, z, qx, qy, qz, qw), world frame;
* reference chi_d(k) the same 7-vector layout; feed-forward nu_d(k) a 6-vector (linear, angular);
* the update's end-effector "velocity" nu(k) = [p(k) - p(k-1); Log(R(k) R(k-1)^T)] / Ts
  (:func:`pjm_control.pose.rotation_increment`), the 6-row eq. (4);
* the error e(k) = [p - p_d; Log(R R_d^T)] (:func:`pjm_control.pose.orientation_error`);
* six FRENs (eqs. 27-29): x, y, z as for the position task, rx, ry, rz with their own weights;
* omega = sat(-J_hat^T (J_hat J_hat^T + xi I)^-1 (K_s e - nu_d)), a 6 x 6 solve (eqs. 32-34).

:func:`make_controller` builds the controller of ``params.task``: the position task stays the
3-row controller, untouched.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pjm_control.controller import ControllerBase, ControlOutput, PJMController
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import InvalidInputError, ParameterError
from pjm_control.initialization import NO_AXIS
from pjm_control.law import saturate
from pjm_control.pose import matrix_from_quat, orientation_error, rotation_increment
from pjm_control.pose_init import pose_initial_jacobian, validate_pose_jacobian

__all__ = ['POSE_SIZE', 'PoseController', 'make_controller']

FloatArray = NDArray[np.float64]
POSE_SIZE = 7
"""Length of a pose measurement or reference: position (3) and quaternion (x, y, z, w)."""


class PoseController(ControllerBase):
    """The data-driven controller of Morales-Diaz et al. (2023) on the 6-row pose task.

    Args:
        params: Validated parameters with ``task: pose``.
        J0: Overrides J_hat(0), 6 x n (otherwise built by ``params.init_method``, :mod:`pjm_control.pose_init`).

    Raises:
        ParameterError: ``params.task`` is not pose.
    """

    def _apply(self, params: ControllerParams, J0: FloatArray | None) -> None:
        if params.task != 'pose':
            raise ParameterError('task', f'{params.task!r}: PoseController runs task pose only')
        init = params.pose_init()
        if J0 is None:
            J0, report = pose_initial_jacobian(params.init_method, init, seed=params.init_seed,
                                               matrix=params.init_matrix_array())
        else:
            report = validate_pose_jacobian(np.asarray(J0, float), init)
        self.params = params
        self.init_report = report
        self._J0 = np.array(J0, dtype=np.float64)
        self._frens = params.frens() + params.orientation_frens()
        passive = np.array([axis == NO_AXIS for axis in params.init_joint_axes])
        self._omega0 = np.where(passive, 0.0, params.omega_0)
        self._ts = params.sample_time
        self._measured = params.omega_source == 'measured'
        self._excitation = params.excitation_term()
        self._estimator = params.jacobian_estimator()
        self._xi_eye = params.xi * np.eye(6)
        self._no_excitation = np.zeros(params.n_joints)
        self._no_excitation.flags.writeable = False

    def reset(self) -> None:
        """Back to J_hat(0) and k = 0."""
        self._restart()
        self._prev: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray] | None = None

    def step(self, q: FloatArray, chi: FloatArray, chi_d: FloatArray,
             nu_d: FloatArray | None = None) -> ControlOutput:
        """One control step at sample k.

        Args:
            q: Measured joint positions q(k), shape (n,).
            chi: Measured pose (x, y, z, qx, qy, qz, qw), shape (7,).
            chi_d: Reference pose, same layout.
            nu_d: Feed-forward (linear m/s, angular rad/s), shape (6,); zero if None.

        Raises:
            InvalidInputError: non-finite or wrongly shaped input; the state is left unchanged.
        """
        p = self.params
        q = _vector('q', q, p.n_joints)
        chi = _vector('chi', chi, POSE_SIZE)
        chi_d = _vector('chi_d', chi_d, POSE_SIZE)
        nu_d = np.zeros(6) if nu_d is None else _vector('nu_d', nu_d, 6)
        R, R_d = _rotation('chi', chi), _rotation('chi_d', chi_d)
        error = np.concatenate([chi[:3] - chi_d[:3], orientation_error(R, R_d)])
        prev = self._prev
        J = self._J
        omega_m = nu = self._no_excitation
        if prev is not None:
            q_prev, p_prev, R_prev, _, omega_prev = prev
            omega_m = (q - q_prev) / self._ts if self._measured else omega_prev
            nu = np.concatenate([chi[:3] - p_prev, rotation_increment(R, R_prev)]) / self._ts
            J = self._estimator.update(J, omega_m, nu)
        s = p.c1 * error + p.c2 * (error if prev is None else prev[3])
        gains = np.array([f.gain(float(v)) for f, v in zip(self._frens, s.tolist())])
        part = self._no_excitation
        if prev is None:
            omega = self._omega0.copy()
        else:
            y = np.linalg.solve(J @ J.T + self._xi_eye, gains * error - nu_d)
            omega_task = -(y @ J)
            if not np.all(np.isfinite(omega_task)):
                raise InvalidInputError('the step overflowed to non-finite values; check the input scale')
            if self._excitation is None:
                omega = saturate(omega_task, p.omega_sat)
            else:
                residual = nu - self._J @ omega_m  # the prediction of J_hat(k-1)
                self._excitation.observe(self._k, float(np.linalg.norm(residual)), float(np.linalg.norm(omega_m)))
                omega, part = self._excitation.command(self._k, J, omega_task)
        J = np.array(J, dtype=np.float64)
        J.flags.writeable = False
        self._J = J
        self._prev = (q, chi[:3].copy(), R, error, omega)
        self._k += 1
        return ControlOutput(self._k - 1, omega, J, error, gains, s, part)


def make_controller(params: ControllerParams, *, J0: FloatArray | None = None) -> PJMController | PoseController:
    """The controller of ``params.task``: :class:`~pjm_control.controller.PJMController` for position,
    :class:`PoseController` for pose."""
    if params.task == 'pose':
        return PoseController(params, J0=J0)
    return PJMController(params, J0=J0)


def _vector(name: str, value: FloatArray, size: int) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (size,):
        raise InvalidInputError(f'{name} must be a vector of {size} values, got shape {arr.shape}')
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(f'{name}[{i}] is {float(arr[i])!r}: every value must be finite')
    return arr


def _rotation(name: str, pose: FloatArray) -> FloatArray:
    try:
        return matrix_from_quat(pose[3:])
    except ValueError as exc:
        raise InvalidInputError(f'{name}[3:7] (the quaternion): {exc}') from None
