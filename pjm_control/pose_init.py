"""J_hat(0) of the full-pose task (m = 6): the orientation block in the spirit of Corollary 1.

The position rows are :mod:`pjm_control.initialization`'s, unchanged. The orientation rows relate
joint velocities to the end effector's world-frame angular velocity. What the robot's kinematics
says about them without a model (criterion i):

* a prismatic joint does not rotate the end effector: its angular column is zero;
* a revolute joint rotates it about the joint axis at the joint's rate: its angular column is the
  unit axis in the world frame, at q0 (``init_angular_axes``, three values per joint, normalised here;
  the robot's description gives them without any Jacobian model);
* a joint with ``init_joint_axes`` none does not move the end-effector point (zero position
  column); a revolute one may still rotate it (a flange roll: give its axis) or not (0, 0, 0).

``init_angular_axes`` may be left empty when every revolute joint turns about the vertical
(``init_joint_axes`` z: angular column e_z); a revolute joint described as ``any`` needs its axis
given. Criterion (ii) asks the 6 x n J_hat(0) for rank 6; (iii) the box D_i holds for the free
(position) entries only, the unit axes being fixed by (i); (iv) every entry within the bound of D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pjm_control.errors import ParameterError, RankDeficientError
from pjm_control.initialization import (
    NO_AXIS,
    Criterion,
    InitReport,
    InitSpec,
    initial_jacobian,
    random_jacobian,
    validate_initial_jacobian,
)

__all__ = ['TASKS', 'PoseInit', 'pose_initial_jacobian', 'validate_pose_jacobian']

FloatArray = NDArray[np.float64]

TASKS = ('position', 'pose')
"""Names of ``pjm_controller.task``: the paper's 3-row position task (default) or the 6-row pose task."""
_EXACT = 1e-9


@dataclass(frozen=True)
class PoseInit:
    """The joint description of J_hat(0) for task pose: the position description and each joint's
    world-frame rotation axis at q0.

    Attributes:
        spec: The position rows' description (:class:`~pjm_control.initialization.InitSpec`).
        angular_axes: Per joint, the unit rotation axis (revolute) or zero (prismatic, non-rotating).
    """

    spec: InitSpec
    angular_axes: tuple[tuple[float, float, float], ...]

    @classmethod
    def from_spec(cls, spec: InitSpec, axes: tuple[float, ...]) -> PoseInit:
        """Resolve ``init_angular_axes`` (3 values per joint; empty: derived where the description allows it).

        Raises:
            ParameterError: naming ``init_angular_axes``, the joint, the value and the fix.
        """
        if axes and len(axes) != 3 * spec.n:
            raise ParameterError('init_angular_axes', f'expected 3 x {spec.n} = {3 * spec.n} values (x, y, z of '
                                                      f'each joint\'s axis, joint by joint), got {len(axes)}')
        out = []
        for j, (kind, axis) in enumerate(zip(spec.joint_types, spec.joint_axes)):
            given = (float(axes[3 * j]), float(axes[3 * j + 1]), float(axes[3 * j + 2])) if axes else None
            out.append(_resolve(j, kind, axis, given))
        return cls(spec, tuple(out))

    def angular_block(self) -> FloatArray:
        """The 3 x n orientation rows: unit axes of the revolute joints, zero elsewhere."""
        return np.array(self.angular_axes, dtype=np.float64).reshape(self.spec.n, 3).T.copy()


def _resolve(j: int, kind: str, axis: str, given: tuple[float, float, float] | None) -> tuple[float, float, float]:
    key = f'init_angular_axes[{3 * j}:{3 * j + 3}]'
    zero = (0.0, 0.0, 0.0)
    if given is None:
        if kind == 'prismatic' or axis == NO_AXIS:
            return zero
        if axis == 'z':
            return (0.0, 0.0, 1.0)
        raise ParameterError('init_angular_axes', f'joint {j + 1} is revolute with init_joint_axes any: task pose '
                                                  f'needs each joint\'s world-frame rotation axis at q0; give 3 '
                                                  f'values per joint (0, 0, 0 for prismatic ones)')
    norm = math.sqrt(sum(v * v for v in given))
    if kind == 'prismatic':
        if norm != 0.0:
            raise ParameterError(key, f'{list(given)} for prismatic joint {j + 1}: it does not rotate the end '
                                      f'effector, set 0, 0, 0')
        return zero
    if norm == 0.0:
        if axis == NO_AXIS:
            return zero  # a revolute joint that moves nothing of the end effector
        raise ParameterError(key, f'zero axis for revolute joint {j + 1}: it rotates the end effector about its '
                                  f'axis; give that axis (world frame, at q0)')
    unit = (given[0] / norm, given[1] / norm, given[2] / norm)
    if axis == 'z' and abs(abs(unit[2]) - 1.0) > _EXACT:
        raise ParameterError(key, f'{list(given)} for joint {j + 1}, which init_joint_axes says turns about the '
                                  f'vertical: use 0, 0, 1 or 0, 0, -1')
    return unit


