"""PJM update, eq. (4), and the diagnostics of eq. (11)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pjm_control.estimator import (
    estimation_error,
    p_deviation,
    pjm_update,
    residual_contraction,
)
from pjm_control.law import damped_pinv

finite = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
mats = arrays(np.float64, (3, 8), elements=finite)
vec8 = arrays(np.float64, (8,), elements=finite)
vec3 = arrays(np.float64, (3,), elements=finite)


@settings(max_examples=200, deadline=None)
@given(J=mats, omega=vec8, nu=vec3, eta=st.floats(0.01, 2.0), mu=st.floats(0.01, 10.0))
def test_residual_along_omega_shrinks_by_exact_factor(J, omega, nu, eta, mu):
    J_new = pjm_update(J, omega, nu, eta=eta, mu=mu)
    factor = residual_contraction(float(omega @ omega), eta=eta, mu=mu)
    np.testing.assert_allclose(nu - J_new @ omega, factor * (nu - J @ omega), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(J=mats, omega=vec8, nu=vec3, eta=arrays(np.float64, (3,), elements=st.floats(0.01, 2.0)))
def test_per_axis_eta_acts_row_by_row(J, omega, nu, eta):
    J_new = pjm_update(J, omega, nu, eta=eta, mu=1.0)
    for i in range(3):
        row = pjm_update(J[i:i + 1], omega, nu[i:i + 1], eta=float(eta[i]), mu=1.0)
        np.testing.assert_allclose(J_new[i], row[0], atol=1e-14)


def test_update_matches_equation_literally():
    rng = np.random.default_rng(3)
    J, omega, nu = rng.normal(size=(3, 8)), rng.normal(size=8), rng.normal(size=3)
    eta, mu = np.array([0.5726, 0.5745, 0.1045]), 1.0
    expected = J + np.diag(eta) @ np.outer(nu - J @ omega, omega) / (mu + omega @ omega)
    np.testing.assert_allclose(pjm_update(J, omega, nu, eta=eta, mu=mu), expected, rtol=0, atol=1e-15)


@given(J=mats, nu=vec3)
def test_zero_omega_leaves_estimate_unchanged(J, nu):
    np.testing.assert_array_equal(pjm_update(J, np.zeros(8), nu, eta=0.5, mu=1.0), J)


def test_update_does_not_modify_its_input():
    J = np.ones((3, 8))
    pjm_update(J, np.ones(8), np.zeros(3), eta=0.5, mu=1.0)
    assert np.all(J == 1.0)


def test_diagnostics():
    J = np.array([[1.0, 0, 0, 0.1], [0, 1.0, 0, 0.2], [0, 0, 1.0, 0.3]])
    assert estimation_error(J, J) == 0.0
    assert estimation_error(J, np.zeros_like(J)) == pytest.approx(np.sqrt(3 + 0.01 + 0.04 + 0.09))
    assert p_deviation(J, damped_pinv(J, 1e-12)) == pytest.approx(0.0, abs=1e-9)
    assert p_deviation(J, np.zeros((4, 3))) == pytest.approx(1.0)
