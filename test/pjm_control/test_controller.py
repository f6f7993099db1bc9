"""One control step against the equations, and a closed loop on an analytic model."""

from __future__ import annotations

import numpy as np
import pytest

from kinematic_model import Q0, closed_loop, forward, jacobian
from pjm_control.controller import PJMController
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import InvalidInputError
from pjm_control.estimator import estimation_error, pjm_update
from pjm_control.fren import fren_gains
from pjm_control.law import control_law, damped_pinv, saturate

GOAL_OFFSET = np.array([0.3, -0.25, -0.1])


def test_first_step_commands_omega_0_and_keeps_J0():
    p = ControllerParams()
    c = PJMController(p)
    out = c.step(Q0, forward(Q0), forward(Q0) + GOAL_OFFSET)
    np.testing.assert_array_equal(out.omega, np.full(8, 0.2))
    np.testing.assert_array_equal(out.J_hat, c.J0)
    np.testing.assert_allclose(out.fren_input, (p.c1 + p.c2) * -GOAL_OFFSET)


def test_step_equals_the_equations():
    p = ControllerParams()
    c = PJMController(p)
    rng = np.random.default_rng(0)
    q_prev, chi_prev = Q0, forward(Q0)
    goal = chi_prev + GOAL_OFFSET
    first = c.step(q_prev, chi_prev, goal)
    q = q_prev + first.omega * p.sample_time + rng.normal(scale=1e-4, size=8)
    chi = forward(q)
    nu_d = np.array([0.01, -0.02, 0.0])
    out = c.step(q, chi, goal, nu_d)
    J = pjm_update(first.J_hat, (q - q_prev) / p.sample_time, (chi - chi_prev) / p.sample_time,
                   eta=np.array(p.eta), mu=p.mu)
    e = chi - goal
    s = p.c1 * e + p.c2 * first.error
    K = fren_gains(p.frens(), s)
    omega = saturate(control_law(damped_pinv(J, p.xi), K, e, nu_d), p.omega_sat)
    np.testing.assert_allclose(out.J_hat, J, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out.fren_input, s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out.gains, K, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out.omega, omega, rtol=0, atol=1e-12)


def test_commanded_source_feeds_the_previous_command():
    p = ControllerParams(omega_source='commanded')
    c = PJMController(p)
    first = c.step(Q0, forward(Q0), forward(Q0))
    q = Q0 + 0.5 * first.omega * p.sample_time  # the joints moved half as much as commanded
    out = c.step(q, forward(q), forward(Q0))
    J = pjm_update(c.J0, first.omega, (forward(q) - forward(Q0)) / p.sample_time, eta=np.array(p.eta), mu=p.mu)
    np.testing.assert_allclose(out.J_hat, J, atol=1e-15)


def test_closed_loop_regulates_to_the_goal():
    p = ControllerParams()
    c, q, outs = closed_loop(p, 40.0, goal_offset=GOAL_OFFSET)
    err = np.array([o.error for o in outs])
    assert np.all(np.abs(err[-200:]) < 0.01)
    assert np.abs(err[-1]).max() < 1e-4
    assert max(np.abs(o.omega).max() for o in outs) <= p.omega_sat
    assert estimation_error(jacobian(q), c.J_hat) < estimation_error(jacobian(Q0), c.J0)


def test_zero_initialization_is_worse():
    _, _, paper = closed_loop(ControllerParams(), 40.0, goal_offset=GOAL_OFFSET)
    _, _, zero = closed_loop(ControllerParams(init_method='zero'), 40.0, goal_offset=GOAL_OFFSET)
    assert np.abs(zero[-1].error).max() > 10 * np.abs(paper[-1].error).max()


def test_non_finite_input_is_refused_and_state_kept():
    c = PJMController(ControllerParams())
    c.step(Q0, forward(Q0), forward(Q0))
    before = c.J_hat.copy()
    bad = Q0.copy()
    bad[4] = np.nan
    with pytest.raises(InvalidInputError, match=r'q\[4\] is nan'):
        c.step(bad, forward(Q0), forward(Q0))
    with pytest.raises(InvalidInputError, match='chi must be a vector of 3'):
        c.step(Q0, np.zeros(2), forward(Q0))
    assert c.k == 1
    np.testing.assert_array_equal(c.J_hat, before)


