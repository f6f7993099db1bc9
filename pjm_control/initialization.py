"""Generalized initialization of J_hat(0), Section 2.1, eqs. (5)-(10) and Corollary 1.

The methodology as code: a joint description (which joints are prismatic and which task axis
each moves; which are revolute, and which of those turn about the vertical axis) plus the
"minimum change" rows b0, c0 (eqs. 7-8) and the z-row d0 (eq. 9) build J_hat(0) column by
column:

* a prismatic joint along task axis a contributes the unit vector e_a (the holonomic
  constraint of the omnidirectional platform, a0 of eq. 6);
* a revolute joint j contributes (b0_j, c0_j, d0_j);
* a joint of either type with axis ``none`` does not move the end effector (a passive joint, a
  gripper finger, a joint beyond the end-effector link): its column is zero, the same kinematic
  knowledge criterion (i) checks for a prismatic joint's unit column. A zero column leaves the
  rank of J_hat(0) that of the other columns, so criterion (ii) asks them to span the task
  space. In the PJM update (eq. 4) the column of joint j changes by
  eta r omega_j / (mu + ||omega||^2), r the residual: while the joint does not move it stays zero,
  and the damped pseudo-inverse (eq. 34) of a zero column commands it zero. The controller
  therefore starts such a joint at omega(0) = 0 instead of omega_0 (:mod:`pjm_control.controller`):
  it is never commanded and its column stays zero (up to the ~1e-16 m or rad
  a joint commanded zero velocity moves in the plant). (With omega_0 it would move for one
  step, the update at k = 1 would write that interval's residual into its column, and from then
  on it would be commanded like any other joint.)

Joint-order convention. Eq. (6) puts its ones off the diagonal: the x row of J_hat(0) is driven by
the second joint and the y row by the first. That is the kinematics of a platform whose joints are
ordered (y, x, yaw) -- or, equally, of task coordinates listed as (y, x, z). This package orders the
joints (base_x, base_y, base_yaw, arm_joint_1..5) with base_x prismatic along world x, so the same
holonomic constraint reads a0 = diag(1, 1, 0). :func:`paper_literal_jacobian` keeps the printed
matrix; under our convention it fails criterion (i), which the validator reports.

Joints are numbered from 1 in messages, as omega_1..omega_n in the paper and the figures; parameter
keys keep their 0-based list index (``init_b0[0]`` is joint 1).

Eq. (10) itself is missing from the paper's text; from (5)-(9) it is
``[[a0 | b0], [a0 | c0], [a0 | d0]]`` row by row, i.e. ``[[1,0,0, 0..0], [0,1,0, 0..0],
[0,0,0, d0]]`` in our order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pjm_control.errors import ParameterError, RankDeficientError
from pjm_control.law import damped_pinv

__all__ = [
    'INIT_METHODS',
    'NO_AXIS',
    'PAPER_D0',
    'P0_MAX',
    'Criterion',
    'InitReport',
    'InitSpec',
    'P0Condition',
    'build_initial_jacobian',
    'initial_jacobian',
    'p0_condition',
    'paper_literal_jacobian',
    'random_jacobian',
    'validate_initial_jacobian',
    'youbot_init_spec',
]

FloatArray = NDArray[np.float64]

PAPER_D0 = (-0.06, -0.05, -0.03, 0.02, 0.03)
"""d0 of eq. (9): z-row entries of the five arm joints."""

INIT_METHODS = ('paper', 'paper_literal', 'zero', 'random', 'matrix')
NO_AXIS = 'none'
"""Axis of a joint that does not move the end effector (zero column), prismatic or revolute."""
PRISMATIC_AXES = ('x', 'y', 'z', '-x', '-y', '-z', NO_AXIS)
REVOLUTE_AXES = ('z', 'any', NO_AXIS)
_EXACT = 1e-12


@dataclass(frozen=True)
class InitSpec:
    """Joint description for the generalized J_hat(0) of a 3-D position task.

    Attributes:
        joint_types: ``'prismatic'`` or ``'revolute'`` per joint.
        joint_axes: Prismatic: the task axis it moves (``'x'``, ``'-y'``...). Revolute: ``'z'`` if it
            turns about the vertical axis (it cannot change the end-effector height), else ``'any'``.
            Either type: ``'none'`` if it does not move the end effector (zero column).
        b0: x-row entries per joint (eq. 7); only revolute entries are used, prismatic and ``none``
            ones must be 0.
        c0: y-row entries per joint (eq. 8).
        d0: z-row entries per joint (eq. 9).
        domain: The box D_i = [low, high] the free (revolute) entries of J_hat(0) must lie in
            (criterion iii).
        jacobian_bound: ``D = {J : |J_ij| <= jacobian_bound}``, the domain of every J_hat(k)
            (criterion iv); it plays the role of the Lipschitz constant L of Assumption 1.
    """

    joint_types: tuple[str, ...]
    joint_axes: tuple[str, ...]
    b0: tuple[float, ...]
    c0: tuple[float, ...]
    d0: tuple[float, ...]
    domain: tuple[float, float] = (-0.1, 0.1)
    jacobian_bound: float = 2.0

    def __post_init__(self) -> None:
        """Validate the description; errors name the :class:`~pjm_control.controller_params.ControllerParams`
        key (``init_`` + the field, e.g. ``init_joint_axes[4]``), the value and the fix."""
        n = len(self.joint_types)
        for name in ('joint_axes', 'b0', 'c0', 'd0'):
            if len(getattr(self, name)) != n:
                raise ParameterError(f'init_{name}', f'expected {n} values (one per joint), '
                                                     f'got {len(getattr(self, name))}')
        for j, (kind, axis) in enumerate(zip(self.joint_types, self.joint_axes)):
            self._check_joint(j, kind, axis)
        lo, hi = self.domain
        if not lo < hi:
            raise ParameterError('init_domain', f'[{lo!r}, {hi!r}]: need low < high')

    def _check_joint(self, j: int, kind: str, axis: str) -> None:
        if kind not in ('prismatic', 'revolute'):
            raise ParameterError(f'init_joint_types[{j}]', f'{kind!r}: use prismatic or revolute')
        if kind == 'revolute' and axis not in REVOLUTE_AXES:
            raise ParameterError(f'init_joint_axes[{j}]', f'{axis!r} for revolute joint {j + 1}: use z '
                                                          f'(it turns about the vertical), any, or none (it does '
                                                          f'not move the end effector)')
        if kind == 'prismatic' and axis not in PRISMATIC_AXES:
            moved = ', '.join(a for a in PRISMATIC_AXES if a != NO_AXIS)
            raise ParameterError(f'init_joint_axes[{j}]', f'{axis!r} for prismatic joint {j + 1}: give the task '
                                                          f'axis it moves ({moved}), or none if it does not move '
                                                          f'the end effector')
        for name in ('b0', 'c0', 'd0'):
            value = getattr(self, name)[j]
            if axis == NO_AXIS and value != 0.0:
                raise ParameterError(f'init_{name}[{j}]', f'{value!r} for joint {j + 1} with axis none: it does '
                                                          f'not move the end effector, its column is zero, set 0.0')
            if kind == 'prismatic' and value != 0.0:
                raise ParameterError(f'init_{name}[{j}]', f'{value!r} for prismatic joint {j + 1}: its column '
                                                          f'is its unit axis (eq. 6), set 0.0')

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_types)


def youbot_init_spec() -> InitSpec:
    """The paper's description of the youBot in this package's joint order.

    base_x, base_y prismatic along x and y; base_yaw and arm_joint_1 turn about the vertical axis;
    arm_joint_2..5 are unconstrained; b0 = c0 = 0 (eqs. 7-8), d0 of eq. (9) on the arm joints.
    """
    return InitSpec(
        joint_types=('prismatic', 'prismatic') + ('revolute',) * 6,
        joint_axes=('x', 'y', 'z', 'z', 'any', 'any', 'any', 'any'),
        b0=(0.0,) * 8,
        c0=(0.0,) * 8,
        d0=(0.0, 0.0, 0.0) + PAPER_D0,
    )


def _unit(axis: str) -> FloatArray:
    col = np.zeros(3)
    col['xyz'.index(axis[-1])] = -1.0 if axis.startswith('-') else 1.0
    return col


def build_initial_jacobian(spec: InitSpec) -> FloatArray:
    """Assemble J_hat(0) column by column from the joint description, eqs. (5)-(10)."""
    J = np.zeros((3, spec.n))
    for j, (kind, axis) in enumerate(zip(spec.joint_types, spec.joint_axes)):
        if axis == NO_AXIS:
            continue  # does not move the end effector: zero column
        J[:, j] = _unit(axis) if kind == 'prismatic' else (spec.b0[j], spec.c0[j], spec.d0[j])
    return J


def paper_literal_jacobian() -> FloatArray:
    """Eqs. (5)-(9) exactly as printed: a0 with its ones off the diagonal (3 x 8)."""
    a0 = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    arm = np.vstack([np.zeros(5), np.zeros(5), np.array(PAPER_D0)])
    return np.hstack([a0, arm])


def random_jacobian(m: int, n: int, *, seed: int, domain: tuple[float, float]) -> FloatArray:
    """Seeded uniform baseline in the box ``domain`` (the paper: it loses repeatability)."""
    return np.random.default_rng(seed).uniform(domain[0], domain[1], size=(m, n))


@dataclass(frozen=True)
class Criterion:
    """One criterion of Corollary 1 and whether it holds."""

    name: str
    holds: bool
    reason: str


@dataclass(frozen=True)
class InitReport:
    """Result of :func:`validate_initial_jacobian`.

    Attributes:
        criteria: Criteria (i)-(iv) in order.
        rank: Numerical rank sigma(J_hat(0)).
        singular_values: Singular values of J_hat(0), descending.
    """

    criteria: tuple[Criterion, ...]
    rank: int
    singular_values: tuple[float, ...] = field(default=())

    @property
    def all_hold(self) -> bool:
        """True when every criterion holds."""
        return all(c.holds for c in self.criteria)

    @property
    def full_rank(self) -> bool:
        """Criterion (ii)."""
        return self.criteria[1].holds

    def failures(self) -> list[Criterion]:
        """The criteria that do not hold."""
        return [c for c in self.criteria if not c.holds]

    def summary(self) -> str:
        """One line per criterion."""
        return '\n'.join(f"({c.name}) {'holds' if c.holds else 'FAILS'}: {c.reason}"
                         for c in self.criteria)


def _check_constraints(J: FloatArray, spec: InitSpec) -> Criterion:
    problems = []
    for j, (kind, axis) in enumerate(zip(spec.joint_types, spec.joint_axes)):
        col = J[:, j]
        if axis == NO_AXIS:
            if not np.allclose(col, 0.0, rtol=0.0, atol=_EXACT):
                problems.append(f'{kind} joint {j + 1} does not move the end effector (axis none), so its '
                                f'column must be zero, got {col.tolist()}')
            continue
        if kind == 'prismatic' and not np.allclose(col, _unit(axis), rtol=0.0, atol=_EXACT):
            problems.append(f'prismatic joint {j + 1} moves task axis {axis}, so its column must be '
                            f'{_unit(axis).tolist()}, got {col.tolist()}')
        if kind == 'revolute' and axis == 'z' and abs(col[2]) > _EXACT:
            problems.append(f'revolute joint {j + 1} turns about the vertical axis and cannot change '
                            f'the height: its z entry should be 0, got {col[2]:g}')
    if problems:
        return Criterion('i', False, '; '.join(problems))
    held = []
    if any(kind == 'prismatic' and axis != NO_AXIS for kind, axis in zip(spec.joint_types, spec.joint_axes)):
        held.append('prismatic columns are their unit axes')
    if NO_AXIS in spec.joint_axes:
        held.append('joints that do not move the end effector have zero columns')
    if any(kind == 'revolute' and axis == 'z' for kind, axis in zip(spec.joint_types, spec.joint_axes)):
        held.append('vertical-axis joints leave z unchanged')
    return Criterion('i', True, ', '.join(held) if held else
                     'no prismatic or vertical-axis joint, so no kinematic constraint to check')


def validate_initial_jacobian(J: FloatArray, spec: InitSpec) -> InitReport:
    """Check J_hat(0) against criteria (i)-(iv) of Corollary 1.

    (i) kinematic constraints (see :func:`_check_constraints`); (ii) full row rank
    sigma(J_hat(0)) = m (a zero column of an axis-``none`` joint adds nothing: the other columns
    must span the task space); (iii) every revolute entry lies in the box D_i = ``spec.domain``
    (the zero column of an axis-``none`` joint is fixed by (i), not free);
    (iv) D_i is inside D (``|low|, |high| <= jacobian_bound``) and J_hat(0) itself is in D.
    """
    m = J.shape[0]
    sv = np.linalg.svd(J, compute_uv=False)
    tol = max(J.shape) * np.finfo(float).eps * (sv[0] if sv.size and sv[0] > 0 else 1.0)
    rank = int(np.sum(sv > tol))
    rank_c = Criterion('ii', rank == m, f'rank {rank} of {m}, smallest singular value {sv[-1]:.3g}'
                       + ('' if rank == m else ': J_hat(0) must have full row rank'))
    lo, hi = spec.domain
    rev = [j for j, (kind, axis) in enumerate(zip(spec.joint_types, spec.joint_axes))
           if kind == 'revolute' and axis != NO_AXIS]
    free = J[:, rev]
    outside = [(i, rev[c], float(free[i, c])) for i, c in zip(*np.nonzero((free < lo) | (free > hi)))]
    dom_c = Criterion('iii', not outside,
                      f'revolute entries inside D_i = [{lo:g}, {hi:g}]' if not outside else
                      f'entries outside D_i = [{lo:g}, {hi:g}]: '
                      + ', '.join(f'{"xyz"[i]} entry of joint {j + 1} = {v:g}' for i, j, v in outside))
    bound = spec.jacobian_bound
    inside = max(abs(lo), abs(hi)) <= bound and float(np.max(np.abs(J), initial=0.0)) <= bound
    sub_c = Criterion('iv', inside, f'D_i and J_hat(0) inside D = {{|J_ij| <= {bound:g}}}' if inside
                      else f'D_i = [{lo:g}, {hi:g}] or J_hat(0) leaves D = {{|J_ij| <= {bound:g}}}')
    return InitReport((_check_constraints(J, spec), rank_c, dom_c, sub_c), rank,
                      tuple(float(v) for v in sv))


def initial_jacobian(method: str, spec: InitSpec, *, seed: int = 0,
                     matrix: FloatArray | None = None) -> tuple[FloatArray, InitReport]:
    """J_hat(0) by ``method`` and its validation report.

    Methods: ``paper`` (the methodology above), ``paper_literal`` (eq. 6 as printed, youBot only),
    ``zero`` and ``random`` (the paper's baselines), ``matrix`` (a given matrix, e.g. the true
    Jacobian at q0 for comparison).

    Raises:
        RankDeficientError: criterion (ii) fails for any method but ``zero``, which is rank 0 by
            construction and accepted only as the paper's comparison baseline.
        ValueError: unknown method or a matrix of the wrong shape.
    """
    if method == 'paper':
        J = build_initial_jacobian(spec)
    elif method == 'paper_literal':
        if spec.n != 8:
            raise ValueError('init_method paper_literal is the youBot matrix of eq. (6)-(9): 8 joints')
        J = paper_literal_jacobian()
    elif method == 'zero':
        J = np.zeros((3, spec.n))
    elif method == 'random':
        J = random_jacobian(3, spec.n, seed=seed, domain=spec.domain)
    elif method == 'matrix':
        if matrix is None or np.shape(matrix) != (3, spec.n):
            raise ValueError(f'init_method matrix needs init_matrix with 3 x {spec.n} = '
                             f'{3 * spec.n} values, row-major')
        J = np.array(matrix, dtype=np.float64)
    else:
        raise ValueError(f'init_method {method!r}: use one of {INIT_METHODS}')
    report = validate_initial_jacobian(J, spec)
    if not report.full_rank and method != 'zero':
        raise RankDeficientError(f'J_hat(0) from init_method {method!r} is rank deficient '
                                 f'(criterion ii): {report.criteria[1].reason}. Give the revolute '
                                 f'joints non-zero d0 (eq. 9) or describe the prismatic axes; joints with '
                                 f'axis none add nothing to the rank.')
    return J, report


P0_MAX = 1.85
"""P_k^max of eq. (11): the upper value of ||I - J* J_hat^+|| the paper obtained by simulation."""


@dataclass(frozen=True)
class P0Condition:
    """The paper's P_0 = J*(q0) J_hat(0)^+ (eq. 11 / A6) for one J_hat(0).

    Attributes:
        eigenvalues: Eigenvalues of P_0 (complex in general: P_0 is not symmetric).
        min_real_eigenvalue: Smallest real part of them.
        min_symmetric_eigenvalue: Smallest eigenvalue of (P_0 + P_0^T)/2; P_0 is positive
            definite (x^T P_0 x > 0 for every x != 0, what (A6) asks) iff it is > 0.
        deviation: ||I - P_0||_2, the quantity eq. (11) bounds by P_k^max.
    """

    eigenvalues: tuple[complex, ...]
    min_real_eigenvalue: float
    min_symmetric_eigenvalue: float
    deviation: float

    @property
    def positive_definite(self) -> bool:
        """(A6): x^T P_0 x > 0 for every x != 0."""
        return self.min_symmetric_eigenvalue > 0.0

    @property
    def within_eq11(self) -> bool:
        """Eq. (11) at k = 0: ||I - P_0|| <= :data:`P0_MAX`."""
        return self.deviation <= P0_MAX


def p0_condition(J_true: FloatArray, J_hat0: FloatArray, *, xi: float) -> P0Condition:
    """P_0 = J*(q0) J_hat(0)^+ with the damped pseudo-inverse of eq. (12) and its tests (eq. 11, A6).

    Args:
        J_true: The plant's Jacobian J*(q0), m x n.
        J_hat0: The initial estimate J_hat(0), m x n.
        xi: Damping factor of eq. (12).
    """
    P = np.asarray(J_true, dtype=np.float64) @ damped_pinv(np.asarray(J_hat0, dtype=np.float64), xi)
    eig = np.linalg.eigvals(P)
    sym = np.linalg.eigvalsh(0.5 * (P + P.T))
    deviation = float(np.linalg.norm(np.eye(P.shape[0]) - P, 2))
    return P0Condition(tuple(complex(v) for v in eig), float(np.min(eig.real)), float(sym[0]), deviation)
