"""Damped pseudo-inverse, eq. (12)/(34), the law of eqs. (32)-(33) and saturation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pjm_control.law import control_law, damped_pinv, saturate


def test_matches_equation_12_literally():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(3, 8))
    for xi in (0.01, 0.1, 0.9):
        expected = J.T @ np.linalg.inv(J @ J.T + xi * np.eye(3))
        np.testing.assert_allclose(damped_pinv(J, xi), expected, atol=1e-13)


@pytest.mark.parametrize('seed', range(5))
def test_tends_to_right_inverse_as_xi_goes_to_zero(seed):
    J = np.random.default_rng(seed).normal(size=(3, 8))
    deviations = [np.linalg.norm(J @ damped_pinv(J, xi) - np.eye(3)) for xi in (1e-1, 1e-3, 1e-6, 1e-9)]
    assert all(b < a for a, b in zip(deviations, deviations[1:]))
    assert deviations[-1] < 1e-7


def test_does_not_modify_input():
    J = np.ones((3, 8))
    damped_pinv(J, 0.1)
    assert np.all(J == 1.0)


def test_control_law_is_equation_32_33():
    rng = np.random.default_rng(1)
    Jd, K, e, nu = rng.normal(size=(8, 3)), rng.uniform(0.5, 8, 3), rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(control_law(Jd, K, e, nu), -Jd @ (np.diag(K) @ e - nu), atol=1e-14)


@settings(max_examples=200)
@given(omega=arrays(np.float64, (8,), elements=st.floats(-1e6, 1e6)), limit=st.floats(0.01, 10.0))
def test_saturation_is_never_exceeded(omega, limit):
    out = saturate(omega, limit)
    assert np.all(np.abs(out) <= limit)
    inside = np.abs(omega) <= limit
    np.testing.assert_array_equal(out[inside], omega[inside])
