"""Task pose (issue 24): the orientation maths, the 6-row update, J_hat(0)'s orientation block, the
tuning bounds and a closed loop on the analytic model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinematic_model import Q0, forward
from pjm_control.controller import PJMController
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import InvalidInputError, ParameterError, TuningError
from pjm_control.estimator import pjm_update
from pjm_control.estimators import ESTIMATORS
from pjm_control.pose import (
    exp_map,
    log_map,
    matrix_from_quat,
    orientation_error,
    quat_from_rotvec,
    rotation_increment,
)
from pjm_control.pose_controller import PoseController, make_controller

# World-frame joint axes of the analytic model at Q0 (base yaw, arm yaw, three pitches, roll).
YOUBOT_AXES = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
               0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, math.sin(2.0), 0.0, math.cos(2.0))


def pose_params(**changes: object) -> ControllerParams:
    values: dict[str, object] = {'task': 'pose', 'init_angular_axes': YOUBOT_AXES, **changes}
    return ControllerParams(**values)  # type: ignore[arg-type]


def random_rotvecs(n: int, *, seed: int = 0, high: float = math.pi) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(0.0, high, size=(n, 1))


# --------------------------------------------------------------------------- maths

def test_exp_log_round_trip_over_the_whole_ball() -> None:
    for r in random_rotvecs(2000):
        R = exp_map(r)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(log_map(R), r, atol=1e-9)
        assert np.allclose(matrix_from_quat(quat_from_rotvec(r)), R, atol=1e-12)


def test_log_exp_round_trip_of_random_rotations() -> None:
    rng = np.random.default_rng(1)
    for _ in range(500):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R = Q * np.sign(np.linalg.det(Q))
        assert np.allclose(exp_map(log_map(R)), R, atol=1e-10)
        assert np.linalg.norm(log_map(R)) <= math.pi + 1e-12


@pytest.mark.parametrize('gap', [0.0, 1e-12, 1e-8, 1e-5, 1e-3, 2e-3])
def test_log_at_and_near_the_pi_boundary(gap: float) -> None:
    axes = (np.array([1.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0]) / math.sqrt(3),
            np.array([0.0, -1.0, 2.0]) / math.sqrt(5))
    for a in axes:
        theta = math.pi - gap
        R = exp_map(theta * a)
        r = log_map(R)
        assert np.linalg.norm(r) == pytest.approx(theta, abs=1e-9)
        assert np.allclose(exp_map(r), R, atol=1e-12)
        if gap >= 1e-8:  # away from the half turn itself the sign is the rotation's
            assert np.allclose(r, theta * a, atol=1e-7)


def test_half_turn_sign_convention_is_deterministic() -> None:
    for a in (np.array([1.0, 1.0, 1.0]) / math.sqrt(3), np.array([0.0, 0.0, -1.0])):
        r = log_map(exp_map(math.pi * a))
        assert r[int(np.argmax(np.abs(r)))] > 0.0
        assert np.allclose(np.abs(r), math.pi * np.abs(a), atol=1e-12)


def test_small_angles_keep_full_relative_precision() -> None:
    for scale in (1e-3, 1e-7, 1e-12, 0.0):
        r = np.array([0.3, -0.2, 0.9]) * scale
        assert np.allclose(log_map(exp_map(r)), r, rtol=1e-9, atol=1e-300)


def test_orientation_error_is_the_negative_of_log_goal_r_transpose() -> None:
    R, R_goal = exp_map([0.1, -0.4, 0.3]), exp_map([0.5, 0.2, -0.1])
    e = orientation_error(R, R_goal)
    assert np.allclose(e, -log_map(R_goal @ R.T), atol=1e-14)
    assert np.allclose(exp_map(e) @ R_goal, R, atol=1e-12)  # R = Exp(e) R_goal
    assert np.allclose(orientation_error(R_goal, R_goal), 0.0)


def test_rotation_increment_is_the_world_frame_angular_velocity_times_ts() -> None:
    w, ts = np.array([0.3, -0.5, 0.2]), 0.01
    R0 = exp_map([0.4, 0.1, -0.7])
    assert np.allclose(rotation_increment(exp_map(w * ts) @ R0, R0) / ts, w, atol=1e-12)


def test_log_refuses_a_non_finite_matrix_in_one_line() -> None:
    with pytest.raises(ValueError, match='finite 3 x 3') as info:
        log_map(np.full((3, 3), np.nan))
    assert '\n' not in str(info.value)


# --------------------------------------------------------------------------- 6-row update

def test_six_row_pjm_update_is_eq4_row_by_row() -> None:
    rng = np.random.default_rng(2)
    J, omega, nu = rng.normal(size=(6, 8)), rng.normal(size=8), rng.normal(size=6)
    eta = np.array([0.5726, 0.5745, 0.1045, 0.5, 0.4, 0.3])
    J_new = pjm_update(J, omega, nu, eta=eta, mu=1.0)
    for i in range(6):
        expected = J[i] + eta[i] * (nu[i] - J[i] @ omega) * omega / (1.0 + omega @ omega)
        assert np.allclose(J_new[i], expected, atol=1e-15)


@pytest.mark.parametrize('name', ESTIMATORS)
def test_every_estimator_takes_six_rows(name: str) -> None:
    p = pose_params(estimator=name)
    est = p.jacobian_estimator()
    rng = np.random.default_rng(3)
    J_true, J = rng.normal(size=(6, 8)), np.zeros((6, 8))
    for _ in range(400):
        omega = rng.normal(size=8)
        J = est.update(J, omega, J_true @ omega)
    assert J.shape == (6, 8)
    assert np.linalg.norm(J - J_true) < 0.05 * np.linalg.norm(J_true)


# --------------------------------------------------------------------------- J_hat(0)

def test_orientation_block_is_the_joint_axes_and_zero_for_prismatic_joints() -> None:
    c = PoseController(pose_params())
    J0 = c.J0
    assert J0.shape == (6, 8)
    assert np.array_equal(J0[:3], PJMController(ControllerParams()).J0)  # the position rows are the paper's
    assert np.array_equal(J0[3:, :2], np.zeros((3, 2)))  # base_x, base_y prismatic
    assert np.allclose(J0[3:, 7], (math.sin(2.0), 0.0, math.cos(2.0)))
    assert np.array_equal(J0[3:, 2], (0.0, 0.0, 1.0))
    assert c.init_report.rank == 6


def test_angular_axes_are_normalised_and_derived_for_vertical_joints() -> None:
    axes = list(YOUBOT_AXES)
    axes[21:24] = [2.0, 0.0, 0.0]
    assert np.allclose(PoseController(pose_params(init_angular_axes=tuple(axes))).J0[3:, 7], (1.0, 0.0, 0.0))
    arm = ControllerParams(task='pose', joint_names=('a', 'b', 'c', 'd', 'e', 'f'),
                           init_joint_types=('prismatic',) * 3 + ('revolute',) * 3,
                           init_joint_axes=('x', 'y', 'z', 'z', 'z', 'z'),
                           init_b0=(0.0, 0.0, 0.0, 0.05, 0.0, 0.0), init_c0=(0.0,) * 6, init_d0=(0.0,) * 6,
                           allow_unsafe_tuning=True)
    assert np.array_equal(arm.pose_init().angular_block()[:, 3:], np.tile([[0.0], [0.0], [1.0]], (1, 3)))


@pytest.mark.parametrize(('axes', 'match'), [
    ((), 'init_angular_axes: joint 5 is revolute with init_joint_axes any'),
    (YOUBOT_AXES[:6], 'expected 3 x 8 = 24 values'),
    ((1.0,) + YOUBOT_AXES[1:], r'init_angular_axes\[0:3\]: .* prismatic joint 1'),
    (YOUBOT_AXES[:12] + (0.0, 0.0, 0.0) + YOUBOT_AXES[15:], r'init_angular_axes\[12:15\]: zero axis for revolute'),
    (YOUBOT_AXES[:9] + (1.0, 0.0, 0.0) + YOUBOT_AXES[12:], r'init_angular_axes\[9:12\].*vertical'),
])
def test_bad_angular_axes_are_refused_in_one_line(axes: tuple[float, ...], match: str) -> None:
    with pytest.raises(ParameterError, match=match) as info:
        ControllerParams(task='pose', init_angular_axes=axes)
    assert '\n' not in str(info.value)


def test_pose_init_matrix_needs_six_rows() -> None:
    with pytest.raises(ParameterError, match=r'init_matrix: expected 6 x 8 = 48 values \(task pose\)'):
        pose_params(init_method='matrix', init_matrix=(0.0,) * 24)


# --------------------------------------------------------------------------- bounds

@pytest.mark.parametrize(('changes', 'key', 'eq'), [
    ({'eta_orientation': (0.5, 9.0, 0.5)}, 'eta_orientation[1]', '24'),
    ({'beta_rz': (1.0, 0.75, 0.5, 0.75, 2.5)}, 'beta_rz[4]', 'A10'),
    ({'beta_bound_orientation': (2.0, 2.0, 300.0), 'beta_rz': (1.0, 0.75, 0.5, 0.75, 250.0)}, 'beta_rz', 'A14'),
])
def test_orientation_bounds_are_refused_in_one_line(changes: dict[str, object], key: str, eq: str) -> None:
    with pytest.raises(TuningError) as info:
        pose_params(**changes)
    text = str(info.value)
    assert text.startswith(key + ':') and f'eq. {eq}' in text and '\n' not in text


def test_orientation_bounds_are_ignored_by_the_position_task() -> None:
    p = ControllerParams(eta_orientation=(0.5, 9.0, 0.5))
    assert p.task == 'position' and p.task_rows == 3
    assert isinstance(make_controller(p), PJMController)


# --------------------------------------------------------------------------- closed loop

def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def model_orientation(q: np.ndarray) -> np.ndarray:
    """The analytic model's tool orientation: yaw (base and arm), the three pitches, then the roll."""
    return _rz(q[2] + q[3]) @ _ry(q[4] + q[5] + q[6]) @ _rz(q[7])


