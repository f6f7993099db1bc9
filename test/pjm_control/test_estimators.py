"""Each online Jacobian estimator against its defining equations, and in closed loop (issue 21)."""

from __future__ import annotations

import numpy as np
import pytest

from kinematic_model import closed_loop, jacobian
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.estimator import estimation_error, pjm_update
from pjm_control.estimators import (
    ESTIMATORS,
    BroydenEstimator,
    KalmanEstimator,
    PJMEstimator,
    RLSEstimator,
    create,
)

M, N = 3, 6
GOAL_OFFSET = (0.3, -0.25, -0.1)  # test_controller's regulation goal


def _data(steps: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A fixed true Jacobian, random joint velocities and their end-effector velocities."""
    rng = np.random.default_rng(seed)
    J_true = rng.normal(size=(M, N))
    omega = rng.normal(size=(steps, N))
    return J_true, omega, omega @ J_true.T


def test_pjm_estimator_is_eq4_bit_for_bit() -> None:
    J_true, omega, nu = _data(50)
    est = PJMEstimator(eta=(0.5726, 0.5745, 0.1045), mu=1.0)
    J = ref = np.zeros((M, N))
    for w, v in zip(omega, nu):
        J = est.update(J, w, v)
        ref = pjm_update(ref, w, v, eta=np.array((0.5726, 0.5745, 0.1045)), mu=1.0)
        assert np.array_equal(J, ref)


def test_rls_equals_batch_least_squares_with_the_same_forgetting() -> None:
    lam, p0 = 0.95, 3.0
    J_true, omega, nu = _data(40)
    nu = nu + np.random.default_rng(1).normal(scale=0.1, size=nu.shape)  # no exact solution
    J0 = np.ones((M, N))
    est = RLSEstimator(n_joints=N, forgetting=lam, initial_covariance=p0, covariance_bound=0.0)
    J = J0
    for k in range(omega.shape[0]):
        J = est.update(J, omega[k], nu[k])
        w = lam ** np.arange(k, -1, -1.0)  # lambda^(k-i), i = 0..k
        # argmin sum_i w_i ||nu_i - J omega_i||^2 + lambda^(k+1) tr((J - J0) P0^-1 (J - J0)^T)
        prior = lam ** (k + 1) / p0
        A = prior * np.eye(N) + (omega[:k + 1].T * w) @ omega[:k + 1]
        B = prior * J0 + (nu[:k + 1].T * w) @ omega[:k + 1]
        np.testing.assert_allclose(J, np.linalg.solve(A, B.T).T, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(est.covariance, np.linalg.inv(A), rtol=1e-8, atol=1e-10)


def test_rls_covariance_bound_stops_windup_without_excitation() -> None:
    est = RLSEstimator(n_joints=N, forgetting=0.9, initial_covariance=2.0, covariance_bound=2.0)
    free = RLSEstimator(n_joints=N, forgetting=0.9, initial_covariance=2.0, covariance_bound=0.0)
    omega = np.zeros(N)
    omega[0] = 1.0  # one direction excited, five quiet
    J = np.zeros((M, N))
    for _ in range(200):
        est.update(J, omega, np.ones(M))
        free.update(J, omega, np.ones(M))
    assert np.trace(est.covariance) / N == pytest.approx(2.0, rel=1e-12)
    assert np.trace(free.covariance) / N > 1e8  # what the bound prevents: 0.9^-200 growth


def test_kalman_equals_rls_without_process_noise_and_forgetting() -> None:
    J_true, omega, nu = _data(60, seed=2)
    nu = nu + np.random.default_rng(3).normal(scale=0.05, size=nu.shape)
    r, p0 = 0.02, 0.5
    kf = KalmanEstimator(n_joints=N, process_noise=0.0, measurement_noise=r, initial_covariance=p0)
    rls = RLSEstimator(n_joints=N, forgetting=1.0, initial_covariance=p0 / r, covariance_bound=0.0)
    Jk = Jr = np.zeros((M, N))
    for w, v in zip(omega, nu):
        Jk, Jr = kf.update(Jk, w, v), rls.update(Jr, w, v)
        np.testing.assert_allclose(Jk, Jr, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(kf.covariance, r * rls.covariance, rtol=1e-9, atol=1e-14)


def test_kalman_equals_the_full_filter_on_vec_j() -> None:
    """The n x n recursion is the mn-state filter with H = I_m kron omega^T, Q = q I, R = r I."""
    J_true, omega, nu = _data(30, seed=4)
    q, r, p0 = 1e-3, 0.01, 0.3
    kf = KalmanEstimator(n_joints=N, process_noise=q, measurement_noise=r, initial_covariance=p0)
    J = np.zeros((M, N))
    x, S = J.ravel().copy(), p0 * np.eye(M * N)
    for w, v in zip(omega, nu):
        J = kf.update(J, w, v)
        S = S + q * np.eye(M * N)
        H = np.kron(np.eye(M), w[None, :])
        K = S @ H.T @ np.linalg.inv(H @ S @ H.T + r * np.eye(M))
        x = x + K @ (v - H @ x)
        S = (np.eye(M * N) - K @ H) @ S
        np.testing.assert_allclose(J, x.reshape(M, N), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(np.kron(np.eye(M), kf.covariance), S, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize('step', [1.0, 0.4])
def test_broyden_is_a_rank_one_secant_update(step: float) -> None:
    J_true, omega, nu = _data(20, seed=5)
    est = BroydenEstimator(step=step, min_speed=1e-6)
    J = np.zeros((M, N))
    for w, v in zip(omega, nu):
        new = est.update(J, w, v)
        assert np.linalg.matrix_rank(new - J) == 1
        # the residual along omega shrinks by 1 - alpha; alpha = 1 meets the secant condition
        np.testing.assert_allclose(v - new @ w, (1.0 - step) * (v - J @ w), atol=1e-12)
        # it changes nothing orthogonal to omega
        u = np.linalg.svd(w[None, :])[2][1]
        np.testing.assert_allclose(new @ u, J @ u, atol=1e-12)
        J = new


def test_broyden_skips_intervals_below_min_speed() -> None:
    est = BroydenEstimator(step=1.0, min_speed=1e-3)
    J = np.ones((M, N))
    assert est.update(J, np.full(N, 1e-5), np.ones(M)) is J


def test_the_registry_builds_every_estimator_from_the_params() -> None:
    for name in ESTIMATORS:
        est = ControllerParams(estimator=name).jacobian_estimator()
        assert est.name == name
    with pytest.raises(ValueError, match='not one of'):
        create('newton', n_joints=1, eta=(1.0,) * 3, mu=1.0, broyden_step=1.0, broyden_min_speed=1.0,
               rls_forgetting=1.0, rls_initial_covariance=1.0, rls_covariance_bound=0.0,
               kalman_process_noise=0.0, kalman_measurement_noise=1.0, kalman_initial_covariance=1.0)


@pytest.mark.parametrize(('field', 'value', 'text'), [
    ('estimator', 'newton', "'newton' is not one of pjm, broyden, rls, kalman"),
    ('rls_forgetting', 1.01, 'outside (0, 1]'),
    ('rls_forgetting', 0.0, 'outside (0, 1]'),
    ('broyden_step', 2.0, 'outside (0, 2)'),
    ('broyden_min_speed', 0.0, 'outside > 0'),
    ('kalman_measurement_noise', 0.0, 'outside > 0'),
    ('kalman_process_noise', -1e-9, 'outside >= 0'),
    ('rls_covariance_bound', 0.5, 'must be 0 (unbounded) or at least rls_initial_covariance'),
])
def test_estimator_parameters_are_refused_in_one_line(field: str, value: object, text: str) -> None:
    with pytest.raises(ParameterError) as info:
        ControllerParams(**{field: value})
    message = str(info.value)
    assert field in message and text in message and '\n' not in message


@pytest.mark.parametrize(('name', 'bound'), [('broyden', 0.1), ('rls', 0.01), ('kalman', 0.01)])
def test_every_estimator_identifies_the_model_in_closed_loop(name: str, bound: float) -> None:
    p = ControllerParams(estimator=name, excitation='nullspace', excitation_duration=6.0, excitation_fade=2.0)
    pjm_c, pjm_q, _ = closed_loop(ControllerParams(excitation='nullspace', excitation_duration=6.0,
                                                   excitation_fade=2.0), 6.0)
    c, q, outs = closed_loop(p, 6.0)
    eps = estimation_error(jacobian(q), c.J_hat)
    assert eps < bound, eps
    assert eps < estimation_error(jacobian(pjm_q), pjm_c.J_hat)
    assert np.abs(outs[-1].error).max() < 1e-3  # the end effector held chi(0)


@pytest.mark.parametrize('name', ['broyden', 'rls', 'kalman'])
def test_every_estimator_regulates_the_model_without_excitation(name: str) -> None:
    p = ControllerParams(estimator=name)
    c, q, outs = closed_loop(p, 30.0, goal_offset=GOAL_OFFSET)
    assert np.abs(outs[-1].error).max() < 1e-3
    assert max(np.abs(o.omega).max() for o in outs) <= p.omega_sat
    c.reset()
    np.testing.assert_array_equal(c.J_hat, c.J0)
