"""Null-space excitation: the projector, task priority under saturation, the multisine, the fade,
determinism, and a closed loop on the analytic model where it teaches J_hat the Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinematic_model import closed_loop, jacobian
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.estimator import estimation_error
from pjm_control.excitation import (
    NullspaceExcitation,
    multisine_plan,
    nullspace_projector,
    priority_scale,
    project_nullspace,
)
from pjm_control.law import saturate

SAT = 0.6


def _excitation(**kw: object) -> NullspaceExcitation:
    args: dict[str, object] = dict(amplitude=np.full(8, 0.4), components=2, band=(2.0, 8.0), seed=0,
                                   sample_time=0.01, duration=20.0, fade=5.0, stop_residual=0.0,
                                   residual_window=1.0, omega_sat=SAT, xi=0.01)
    args.update(kw)
    return NullspaceExcitation(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize('seed', range(5))
def test_projector_annihilates_J_hat_up_to_xi(seed: int) -> None:
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(3, 8))
    xi = 0.01
    N = nullspace_projector(J, xi)
    # J N = xi (J J^T + xi I)^-1 J exactly, so ||J N||_2 <= max_s xi s / (s^2 + xi) = sqrt(xi) / 2.
    np.testing.assert_allclose(J @ N, xi * np.linalg.solve(J @ J.T + xi * np.eye(3), J), atol=1e-12)
    assert np.linalg.norm(J @ N, 2) <= math.sqrt(xi) / 2 + 1e-12
    d = rng.normal(size=8)
    np.testing.assert_allclose(project_nullspace(J, xi, d), N @ d, atol=1e-12)
    # A well-conditioned J: N removes every J direction but for O(xi) and keeps null(J) untouched.
    U, _, Vt = np.linalg.svd(J)
    Jw = U @ np.diag([1.0, 2.0, 3.0]) @ Vt[:3]
    assert np.linalg.norm(Jw @ nullspace_projector(Jw, xi), 2) <= xi
    v = Vt[5]
    np.testing.assert_allclose(project_nullspace(Jw, xi, v), v, atol=1e-12)


def test_task_share_keeps_that_part_of_the_row_space() -> None:
    rng = np.random.default_rng(1)
    J, d, xi = rng.normal(size=(3, 8)), rng.normal(size=8), 0.01
    N = nullspace_projector(J, xi)
    np.testing.assert_allclose(project_nullspace(J, xi, d, task_share=0.3), N @ d + 0.3 * (d - N @ d), atol=1e-12)
    np.testing.assert_allclose(project_nullspace(J, xi, d, task_share=1.0), d, atol=1e-12)


def test_priority_scale_keeps_the_task_inside_the_box() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        task = rng.uniform(-SAT, SAT, 8)
        part = rng.normal(scale=1.0, size=8)
        s = priority_scale(task, part, SAT)
        assert 0.0 <= s <= 1.0
        assert np.abs(task + s * part).max() <= SAT * (1 + 1e-12)
        if np.abs(task + part).max() <= SAT:
            assert s == 1.0


def test_a_saturating_task_gets_no_excitation() -> None:
    exc = _excitation()
    J = np.random.default_rng(3).normal(size=(3, 8))
    task = np.full(8, 0.1)
    task[2] = 1.5  # the task alone clips this joint
    omega, part = exc.command(100, J, task)
    np.testing.assert_array_equal(part, np.zeros(8))
    np.testing.assert_array_equal(omega, saturate(task, SAT))


def test_excitation_never_makes_the_task_clip() -> None:
    exc = _excitation(amplitude=np.full(8, 5.0))  # far beyond the saturation
    J = np.random.default_rng(4).normal(size=(3, 8))
    task = np.linspace(-0.5, 0.5, 8)
    for k in range(1, 300):
        omega, part = exc.command(k, J, task)
        np.testing.assert_allclose(omega, task + part, atol=1e-12)  # no joint clipped
        assert np.abs(omega).max() <= SAT * (1 + 1e-12)


def test_multisine_is_seeded_and_its_frequencies_distinct() -> None:
    f, ph = multisine_plan(8, components=3, band=(2.0, 8.0), seed=7)
    assert f.shape == ph.shape == (8, 3)
    assert len(set(np.round(f.ravel(), 9))) == 24 and f.min() > 2.0 and f.max() < 8.0
    f2, ph2 = multisine_plan(8, components=3, band=(2.0, 8.0), seed=7)
    np.testing.assert_array_equal(f, f2)
    np.testing.assert_array_equal(ph, ph2)
    assert not np.array_equal(f, multisine_plan(8, components=3, band=(2.0, 8.0), seed=8)[0])


def test_amplitude_bounds_the_signal_and_the_fade_ends_it() -> None:
    amp = np.linspace(0.1, 0.8, 8)
    exc = _excitation(amplitude=amp, duration=2.0, fade=1.0)
    d = np.array([exc.signal(k) for k in range(300)])
    assert np.all(np.abs(d) <= amp + 1e-12)
    assert exc.envelope(0.5) == 1.0 and 0.0 < exc.envelope(1.5) < 1.0 and exc.envelope(2.0) == 0.0
    np.testing.assert_array_equal(d[200:], 0.0)
    task = np.full(8, 0.05)
    omega, part = exc.command(250, np.ones((3, 8)), task)
    np.testing.assert_array_equal(omega, task)
    np.testing.assert_array_equal(part, 0.0)


def test_adaptive_rule_starts_the_fade_once_the_residual_is_small() -> None:
    exc = _excitation(duration=0.0, stop_residual=0.05, residual_window=0.5)
    assert exc.fade_start is None
    for k in range(100):  # a large relative residual: keeps exciting
        exc.observe(k, 0.5, 1.0)
    assert exc.fade_start is None
    for k in range(100, 400):
        exc.observe(k, 0.001, 1.0)
    assert exc.fade_start is not None and 1.0 < exc.fade_start < 4.0
    exc.reset()
    assert exc.fade_start is None


def test_excitation_at_least_halves_epsilon_on_the_model() -> None:
    off_c, off_q, off = closed_loop(ControllerParams(), 10.0)
    p = ControllerParams(excitation='nullspace', excitation_duration=10.0)
    on_c, on_q, on = closed_loop(p, 10.0)
    eps_off = estimation_error(jacobian(off_q), off_c.J_hat)
    eps_on = estimation_error(jacobian(on_q), on_c.J_hat)
    assert eps_on <= 0.5 * eps_off, (eps_on, eps_off)
    assert np.abs(on[-1].error).max() < 1e-3  # the end effector held chi(0)
    assert max(np.abs(o.omega).max() for o in on) <= p.omega_sat
    np.testing.assert_array_equal(np.array([o.excitation for o in off]), 0.0)
    assert np.any(np.array([o.excitation for o in on]) != 0.0)
    np.testing.assert_array_equal(on[0].excitation, np.zeros(8))


def test_excitation_is_deterministic_for_a_seed() -> None:
    p = ControllerParams(excitation='nullspace', excitation_seed=3)
    a = np.array([o.omega for o in closed_loop(p, 1.0)[2]])
    b = np.array([o.omega for o in closed_loop(p, 1.0)[2]])
    np.testing.assert_array_equal(a, b)
    c = np.array([o.omega for o in closed_loop(p.replace(excitation_seed=4), 1.0)[2]])
    assert not np.array_equal(a, c)


@pytest.mark.parametrize('change, key', [
    ({'excitation_amplitude': (0.1, 0.2)}, 'excitation_amplitude'),
    ({'excitation': 'nullspace', 'excitation_band': (2.0, 60.0)}, 'excitation_band'),
    ({'excitation': 'nullspace', 'excitation_band': (3.0, 2.0)}, 'excitation_band'),
    ({'excitation_fade': 30.0}, 'excitation_fade'),
    ({'excitation_task_share': 1.5}, 'excitation_task_share'),
    ({'excitation': 'random'}, 'excitation'),
])
def test_bad_excitation_parameters_name_the_key(change: dict[str, object], key: str) -> None:
    with pytest.raises(ParameterError) as info:
        ControllerParams(**change)  # type: ignore[arg-type]
    assert info.value.key == key