def pose_initial_jacobian(method: str, init: PoseInit, *, seed: int = 0,
                          matrix: FloatArray | None = None) -> tuple[FloatArray, InitReport]:
    """The 6 x n J_hat(0) by ``method`` and its validation report.

    ``paper`` and ``paper_literal``: the position rows of :func:`~pjm_control.initialization.initial_jacobian`
    over :meth:`PoseInit.angular_block`; ``zero``, ``random``: 6 x n baselines; ``matrix``: a given 6 x n.

    Raises:
        RankDeficientError: rank below 6 (criterion ii), for any method but ``zero``.
        ValueError: unknown method or a matrix of the wrong shape.
    """
    n = init.spec.n
    if method in ('paper', 'paper_literal'):
        position, _ = initial_jacobian(method, init.spec)
        J = np.vstack([position, init.angular_block()])
    elif method == 'zero':
        J = np.zeros((6, n))
    elif method == 'random':
        J = random_jacobian(6, n, seed=seed, domain=init.spec.domain)
    elif method == 'matrix':
        if matrix is None or np.shape(matrix) != (6, n):
            raise ValueError(f'init_method matrix with task pose needs init_matrix with 6 x {n} = {6 * n} values, '
                             f'row-major')
        J = np.array(matrix, dtype=np.float64)
    else:
        raise ValueError(f'init_method {method!r} is not known')
    report = validate_pose_jacobian(J, init)
    if not report.full_rank and method != 'zero':
        raise RankDeficientError(f'J_hat(0) from init_method {method!r} with task pose is rank deficient '
                                 f'(criterion ii): {report.criteria[1].reason}. The 6 x n matrix needs six '
                                 f'independent columns: check init_angular_axes and d0 (eq. 9).')
    return J, report


def validate_pose_jacobian(J: FloatArray, init: PoseInit) -> InitReport:
    """Criteria (i)-(iv) of Corollary 1 for a 6 x n J_hat(0) (see the module docstring)."""
    J = np.asarray(J, dtype=np.float64)
    position = validate_initial_jacobian(J[:3], init.spec)
    pi, _, piii, piv = position.criteria
    problems = []
    for j, axis in enumerate(init.angular_axes):
        col = J[3:, j]
        if axis == (0.0, 0.0, 0.0) and not np.allclose(col, 0.0, rtol=0.0, atol=_EXACT):
            problems.append(f'joint {j + 1} does not rotate the end effector, so its angular column must be zero, '
                            f'got {col.tolist()}')
        if init.spec.joint_axes[j] == 'z' and init.spec.joint_types[j] == 'revolute' and \
                not np.allclose(np.abs(col), (0.0, 0.0, 1.0), rtol=0.0, atol=_EXACT):
            problems.append(f'revolute joint {j + 1} turns about the vertical, so its angular column must be '
                            f'(0, 0, +-1), got {col.tolist()}')
    holds = pi.holds and not problems
    reason = '; '.join([*([] if pi.holds else [pi.reason]), *problems]) if not holds else \
        f'{pi.reason}; angular columns: zero for prismatic joints, the rotation axis for revolute ones'
    sv = np.linalg.svd(J, compute_uv=False)
    tol = max(J.shape) * np.finfo(float).eps * (sv[0] if sv.size and sv[0] > 0 else 1.0)
    rank = int(np.sum(sv > tol))
    rank_c = Criterion('ii', rank == 6, f'rank {rank} of 6, smallest singular value {sv[-1]:.3g}'
                       + ('' if rank == 6 else ': J_hat(0) must have full row rank'))
    bound = init.spec.jacobian_bound
    inside = piv.holds and float(np.max(np.abs(J[3:]), initial=0.0)) <= bound
    iv = Criterion('iv', inside, piv.reason if inside else f'J_hat(0) leaves D = {{|J_ij| <= {bound:g}}}')
    return InitReport((Criterion('i', holds, reason), rank_c, piii, iv), rank, tuple(float(v) for v in sv))
