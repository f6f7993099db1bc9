"""One control step: PJM update, damped pseudo-inverse, FREN gains, law and saturation.

Timing convention (the paper's eq. 1 pairs chi(k+1) - chi(k) with q(k) - q(k-1); eq. 35 says
q(k+1) = q(k) + omega(k) Ts). This controller pairs the end-effector and joint displacements of
the same sample interval: at step k it measures chi(k), q(k) and updates

    J_hat(k) = PJM(J_hat(k-1), omega = (q(k) - q(k-1)) / Ts, nu = (chi(k) - chi(k-1)) / Ts)

so ``J_hat(k)`` is the estimate after the update at step k, computed from the latest interval
(PJM is eq. 4; ``estimator`` chooses another update from :mod:`pjm_control.estimators`, each with
the same inputs; :meth:`PJMController.set_params` and :meth:`PJMController.reset` restart its
covariance),
then commands omega(k) = sat(-J_hat_dagger(k) (K_s e(k) - nu_d(k))). At k = 0 nothing has
been measured yet: J_hat(0) stands and omega(0) = omega_0 on every joint (Section 4: 0.2) but
those described as not moving the end effector (``init_joint_axes`` none), which get 0: their
zero column is then a fixed point of the update (eq. 4 changes column j by a multiple of
omega_j) and of the law (eq. 34 commands J_hat^T y), so they are never commanded.

The omega fed to the update is the measured one unless ``omega_source`` is ``'commanded'`` (why:
README, "Choices the paper leaves open").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import InvalidInputError, ParameterError
from pjm_control.estimators import JacobianEstimator
from pjm_control.excitation import NullspaceExcitation
from pjm_control.initialization import NO_AXIS, initial_jacobian, validate_initial_jacobian

__all__ = ['ControlOutput', 'ControllerBase', 'PJMController']

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ControlOutput:
    """What one step produced (arrays are owned by the caller).

    Attributes:
        k: Step index.
        omega: Joint velocity command omega(k), shape (n,).
        J_hat: Estimate after the update at step k, shape (3, n).
        error: e(k) = chi(k) - chi_d(k), eq. (26).
        gains: Diagonal of K_s(k), eq. (29), 1/s.
        fren_input: s(k) = C1 e(k) + C2 e(k-1), eq. (27) realised causally.
        excitation: The excitation part s N d of ``omega`` (:mod:`pjm_control.excitation`), shape
            (n,); zero (one read-only array) when ``excitation`` is none, and at k = 0.
    """

    k: int
    omega: FloatArray
    J_hat: FloatArray
    error: FloatArray
    gains: FloatArray
    fren_input: FloatArray
    excitation: FloatArray


class _Sample(NamedTuple):
    """What step k-1 leaves for step k: q(k-1), chi(k-1), e(k-1) and omega(k-1)."""

    q: FloatArray
    chi: FloatArray
    error: FloatArray
    omega: FloatArray


class ControllerBase:
    """What the controllers of every task share (:class:`PJMController`, the position task;
    :class:`pjm_control.pose_controller.PoseController`, the pose task): J_hat(0) and J_hat(k), the step
    count k, a live parameter change and the restart of the estimator and the excitation.

    A subclass sets its attributes in ``_apply`` (from a validated snapshot) and, in ``reset``, calls
    :meth:`_restart` and forgets its previous sample.
    """

    params: ControllerParams
    _J0: FloatArray
    _J: FloatArray
    _k: int
    _estimator: JacobianEstimator
    _excitation: NullspaceExcitation | None

    def __init__(self, params: ControllerParams, *, J0: FloatArray | None = None) -> None:
        self._apply(params, J0)
        self.reset()

    def _apply(self, params: ControllerParams, J0: FloatArray | None) -> None:
        raise NotImplementedError

    def reset(self) -> None:
        """Back to J_hat(0) and k = 0."""
        raise NotImplementedError

    def set_params(self, params: ControllerParams) -> None:
        """Switch to a new validated snapshot, keeping J_hat(k) and the step history.

        A changed J_hat(0) description takes effect at the next :meth:`reset`; the excitation
        is rebuilt (its adaptive state restarts). The number of joints cannot change while running.

        Raises:
            ParameterError: ``joint_names`` differs in length from the running controller's.
            RankDeficientError: the new J_hat(0) description is rank deficient.
        """
        if params.n_joints != self.params.n_joints:
            raise ParameterError('joint_names', f'cannot change the number of joints from '
                                 f'{self.params.n_joints} to {params.n_joints} while running')
        self._apply(params, None)

    @property
    def J0(self) -> FloatArray:
        """J_hat(0) (a copy), m x n."""
        return self._J0.copy()

    @property
    def J_hat(self) -> FloatArray:
        """Current estimate (read-only), m x n."""
        return self._J

    @property
    def k(self) -> int:
        """Number of steps taken since the last reset."""
        return self._k

    def _restart(self) -> None:
        """J_hat(k) back to J_hat(0), k = 0, the estimator and the excitation restarted."""
        self._J = self._J0.copy()
        self._J.flags.writeable = False
        self._k = 0
        self._estimator.reset()
        if self._excitation is not None:
            self._excitation.reset()


class PJMController(ControllerBase):
    """The data-driven controller of Morales-Diaz et al. (2023) for an n-joint robot.

    Args:
        params: Validated parameter snapshot.
        J0: Overrides J_hat(0) (otherwise built by ``params.init_method``).
    """

    def _apply(self, params: ControllerParams, J0: FloatArray | None) -> None:
        if J0 is None:
            J0, report = initial_jacobian(params.init_method, params.init_spec(),
                                          seed=params.init_seed, matrix=params.init_matrix_array())
        else:
            report = validate_initial_jacobian(np.asarray(J0, float), params.init_spec())
        self.params = params
        self.init_report = report
        self._J0 = np.array(J0, dtype=np.float64)
        self._frens = params.frens()
        passive = np.array([axis == NO_AXIS for axis in params.init_joint_axes])
        self._omega0 = np.where(passive, 0.0, params.omega_0)
        self._inv_ts = np.float64(1.0 / params.sample_time)  # numpy scalars: no conversion per step
        self._sat = np.float64(params.omega_sat)
        self._neg_sat = -self._sat
        self._measured = params.omega_source == 'measured'
        self._excitation = params.excitation_term()
        self._estimator = params.jacobian_estimator()
        self._no_excitation = np.zeros(params.n_joints)
        self._no_excitation.flags.writeable = False

    def reset(self) -> None:
        """Back to J_hat(0) and k = 0."""
        self._restart()
        self._prev: _Sample | None = None

    def step(self, q: FloatArray, chi: FloatArray, chi_d: FloatArray,
             nu_d: FloatArray | None = None) -> ControlOutput:
        """One control step at sample k (the hot path: kept to a few numpy calls).

        Args:
            q: Measured joint positions q(k), shape (n,).
            chi: Measured end-effector position chi(k), shape (3,).
            chi_d: Reference chi_d(k), shape (3,).
            nu_d: Reference velocity nu_d(k) (feed-forward), shape (3,); zero if None.

        Raises:
            InvalidInputError: non-finite or wrongly shaped input; the state is left unchanged.
        """
        p = self.params
        q = _as_vector('q', q, p.n_joints)  # copies: kept as q(k-1), chi(k-1)
        chi = _as_vector('chi', chi, 3)
        chi_d = _as_vector('chi_d', chi_d, 3, copy=False)  # only read
        nu_d = _ZERO3 if nu_d is None else _as_vector('nu_d', nu_d, 3, copy=False)
        prev = self._prev
        first = prev is None
        J = self._J
        if prev is not None:
            inv_ts = self._inv_ts
            omega_m = (q - prev.q) * inv_ts if self._measured else prev.omega
            nu = (chi - prev.chi) * inv_ts
            J = self._estimator.update(J, omega_m, nu)
        error = chi - chi_d
        ex, ey, ez = error.tolist()
        px, py, pz = (ex, ey, ez) if prev is None else prev.error.tolist()
        c1, c2 = p.c1, p.c2  # s in floats: elementwise, the same bits as the arrays' arithmetic
        sx, sy, sz = c1 * ex + c2 * px, c1 * ey + c2 * py, c1 * ez + c2 * pz
        s = np.array((sx, sy, sz))
        f = self._frens
        kx, ky, kz = f[0].gain(sx), f[1].gain(sy), f[2].gain(sz)
        gains = np.array((kx, ky, kz))
        if first:
            if not math.isfinite(float(q.sum()) + float(nu_d.sum()) + sx + sy + sz):
                _raise_non_finite(q=q, chi=chi, chi_d=chi_d, nu_d=nu_d)
            omega = self._omega0.copy()
        else:
            # omega = -J^T (J J^T + xi I)^-1 (K_s e - nu_d), eqs. (32)-(34), via a 3x3 solve.
            nx, ny, nz = nu_d.tolist()
            y0, y1, y2 = _solve_spd3((J @ J.T).tolist(), p.xi, (kx * ex - nx, ky * ey - ny, kz * ez - nz))
            # A non-finite input reaches s or y (through J, e or u; q directly, for omega_source
            # commanded): refuse it before any state changes.
            if not math.isfinite(sx + sy + sz + y0 + y1 + y2 + sum(q.tolist())):
                _raise_non_finite(q=q, chi=chi, chi_d=chi_d, nu_d=nu_d)
            omega_task = np.array((y0, y1, y2)) @ J
            exc = self._excitation
            if exc is None:
                omega = np.minimum(np.maximum(omega_task, self._neg_sat), self._sat)  # law.saturate
            else:
                omega, part = self._excite(exc, J, omega_task, omega_m, nu)
        J.flags.writeable = False
        self._J = J
        self._prev = _Sample(q, chi, error, omega)
        self._k += 1
        if self._excitation is None or first:
            return ControlOutput(self._k - 1, omega, J, error, gains, s, self._no_excitation)
        return ControlOutput(self._k - 1, omega, J, error, gains, s, part)

    def _excite(self, exc: NullspaceExcitation, J: FloatArray, omega_task: FloatArray, omega_m: FloatArray,
                nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The command with null-space excitation; feeds the adaptive rule the residual of J_hat(k-1)."""
        residual = nu - self._J @ omega_m  # the prediction of J_hat(k-1), before this step's update
        exc.observe(self._k, float(np.linalg.norm(residual)), float(np.linalg.norm(omega_m)))
        return exc.command(self._k, J, omega_task)


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


