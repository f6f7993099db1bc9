"""Reference scenarios: goals relative to chi(0), the disturbance step, the circle's feed-forward."""

from __future__ import annotations

import numpy as np
import pytest

from pjm_sim.run_config import ScenarioParams
from pjm_sim.scenarios import make_reference

CHI0 = np.array([0.45, 0.0, 0.33])


def test_regulation_goal_is_an_offset_from_chi0():
    ref = make_reference(ScenarioParams(), CHI0)
    chi_d, nu_d = ref(12.3)
    np.testing.assert_allclose(chi_d, CHI0 + np.array([0.4, 0.3, -0.1]))
    assert not nu_d.any()


def test_disturbance_moves_the_goal_at_its_time():
    ref = make_reference(ScenarioParams(scenario='disturbance'), CHI0, sample_time=0.01)
    before, _ = ref(14.99)
    after, nu_d = ref(15.0)
    np.testing.assert_allclose(after - before, [-0.2, 0.2, 0.05])
    assert not nu_d.any()  # no feed-forward for a setpoint jump
    assert ref.step_times() == (0.0, 15.0)


def test_circle_feed_forward_is_the_forward_difference_of_eq_33():
    ts = 0.01
    ref = make_reference(ScenarioParams(scenario='circle'), CHI0, sample_time=ts)
    for k in (0, 7, 1234):
        chi_d, nu_d = ref(k * ts)
        nxt, _ = ref((k + 1) * ts)
        np.testing.assert_allclose(nu_d, (nxt - chi_d) / ts, atol=1e-12)
        assert chi_d[2] == pytest.approx(CHI0[2])
        assert np.linalg.norm(chi_d[:2] - (CHI0[:2] + 0.1)) == pytest.approx(0.2)


def test_circle_without_sample_time_uses_the_derivative():
    ref = make_reference(ScenarioParams(scenario='circle'), CHI0)
    _, nu_d = ref(0.0)
    np.testing.assert_allclose(nu_d, [0.0, 0.2 * 2 * np.pi / 20.0, 0.0], atol=1e-15)


def test_identify_holds_chi0_whatever_the_goal_offset():
    ref = make_reference(ScenarioParams(scenario='identify', goal_offset=(0.4, 0.3, -0.1)), CHI0, sample_time=0.01)
    for t in (0.0, 3.7, 19.99):
        chi_d, nu_d = ref(t)
        np.testing.assert_array_equal(chi_d, CHI0)
        assert not nu_d.any()
    assert ref.step_times() == (0.0,)
