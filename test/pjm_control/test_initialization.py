"""Generalized J_hat(0), eqs. (5)-(10), and the criteria of Corollary 1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pjm_control.errors import ParameterError, RankDeficientError
from pjm_control.initialization import (
    PAPER_D0,
    InitSpec,
    build_initial_jacobian,
    initial_jacobian,
    paper_literal_jacobian,
    validate_initial_jacobian,
    youbot_init_spec,
)


def test_youbot_matrix_is_eq_5_to_9_in_our_joint_order():
    J = build_initial_jacobian(youbot_init_spec())
    expected = np.zeros((3, 8))
    expected[0, 0] = expected[1, 1] = 1.0
    expected[2, 3:] = PAPER_D0
    np.testing.assert_array_equal(J, expected)


def test_literal_matrix_has_its_ones_off_the_diagonal():
    J = paper_literal_jacobian()
    assert J[0, 1] == J[1, 0] == 1.0 and J[0, 0] == J[1, 1] == 0.0
    np.testing.assert_array_equal(J[2, 3:], PAPER_D0)


def test_literal_matrix_matches_swapped_joint_order_and_fails_ours():
    spec = youbot_init_spec()
    literal = paper_literal_jacobian()
    report = validate_initial_jacobian(literal, spec)
    assert not report.criteria[0].holds
    assert 'prismatic joint 1 moves task axis x' in report.criteria[0].reason
    swapped = InitSpec(spec.joint_types, ('y', 'x') + spec.joint_axes[2:], spec.b0, spec.c0, spec.d0)
    np.testing.assert_array_equal(build_initial_jacobian(swapped), literal)


def test_paper_values_are_full_rank_and_in_domain():
    report = validate_initial_jacobian(build_initial_jacobian(youbot_init_spec()), youbot_init_spec())
    assert report.rank == 3
    assert [c.holds for c in report.criteria[1:]] == [True, True, True]
    # The paper's d0 gives arm_joint_1 (vertical axis) a z entry: (i) says so.
    assert not report.criteria[0].holds and 'revolute joint 4' in report.criteria[0].reason


def test_rank_deficient_refused_with_reason():
    spec = youbot_init_spec()
    flat = InitSpec(spec.joint_types, spec.joint_axes, spec.b0, spec.c0, (0.0,) * 8)
    with pytest.raises(RankDeficientError, match=r'rank deficient \(criterion ii\).*rank 2 of 3'):
        initial_jacobian('paper', flat)


def test_zero_baseline_is_accepted_but_reported():
    J, report = initial_jacobian('zero', youbot_init_spec())
    assert not J.any() and report.rank == 0 and not report.full_rank


def test_random_baseline_is_seeded_and_in_domain():
    spec = youbot_init_spec()
    a, _ = initial_jacobian('random', spec, seed=4)
    b, _ = initial_jacobian('random', spec, seed=4)
    c, _ = initial_jacobian('random', spec, seed=5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all((a >= -0.1) & (a <= 0.1))


def test_domain_criteria():
    spec = youbot_init_spec()
    J = build_initial_jacobian(spec)
    J[2, 4] = 0.5
    report = validate_initial_jacobian(J, spec)
    assert not report.criteria[2].holds and 'z entry of joint 5 = 0.5' in report.criteria[2].reason
    wide = InitSpec(spec.joint_types, spec.joint_axes, spec.b0, spec.c0, spec.d0, (-3.0, 3.0), 2.0)
    assert not validate_initial_jacobian(build_initial_jacobian(wide), wide).criteria[3].holds


def test_matrix_method_needs_the_right_shape():
    with pytest.raises(ValueError, match='3 x 8 = 24'):
        initial_jacobian('matrix', youbot_init_spec(), matrix=np.zeros((3, 7)))


def test_generic_robot_all_revolute():
    spec = InitSpec(('revolute',) * 7, ('z',) + ('any',) * 6, (0.05,) * 7, (-0.05, 0.05) * 3 + (0.02,),
                    (0.0,) + (0.04, -0.03, 0.02, 0.01, -0.02, 0.03))
    J, report = initial_jacobian('paper', spec)
    assert J.shape == (3, 7) and report.all_hold
    assert 'prismatic' not in report.criteria[0].reason
    assert report.criteria[0].reason == 'vertical-axis joints leave z unchanged'
    free = dataclasses.replace(spec, joint_axes=('any',) * 7, d0=(0.03,) + spec.d0[1:])
    assert 'no prismatic or vertical-axis joint' in initial_jacobian('paper', free)[1].criteria[0].reason


def test_messages_number_joints_from_one_and_keep_the_key_index():
    with pytest.raises(ParameterError) as info:
        dataclasses.replace(youbot_init_spec(), b0=(0.5,) + (0.0,) * 7)
    assert info.value.key == 'init_b0[0]' and 'for prismatic joint 1:' in str(info.value)


@pytest.mark.parametrize('changes, key', [
    ({'joint_axes': ('x', 'y', 'z', 'z', 'x', 'any', 'any', 'any')}, 'init_joint_axes[4]'),
    ({'joint_axes': ('any', 'y', 'z', 'z', 'any', 'any', 'any', 'any')}, 'init_joint_axes[0]'),
    ({'b0': (0.5,) + (0.0,) * 7}, 'init_b0[0]'),
    ({'d0': (0.0,) * 7}, 'init_d0'),
    ({'domain': (0.1, -0.1)}, 'init_domain'),
])
def test_description_errors_name_the_controller_parameter(changes, key):
    with pytest.raises(ParameterError) as info:
        dataclasses.replace(youbot_init_spec(), **changes)
    assert info.value.key == key


# A passive joint (axis none): the youBot with a gripper finger appended as a 9th joint (and no z
# entry on arm_joint_1, so that criterion (i) holds for the first eight).
YOUBOT_I = dataclasses.replace(youbot_init_spec(), d0=(0.0,) * 4 + PAPER_D0[1:])
PASSIVE = dataclasses.replace(YOUBOT_I, joint_types=YOUBOT_I.joint_types + ('prismatic',),
                              joint_axes=YOUBOT_I.joint_axes + ('none',),
                              b0=(0.0,) * 9, c0=(0.0,) * 9, d0=YOUBOT_I.d0 + (0.0,))


@pytest.mark.parametrize('kind', ['prismatic', 'revolute'])
def test_axis_none_is_a_zero_column_checked_by_criterion_i(kind):
    spec = dataclasses.replace(PASSIVE, joint_types=PASSIVE.joint_types[:8] + (kind,))
    J, report = initial_jacobian('paper', spec)
    np.testing.assert_array_equal(J[:, 8], 0.0)
    np.testing.assert_array_equal(J[:, :8], build_initial_jacobian(YOUBOT_I))
    assert report.all_hold and 'do not move the end effector have zero columns' in report.criteria[0].reason
    # The zero column adds nothing to the rank: the other columns span the task space.
    assert report.rank == 3
    moved = J.copy()
    moved[2, 8] = 0.01
    bad = validate_initial_jacobian(moved, spec).criteria[0]
    assert not bad.holds and f'{kind} joint 9 does not move the end effector (axis none)' in bad.reason


def test_axis_none_joint_cannot_carry_entries_and_cannot_lift_the_rank():
    with pytest.raises(ParameterError, match='with axis none: it does not move the end effector') as info:
        dataclasses.replace(PASSIVE, d0=PASSIVE.d0[:8] + (0.05,))
    assert info.value.key == 'init_d0[8]'
    only_base = dataclasses.replace(PASSIVE, d0=(0.0,) * 9)  # x, y from the base, nothing moves z
    with pytest.raises(RankDeficientError, match='axis none add nothing to the rank'):
        initial_jacobian('paper', only_base)


@pytest.mark.parametrize('kind, axis, words', [
    ('prismatic', 'w', 'give the task axis it moves (x, y, z, -x, -y, -z), or none if it does not move'),
    ('revolute', 'x', 'use z (it turns about the vertical), any, or none (it does not move the end effector)'),
])
def test_axis_errors_mention_none(kind, axis, words):
    with pytest.raises(ParameterError, match='init_joint_axes\\[8\\]') as info:
        dataclasses.replace(PASSIVE, joint_types=PASSIVE.joint_types[:8] + (kind,),
                            joint_axes=PASSIVE.joint_axes[:8] + (axis,))
    assert words in str(info.value)


# --- P_0 = J* J_hat(0)^+ (eq. 11 / A6), hand-computed: with J_hat = I (2 x 2) and xi = 1 the damped
# pseudo-inverse is I (I + I)^-1 = I / 2, so P_0 = J* / 2.

def _p0(J_true):
    from pjm_control.initialization import p0_condition

    return p0_condition(np.asarray(J_true, dtype=float), np.eye(2), xi=1.0)


def test_p0_of_a_matching_estimate():
    c = _p0([[1.0, 0.0], [0.0, 1.0]])  # P_0 = I/2: eigenvalues 1/2, ||I - P_0|| = 1/2
    assert c.min_real_eigenvalue == pytest.approx(0.5) and c.min_symmetric_eigenvalue == pytest.approx(0.5)
    assert c.deviation == pytest.approx(0.5) and c.positive_definite and c.within_eq11


def test_p0_of_a_sign_flipped_axis():
    c = _p0([[1.0, 0.0], [0.0, -1.0]])  # P_0 = diag(1/2, -1/2): ||I - P_0|| = 3/2 <= 1.85
    assert c.min_symmetric_eigenvalue == pytest.approx(-0.5) and not c.positive_definite
    assert c.deviation == pytest.approx(1.5) and c.within_eq11
    c = _p0([[1.0, 0.0], [0.0, -4.0]])  # P_0 = diag(1/2, -2): ||I - P_0|| = 3 > 1.85
    assert c.deviation == pytest.approx(3.0) and not c.within_eq11


def test_p0_positive_eigenvalues_are_not_positive_definiteness():
    # P_0 = [[1/2, 2], [0, 1/2]]: both eigenvalues 1/2, but (P + P^T)/2 = [[1/2, 1], [1, 1/2]] has -1/2
    c = _p0([[1.0, 4.0], [0.0, 1.0]])
    assert c.min_real_eigenvalue == pytest.approx(0.5)
    assert c.min_symmetric_eigenvalue == pytest.approx(-0.5) and not c.positive_definite