def _as_vector(name: str, value: FloatArray, size: int, *, copy: bool = True) -> FloatArray:
    # A copy for what the controller keeps (the caller may reuse its buffer); a view otherwise.
    arr = np.array(value, dtype=np.float64) if copy else np.asarray(value, dtype=np.float64)
    if arr.shape != (size,):
        raise InvalidInputError(f'{name} must be a vector of {size} values, got shape {arr.shape}')
    return arr


def _raise_non_finite(**vectors: FloatArray) -> None:
    for name, arr in vectors.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(f'{name}[{i}] is {float(arr[i])!r}: every value must be finite')
    raise InvalidInputError('the step overflowed to non-finite values; check the input scale')


def _solve_spd3(A: list[list[float]], xi: float, u: tuple[float, float, float]) -> tuple[float, float, float]:
    """Solve (A + xi I) y = -u for a symmetric 3x3 A by the adjugate (Cramer's rule).

    Returns ``-y`` so that ``J.T @ result`` is the command of eq. (32).
    """
    a, b, c = A[0][0] + xi, A[0][1], A[0][2]
    d, e = A[1][1] + xi, A[1][2]
    f = A[2][2] + xi
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    u0, u1, u2 = u
    k = -1.0 / det
    return ((c00 * u0 + c01 * u1 + c02 * u2) * k,
            (c01 * u0 + c11 * u1 + c12 * u2) * k,
            (c02 * u0 + c12 * u1 + c22 * u2) * k)
