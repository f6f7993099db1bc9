"""FREN, eqs. (27)-(29) and Table 1."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pjm_control.controller_params import ControllerParams
from pjm_control.fren import Fren, MembershipFunctions

s_values = st.floats(-10.0, 10.0, allow_nan=False)


@pytest.mark.parametrize('shape', ['triangular', 'gaussian'])
@given(s=s_values)
def test_memberships_are_a_partition_of_unity(shape, s):
    phi = MembershipFunctions(0.1, 0.4, shape).memberships(s)
    assert len(phi) == 5
    assert all(0.0 <= v <= 1.0 for v in phi)
    assert sum(phi) == pytest.approx(1.0)


@pytest.mark.parametrize('shape', ['triangular', 'gaussian'])
@pytest.mark.parametrize('axis', [0, 1, 2])
@given(s=s_values)
def test_gains_stay_within_beta_range(shape, axis, s):
    p = ControllerParams(fren_shape=shape)
    fren = p.frens()[axis]
    k = fren.gain(s)
    assert min(fren.beta) - 1e-12 <= k <= max(fren.beta) + 1e-12


def test_triangular_gain_at_centres_is_beta():
    beta = (1.0, 2.5, 5.0, 7.5, 8.16)
    f = Fren(beta, MembershipFunctions(0.04, 0.16))
    for c, b in zip(f.mf.centres, beta):
        assert f.gain(c) == pytest.approx(b)
    assert f.gain(-5.0) == 1.0 and f.gain(5.0) == 8.16
    assert f.gain(0.02) == pytest.approx(0.5 * (5.0 + 7.5))


def test_table_1_defaults_in_ascending_order():
    p = ControllerParams()
    assert p.beta_x == p.beta_y == (1.0, 0.75, 0.5, 0.75, 1.0)
    assert p.beta_z == (1.0, 2.5, 5.0, 7.5, 8.16)


def test_bad_membership_design_refused():
    with pytest.raises(ValueError, match='small < large'):
        MembershipFunctions(0.5, 0.1)
    with pytest.raises(ValueError, match='shape'):
        MembershipFunctions(0.1, 0.5, 'trapezoid')
