"""The controller's parameter set, with the paper's Table 1 and Table 2 values as defaults.

Why the defaults the paper does not give are what they are: README, "Choices the paper leaves open".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pjm_control import estimators, tuning
from pjm_control.errors import ParameterError, TuningError
from pjm_control.excitation import EXCITATIONS, NullspaceExcitation
from pjm_control.excitation_budget import Budget
from pjm_control.fren import SHAPES, Fren, MembershipFunctions, centres_problem
from pjm_control.initialization import INIT_METHODS, PAPER_D0, InitSpec
from pjm_control.param_spec import MIN_SAMPLE_TIME_S, ParamSet, ParamSpec, param
from pjm_control.pose_init import TASKS, PoseInit

__all__ = ['CONTROLLER_NODE', 'YOUBOT_JOINT_NAMES', 'ControllerParams']

CONTROLLER_NODE = 'pjm_controller'
YOUBOT_JOINT_NAMES = ('base_x', 'base_y', 'base_yaw',
                      'arm_joint_1', 'arm_joint_2', 'arm_joint_3', 'arm_joint_4', 'arm_joint_5')
"""Movable joints of the youBot (the bundled model's too), in order: SE(2) base, then the 5 arm joints."""


@dataclass(frozen=True)
class ControllerParams(ParamSet):
    """Every parameter of the ``pjm_controller`` node (one immutable snapshot).

    Construction validates each field against its spec, the array lengths against the joint
    count, the J_hat(0) description (:class:`~pjm_control.initialization.InitSpec`) and the tuning
    bounds of the stability analysis (:mod:`pjm_control.tuning`); a violating configuration raises
    :class:`TuningError` unless ``allow_unsafe_tuning`` is set, in which case
    :meth:`tuning_violations` lists what to warn about. ``state_timeout`` and ``autostart`` are the
    node's only; the ROS-free controller ignores them.
    """

    node_name: ClassVar[str] = CONTROLLER_NODE

    sample_time: float = param(0.01, ParamSpec(
        'double', 'Sample time Ts of the control loop (not given in the paper)', 's',
        low=MIN_SAMPLE_TIME_S, high=1.0, equation='1'))
    joint_names: tuple[str, ...] = param(YOUBOT_JOINT_NAMES, ParamSpec(
        'string_array', 'Controlled joints, in the order of J_hat columns and of the command'))
    eta: tuple[float, ...] = param((0.5726, 0.5745, 0.1045), ParamSpec(
        'double_array', 'PJM step parameter per task axis (eta_x, eta_y, eta_z)', '',
        length=3, low=0.0, low_open=True, equation='4, 24; Table 2'))
    mu: float = param(1.0, ParamSpec(
        'double', 'PJM weight parameter mu > 0', '(rad/s)^2', low=0.0, low_open=True, equation='4, 24; Table 2'))
    xi: float = param(0.01, ParamSpec(
        'double', 'Damping factor of the pseudo-inverse (Table 2: 0.01; text after eq. 34: 0.1)',
        '', low=0.0, high=1.0, low_open=True, high_open=True, equation='12, 34; Table 2'))
    c1: float = param(0.7, ParamSpec(
        'double', 'FREN input weight C1 of e(k+1) (realised as e(k))', '', low=0.0, low_open=True,
        equation='27, A12; Table 2'))
    c2: float = param(0.5, ParamSpec(
        'double', 'FREN input weight C2 of e(k) (realised as e(k-1))', '', low=0.0, low_open=True,
        equation='27, A12; Table 2'))
    beta_x: tuple[float, ...] = param((1.0, 0.75, 0.5, 0.75, 1.0), ParamSpec(
        'double_array', 'FREN weights of axis x for NL, NS, ZE, PS, PL', '1/s', length=5, low=0.0, low_open=True,
        equation='29, A10; Table 1'))
    beta_y: tuple[float, ...] = param((1.0, 0.75, 0.5, 0.75, 1.0), ParamSpec(
        'double_array', 'FREN weights of axis y for NL, NS, ZE, PS, PL', '1/s', length=5, low=0.0, low_open=True,
        equation='29, A10; Table 1'))
    beta_z: tuple[float, ...] = param((1.0, 2.5, 5.0, 7.5, 8.16), ParamSpec(
        'double_array', 'FREN weights of axis z for NL, NS, ZE, PS, PL', '1/s', length=5, low=0.0, low_open=True,
        equation='29, A10; Table 1'))
    beta_bound: tuple[float, ...] = param((1.06, 1.0, 8.16), ParamSpec(
        'double_array', 'Upper bounds on beta per axis, read off Fig. A1', '1/s', length=3, low=0.0, low_open=True,
        equation='A10'))
    fren_shape: str = param('triangular', ParamSpec(
        'string', 'Membership function shape', choices=SHAPES, equation='28; Fig. 3'))
    fren_small: tuple[float, ...] = param((0.1, 0.1, 0.04), ParamSpec(
        'double_array', 'Centre of PS (= -centre of NS) per axis, in units of s', 'm', length=3,
        low=0.0, low_open=True, equation='28; Fig. 3'))
    fren_large: tuple[float, ...] = param((0.4, 0.4, 0.16), ParamSpec(
        'double_array', 'Centre of PL (= -centre of NL) per axis, > fren_small', 'm', length=3,
        low=0.0, low_open=True, equation='28; Fig. 3'))
    omega_sat: float = param(0.6, ParamSpec(
        'double', 'Per-joint velocity saturation', 'm/s or rad/s', low=0.0, low_open=True, equation='24; Sec. 2.2'))
    omega_0: float = param(0.2, ParamSpec(
        'double', 'First command omega(0), every joint but those with init_joint_axes none (0)', 'm/s or rad/s',
        equation='Sec. 4'))
    omega_source: str = param('measured', ParamSpec(
        'string', 'omega(k) fed to the PJM update: measured (q(k)-q(k-1))/Ts or the command',
        choices=('measured', 'commanded'), equation='1, 4'))
    init_method: str = param('paper', ParamSpec(
        'string', 'J_hat(0): generalized methodology, eq. (6) literally, or a baseline',
        choices=INIT_METHODS, equation='5-10'))
    init_joint_types: tuple[str, ...] = param(('prismatic', 'prismatic') + ('revolute',) * 6, ParamSpec(
        'string_array', 'prismatic or revolute, per joint', choices=('prismatic', 'revolute'),
        equation='Cor. 1 (i)'))
    init_joint_axes: tuple[str, ...] = param(('x', 'y', 'z', 'z', 'any', 'any', 'any', 'any'), ParamSpec(
        'string_array', 'Prismatic: task axis it moves (x, -y, ...); revolute: z (vertical) or any; either: none '
                        '(does not move the end effector: zero column)',
        choices=('x', 'y', 'z', '-x', '-y', '-z', 'any', 'none'), equation='6; Cor. 1 (i)'))
    init_b0: tuple[float, ...] = param((0.0,) * 8, ParamSpec(
        'double_array', 'J_hat(0) x-row entries of the revolute joints', 'm/rad', equation='7'))
    init_c0: tuple[float, ...] = param((0.0,) * 8, ParamSpec(
        'double_array', 'J_hat(0) y-row entries of the revolute joints', 'm/rad', equation='8'))
    init_d0: tuple[float, ...] = param((0.0, 0.0, 0.0) + PAPER_D0, ParamSpec(
        'double_array', 'J_hat(0) z-row entries of the revolute joints', 'm/rad', equation='9'))
    init_domain: tuple[float, ...] = param((-0.1, 0.1), ParamSpec(
        'double_array', 'Box D_i = [low, high] for the free entries of J_hat(0)', 'm/rad', length=2,
        equation='Cor. 1 (iii)'))
    jacobian_bound: float = param(2.0, ParamSpec(
        'double', 'D = {|J_ij| <= bound}, the domain of J_hat(k)', 'm/rad', low=0.0, low_open=True,
        equation='Cor. 1 (iv)'))
    init_seed: int = param(0, ParamSpec(
        'integer', 'Seed of the random baseline J_hat(0)', low=0))
    init_matrix: tuple[float, ...] = param((), ParamSpec(
        'double_array', 'J_hat(0) for init_method matrix, 3 x n row-major (6 x n for task pose)', 'm/rad'))
    excitation: str = param('none', ParamSpec(
        'string', 'Extra joint motion for identification: none (the paper) or nullspace, '
                  'omega = sat(omega_task + s N d) with N = I - J_hat_dagger J_hat', choices=EXCITATIONS,
        equation='4, 12'))
    excitation_amplitude: tuple[float, ...] = param((0.4,), ParamSpec(
        'double_array', 'Peak a_j of the multisine d_j before projection: one value for every joint, or one '
                        'per joint', 'm/s or rad/s', low=0.0))
    excitation_band: tuple[float, ...] = param((2.0, 8.0), ParamSpec(
        'double_array', 'Frequency band [low, high] of the multisine, high below the Nyquist 1 / (2 Ts)',
        'Hz', length=2, low=0.0, low_open=True))
    excitation_components: int = param(2, ParamSpec(
        'integer', 'Sines per joint; every frequency of every joint is distinct', low=1, high=16))
    excitation_seed: int = param(0, ParamSpec(
        'integer', 'Seed of the multisine frequencies and phases', low=0))
    excitation_duration: float = param(20.0, ParamSpec(
        'double', 'Sim time at which the excitation has faded out (0: never ends)', 's', low=0.0))
    excitation_fade: float = param(5.0, ParamSpec(
        'double', 'Length of the cosine fade-out that ends at excitation_duration (or starts at the '
                  'adaptive stop)', 's', low=0.0))
    excitation_task_share: float = param(0.3, ParamSpec(
        'double', 'Share rho of d kept outside the null space, omega_exc = s (N + rho (I - N)) d: it moves '
                  'the end effector a little, which the null space alone cannot do', '', low=0.0, high=1.0))
    excitation_stop_residual: float = param(0.0, ParamSpec(
        'double', 'Adaptive fade: start the fade-out once the low-passed ||nu - J_hat omega|| / ||omega|| '
                  'falls below this (0: off)', 'm/rad', low=0.0))
    excitation_residual_window: float = param(1.0, ParamSpec(
        'double', 'Time constant of the low-pass filter of the relative residual (adaptive fade)', 's',
        low=0.0, low_open=True))
    excitation_budget_rms: float = param(0.0, ParamSpec(
        'double', 'Budgeted excitation: largest RMS end-effector deviation per axis it may cause on the model '
                  'J_hat; with the peak budget or joint_acceleration_limits, scale and share are chosen every step '
                  '(doc/excitation.md; 0: no RMS bound)', 'm', low=0.0))
    excitation_budget_peak: float = param(0.0, ParamSpec(
        'double', 'Budgeted excitation: largest peak end-effector deviation per axis (0: no peak bound)', 'm',
        low=0.0))
    joint_acceleration_limits: tuple[float, ...] = param((), ParamSpec(
        'double_array', 'Acceleration limit per joint (joint_names order) that a budgeted excitation keeps its '
                        'commands within, e.g. the plant\'s ramp (empty: none; the controller limits nothing else)',
        'm/s^2 or rad/s^2', low=0.0, low_open=True))
    estimator: str = param('pjm', ParamSpec(
        'string', 'Online Jacobian estimator: pjm (the paper, eq. 4), broyden (rank-one secant), rls '
                  '(recursive least squares with forgetting) or kalman (random-walk Kalman filter)',
        choices=estimators.ESTIMATORS, equation='4'))
    broyden_step: float = param(0.5, ParamSpec(
        'double', 'Broyden step alpha: the residual along omega shrinks by 1 - alpha per update', '',
        low=0.0, high=2.0, low_open=True, high_open=True))
    broyden_min_speed: float = param(1e-3, ParamSpec(
        'double', 'Broyden: intervals with ||omega|| below this leave J_hat unchanged', 'm/s or rad/s',
        low=0.0, low_open=True))
    rls_forgetting: float = param(0.995, ParamSpec(
        'double', 'RLS forgetting factor lambda (1: no forgetting)', '', low=0.0, high=1.0, low_open=True))
    rls_initial_covariance: float = param(10.0, ParamSpec(
        'double', 'RLS initial covariance P(0) = p0 I', '(s/rad)^2', low=0.0, low_open=True))
    rls_covariance_bound: float = param(10.0, ParamSpec(
        'double', 'RLS anti-windup: largest trace(P) / n, at least rls_initial_covariance (0: unbounded)',
        '(s/rad)^2', low=0.0))
    kalman_process_noise: float = param(1e-6, ParamSpec(
        'double', 'Kalman: variance q of each Jacobian entry\'s random-walk step per sample', '(m/rad)^2',
        low=0.0))
    kalman_measurement_noise: float = param(1e-4, ParamSpec(
        'double', 'Kalman: variance r of each component of the measured nu', '(m/s)^2', low=0.0, low_open=True))
    kalman_initial_covariance: float = param(1.0, ParamSpec(
        'double', 'Kalman: variance p0 of each entry of J_hat(0)', '(m/rad)^2', low=0.0, low_open=True))
    task: str = param('position', ParamSpec(
        'string', 'Task vector: position (the paper, m = 3) or pose (position and world-frame rotation vector, '
                  'm = 6; doc/pose.md)', choices=TASKS, equation='26; Sec. 5'))
    eta_orientation: tuple[float, ...] = param((0.5, 0.5, 0.5), ParamSpec(
        'double_array', 'task pose: PJM step parameter of the orientation rows (eta_rx, eta_ry, eta_rz)', '',
        length=3, low=0.0, low_open=True, equation='4, 24'))
    beta_rx: tuple[float, ...] = param((1.0, 0.75, 0.5, 0.75, 1.0), ParamSpec(
        'double_array', 'task pose: FREN weights of the x rotation axis for NL, NS, ZE, PS, PL', '1/s', length=5,
        low=0.0, low_open=True, equation='29, A10'))
    beta_ry: tuple[float, ...] = param((1.0, 0.75, 0.5, 0.75, 1.0), ParamSpec(
        'double_array', 'task pose: FREN weights of the y rotation axis for NL, NS, ZE, PS, PL', '1/s', length=5,
        low=0.0, low_open=True, equation='29, A10'))
    beta_rz: tuple[float, ...] = param((1.0, 0.75, 0.5, 0.75, 1.0), ParamSpec(
        'double_array', 'task pose: FREN weights of the z rotation axis for NL, NS, ZE, PS, PL', '1/s', length=5,
        low=0.0, low_open=True, equation='29, A10'))
    beta_bound_orientation: tuple[float, ...] = param((2.0, 2.0, 2.0), ParamSpec(
        'double_array', 'task pose: upper bounds on beta per rotation axis (no Fig. A1 for them: K_s < 2 of A14)',
        '1/s', length=3, low=0.0, low_open=True, equation='A10, A14'))
    fren_small_orientation: tuple[float, ...] = param((0.1, 0.1, 0.1), ParamSpec(
        'double_array', 'task pose: centre of PS (= -centre of NS) per rotation axis, in units of s', 'rad',
        length=3, low=0.0, low_open=True, equation='28'))
    fren_large_orientation: tuple[float, ...] = param((0.4, 0.4, 0.4), ParamSpec(
        'double_array', 'task pose: centre of PL (= -centre of NL) per rotation axis, > fren_small_orientation',
        'rad', length=3, low=0.0, low_open=True, equation='28'))
    init_angular_axes: tuple[float, ...] = param((), ParamSpec(
        'double_array', 'task pose: world-frame rotation axis at q0 of each joint, x, y, z joint by joint (3 n '
                        'values, normalised): the orientation column of J_hat(0); 0, 0, 0 for prismatic joints '
                        '(empty: 0, 0, 1 for vertical-axis revolute joints, 0, 0, 0 for prismatic ones)', '',
        equation='Cor. 1 (i)'))
    allow_unsafe_tuning: bool = param(False, ParamSpec(
        'bool', 'Run even when a tuning bound of the stability analysis is violated (warns)'))
    state_timeout: float = param(0.5, ParamSpec(
        'double', 'pjm_controller node: wall time without a control step after which zero velocity is '
                  'commanded', 's', low=0.0, low_open=True))
    autostart: bool = param(False, ParamSpec(
        'bool', 'pjm_controller node: configure and activate the lifecycle node at start-up'))

    def validate(self) -> None:
        """Lengths against ``joint_names``, the FREN centres, J_hat(0)'s description, the tuning bounds."""
        n = len(self.joint_names)
        if n == 0:
            raise ParameterError('joint_names', 'give at least one joint')
        if len(self.init_joint_types) != n:
            raise ParameterError('init_joint_types', f'expected {n} values (one per joint in joint_names), '
                                                     f'got {len(self.init_joint_types)}')
        m = self.task_rows
        if self.init_matrix and len(self.init_matrix) != m * n:
            raise ParameterError('init_matrix', f'expected {m} x {n} = {m * n} values'
                                                f'{" (task pose)" if m == 6 else ""}, got {len(self.init_matrix)}')
        if self.init_method == 'matrix' and not self.init_matrix:
            raise ParameterError('init_matrix', 'init_method matrix needs init_matrix')
        for i, axis in enumerate('xyz'):
            problem = centres_problem(self.fren_small[i], self.fren_large[i])
            if problem:
                raise ParameterError(f'fren_small[{i}]', f'{problem}; large is fren_large[{i}] (axis {axis})')
        self.init_spec()  # validates the description
        if self.task == 'pose':
            self.pose_init()  # validates the orientation block's description
            for i, axis in enumerate('xyz'):
                problem = centres_problem(self.fren_small_orientation[i], self.fren_large_orientation[i])
                if problem:
                    raise ParameterError(f'fren_small_orientation[{i}]', f'{problem}; large is '
                                                                         f'fren_large_orientation[{i}] (axis r{axis})')
        self._validate_excitation(n)
        if 0.0 < self.rls_covariance_bound < self.rls_initial_covariance:
            raise ParameterError('rls_covariance_bound', f'{self.rls_covariance_bound!r} must be 0 (unbounded) or '
                                                         f'at least rls_initial_covariance = '
                                                         f'{self.rls_initial_covariance!r}')
        violations = self.tuning_violations()
        if violations and not self.allow_unsafe_tuning:
            raise violations[0]

    def _validate_excitation(self, n: int) -> None:
        if len(self.excitation_amplitude) not in (1, n):
            raise ParameterError('excitation_amplitude', f'expected 1 value (every joint) or {n} (one per joint '
                                                         f'in joint_names), got {len(self.excitation_amplitude)}')
        low, high = self.excitation_band
        nyquist = 0.5 / self.sample_time
        if self.excitation != 'none' and not low < high < nyquist:
            raise ParameterError('excitation_band', f'{[low, high]} must satisfy 0 < low < high < '
                                                    f'1 / (2 sample_time) = {nyquist:g} Hz')
        if self.joint_acceleration_limits and len(self.joint_acceleration_limits) != n:
            raise ParameterError('joint_acceleration_limits', f'has {len(self.joint_acceleration_limits)} values for '
                                                              f'{n} joint_names: give one per joint, or none')
        if 0.0 < self.excitation_budget_peak < self.excitation_budget_rms:
            raise ParameterError('excitation_budget_peak', f'{self.excitation_budget_peak!r} is below '
                                                           f'excitation_budget_rms = {self.excitation_budget_rms!r}'
                                                           f': a peak is at least the RMS; give 0 or more')
        if self.excitation_duration > 0.0 and self.excitation_fade > self.excitation_duration:
            raise ParameterError('excitation_fade', f'{self.excitation_fade!r} must be at most '
                                                    f'excitation_duration = {self.excitation_duration!r}')

    # --- derived views -------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of controlled joints n."""
        return len(self.joint_names)

    def betas(self) -> tuple[tuple[float, ...], ...]:
        """beta per axis (x, y, z)."""
        return (self.beta_x, self.beta_y, self.beta_z)

    def frens(self) -> tuple[Fren, Fren, Fren]:
        """The three per-axis FRENs, eqs. (28)-(29)."""
        return (self._fren(0), self._fren(1), self._fren(2))

    def _fren(self, axis: int) -> Fren:
        b0, b1, b2, b3, b4 = self.betas()[axis]  # five values: the beta specs have length 5
        mf = MembershipFunctions(self.fren_small[axis], self.fren_large[axis], self.fren_shape)
        return Fren((b0, b1, b2, b3, b4), mf)

    def init_spec(self) -> InitSpec:
        """The joint description of J_hat(0)."""
        return InitSpec(self.init_joint_types, self.init_joint_axes, self.init_b0, self.init_c0, self.init_d0,
                        (self.init_domain[0], self.init_domain[1]), self.jacobian_bound)

    def init_matrix_array(self) -> np.ndarray | None:
        """init_matrix as a 3 x n array (6 x n for task pose), or None."""
        return np.array(self.init_matrix).reshape(self.task_rows, self.n_joints) if self.init_matrix else None

    # --- task pose (doc/pose.md) ----------------------------------------------------------
    @property
    def task_rows(self) -> int:
        """m: 3 for task position, 6 for task pose."""
        return 6 if self.task == 'pose' else 3

    def pose_init(self) -> PoseInit:
        """The description of J_hat(0)'s orientation block (raises ParameterError if incomplete)."""
        return PoseInit.from_spec(self.init_spec(), self.init_angular_axes)

    def orientation_betas(self) -> tuple[tuple[float, ...], ...]:
        """beta per rotation axis (rx, ry, rz)."""
        return (self.beta_rx, self.beta_ry, self.beta_rz)

    def orientation_frens(self) -> tuple[Fren, Fren, Fren]:
        """The three FRENs of the orientation rows, eqs. (28)-(29)."""
        out = []
        for axis, betas in enumerate(self.orientation_betas()):
            b0, b1, b2, b3, b4 = betas
            mf = MembershipFunctions(self.fren_small_orientation[axis], self.fren_large_orientation[axis],
                                     self.fren_shape)
            out.append(Fren((b0, b1, b2, b3, b4), mf))
        return (out[0], out[1], out[2])

    def excitation_term(self) -> NullspaceExcitation | None:
        """The excitation of the command (None for ``excitation: none``)."""
        if self.excitation == 'none':
            return None
        amp = self.excitation_amplitude * (self.n_joints if len(self.excitation_amplitude) == 1 else 1)
        band = (self.excitation_band[0], self.excitation_band[1])
        return NullspaceExcitation(
            amplitude=np.array(amp), components=self.excitation_components, band=band,
            seed=self.excitation_seed, sample_time=self.sample_time, duration=self.excitation_duration,
            fade=self.excitation_fade, stop_residual=self.excitation_stop_residual,
            residual_window=self.excitation_residual_window, omega_sat=self.omega_sat, xi=self.xi,
            task_share=self.excitation_task_share, budget=self.excitation_budget())

    def excitation_budget(self) -> Budget | None:
        """The excitation's disturbance budget, or None when no budget parameter is set."""
        acc = self.joint_acceleration_limits
        if not (self.excitation_budget_rms > 0.0 or self.excitation_budget_peak > 0.0 or acc):
            return None
        return Budget(self.excitation_budget_rms, self.excitation_budget_peak, np.array(acc) if acc else None)

    def jacobian_estimator(self) -> estimators.JacobianEstimator:
        """The online Jacobian estimator ``estimator`` with its settings (:mod:`pjm_control.estimators`)."""
        eta = self.eta + self.eta_orientation if self.task == 'pose' else self.eta
        return estimators.create(
            self.estimator, n_joints=self.n_joints, eta=eta, mu=self.mu, broyden_step=self.broyden_step,
            broyden_min_speed=self.broyden_min_speed, rls_forgetting=self.rls_forgetting,
            rls_initial_covariance=self.rls_initial_covariance, rls_covariance_bound=self.rls_covariance_bound,
            kalman_process_noise=self.kalman_process_noise, kalman_measurement_noise=self.kalman_measurement_noise,
            kalman_initial_covariance=self.kalman_initial_covariance)

    def tuning_violations(self) -> list[TuningError]:
        """Every violated tuning bound, :func:`pjm_control.tuning.check`."""
        return tuning.check(self)