def quat_of(R: np.ndarray) -> np.ndarray:
    r = log_map(R)
    return np.array(quat_from_rotvec(r))


def test_closed_loop_on_the_analytic_model_reaches_the_goal_pose() -> None:
    p = pose_params()
    c = PoseController(p)
    q = Q0.copy()
    r_goal = np.array([0.2, -0.15, 0.25])
    goal_R = exp_map(r_goal) @ model_orientation(q)
    goal = np.concatenate([forward(q) + np.array([0.1, 0.1, -0.05]), quat_of(goal_R)])
    for _ in range(3000):
        out = c.step(q, np.concatenate([forward(q), quat_of(model_orientation(q))]), goal)
        q = q + out.omega * p.sample_time
    assert out.J_hat.shape == (6, 8) and out.error.shape == (6,) and out.gains.shape == (6,)
    assert np.max(np.abs(forward(q) - goal[:3])) < 1e-3
    assert np.max(np.abs(orientation_error(model_orientation(q), goal_R))) < math.radians(0.5)


def test_pose_step_refuses_bad_input_and_keeps_its_state() -> None:
    c = PoseController(pose_params())
    pose = np.concatenate([forward(Q0), [0.0, 0.0, 0.0, 1.0]])
    c.step(Q0, pose, pose)
    with pytest.raises(InvalidInputError, match=r'chi\[3:7\] \(the quaternion\)'):
        c.step(Q0, np.concatenate([forward(Q0), [0.0, 0.0, 0.0, 0.0]]), pose)
    with pytest.raises(InvalidInputError, match='chi_d must be a vector of 7 values'):
        c.step(Q0, pose, pose[:3])
    assert c.k == 1