def test_reset_restores_J0_and_repeats_exactly():
    p = ControllerParams()
    c = PJMController(p)
    goal = forward(Q0) + GOAL_OFFSET

    def trajectory():
        q, out = Q0.copy(), []
        for _ in range(50):
            o = c.step(q, forward(q), goal)
            q = q + o.omega * p.sample_time
            out.append(o.omega)
        return np.array(out)

    a = trajectory()
    c.reset()
    np.testing.assert_array_equal(c.J_hat, c.J0)
    np.testing.assert_array_equal(trajectory(), a)


def test_outputs_are_not_aliased_to_caller_buffers():
    c = PJMController(ControllerParams())
    q = Q0.copy()
    c.step(q, forward(q), forward(q))
    q[:] = 99.0  # the caller reuses its buffer
    out = c.step(Q0, forward(Q0), forward(Q0))
    assert np.abs(out.omega).max() <= 0.6 and np.all(np.isfinite(out.J_hat))
    with pytest.raises(ValueError):
        out.J_hat[0, 0] = 1.0


def test_set_params_keeps_the_estimate():
    c = PJMController(ControllerParams())
    c.step(Q0, forward(Q0), forward(Q0) + GOAL_OFFSET)
    q = Q0 + 0.002
    c.step(q, forward(q), forward(Q0) + GOAL_OFFSET)
    J = c.J_hat.copy()
    c.set_params(ControllerParams(xi=0.1))
    assert c.params.xi == 0.1 and c.k == 2
    np.testing.assert_array_equal(c.J_hat, J)
    with pytest.raises(ValueError, match='number of joints'):
        c.set_params(ControllerParams(joint_names=('a',), init_joint_types=('revolute',),
                                      init_joint_axes=('any',), init_b0=(0.1,), init_c0=(0.1,),
                                      init_d0=(0.1,)))


@pytest.mark.parametrize('source', ['measured', 'commanded'])
@pytest.mark.parametrize('field', ['q', 'chi', 'chi_d', 'nu_d'])
@pytest.mark.parametrize('at_step', [0, 1])
@pytest.mark.parametrize('bad', [np.nan, np.inf])
def test_every_non_finite_input_is_refused(field, at_step, bad, source):
    c = PJMController(ControllerParams(omega_source=source))
    args = {'q': Q0.copy(), 'chi': forward(Q0), 'chi_d': forward(Q0) + GOAL_OFFSET, 'nu_d': np.zeros(3)}
    for _ in range(at_step):
        c.step(**args)
    J = c.J_hat.copy()
    args[field] = args[field].copy()
    args[field][1] = bad
    with pytest.raises(InvalidInputError, match=rf'{field}\[1\] is'):
        c.step(**args)
    assert c.k == at_step
    np.testing.assert_array_equal(c.J_hat, J)


def test_axis_none_joint_starts_at_zero_and_is_never_commanded():
    """A 9th joint that does not move the end effector (axis none): its zero column is a fixed point
    of eq. (4) and eq. (34) once omega(0) leaves it still; the other joints regulate as before."""
    base = ControllerParams()
    p = base.replace(joint_names=base.joint_names + ('finger',),
                     init_joint_types=base.init_joint_types + ('prismatic',),
                     init_joint_axes=base.init_joint_axes + ('none',), init_b0=base.init_b0 + (0.0,),
                     init_c0=base.init_c0 + (0.0,), init_d0=base.init_d0 + (0.0,))
    c = PJMController(p)
    q = np.append(Q0, 0.01)
    goal = forward(Q0) + GOAL_OFFSET
    omegas = []
    for _ in range(int(round(10.0 / p.sample_time))):
        out = c.step(q, forward(q[:8]), goal)
        omegas.append(out.omega)
        q = q + out.omega * p.sample_time
    omegas_a = np.array(omegas)
    np.testing.assert_array_equal(omegas_a[0], [0.2] * 8 + [0.0])
    np.testing.assert_array_equal(omegas_a[:, 8], 0.0)
    np.testing.assert_array_equal(c.J_hat[:, 8], 0.0)
    assert q[8] == 0.01 and np.abs(out.error).max() < 0.01
