"""The budgeted excitation (issue 22): on the model it is derived from (the end effector moved by
J_hat omega, J_hat held), the chosen scale and task share keep the RMS and peak end-effector
deviation and every joint's commanded acceleration within the stated budget, and a binding bound
is met closely (the budget is used, not dodged by a zero excitation)."""

from __future__ import annotations

import numpy as np
import pytest

from kinematic_model import Q0, jacobian
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.excitation import NullspaceExcitation
from pjm_control.excitation_budget import Budget, choose

TS = 0.01
J = jacobian(Q0)
STEPS = 6000  # 60 s: the finite-window RMS of the 16 distinct sines is within ~1 % of its limit


def _excitation(budget: Budget, *, task_share: float = 1.0, band: tuple[float, float] = (2.0, 8.0)
                ) -> NullspaceExcitation:
    return NullspaceExcitation(amplitude=np.full(8, 0.4), components=2, band=band, seed=0, sample_time=TS,
                               duration=0.0, fade=0.0, stop_residual=0.0, residual_window=1.0, omega_sat=10.0,
                               xi=0.01, task_share=task_share, budget=budget)


def _open_loop(exc: NullspaceExcitation) -> tuple[np.ndarray, np.ndarray]:
    """Deviation chi(k) - chi(0) (k = 1..STEPS) of the model under the excitation alone, and the commands."""
    parts = np.array([exc.command(k, J, np.zeros(8))[1] for k in range(1, STEPS + 1)])
    return np.cumsum(parts @ J.T, axis=0) * TS, parts


@pytest.mark.parametrize('rms, peak', [(1e-3, 5e-3), (1e-3, 0.0), (0.0, 2e-3), (3e-4, 1e-3)])
def test_deviation_budget_is_respected_on_the_model_and_used(rms: float, peak: float) -> None:
    exc = _excitation(Budget(rms, peak))
    dev, _ = _open_loop(exc)
    choice = exc.last_choice
    assert choice is not None and choice.scale > 0.0
    measured_rms, measured_peak = np.sqrt(np.mean(dev ** 2, axis=0)), np.abs(dev).max(axis=0)
    np.testing.assert_allclose(measured_rms, choice.rms, rtol=0.02)  # the prediction is the model's RMS
    if rms:
        assert np.all(measured_rms <= rms * 1.02)
    if peak:
        assert np.all(measured_peak <= peak)
    # The binding bound is met closely: the largest share (or scale) that fits was taken.
    used = max(measured_rms.max() / rms if rms else 0.0, choice.peak.max() / peak if peak else 0.0)
    assert used > 0.95, used


def test_acceleration_limits_are_respected_and_bind() -> None:
    limits = np.array([1.0, 1.0, 1.5, 3.0, 3.0, 3.0, 3.0, 3.0])
    exc = _excitation(Budget(acceleration=limits), task_share=0.3)
    _, parts = _open_loop(exc)
    acc = np.abs(np.diff(parts, axis=0)).max(axis=0) / TS
    assert np.all(acc <= limits * (1 + 1e-12)), acc / limits
    assert exc.last_choice is not None and exc.last_choice.scale < 1.0
    assert (acc / limits).max() > 0.8  # a joint nears its limit: the scale is not needlessly small
    assert exc.last_choice.task_share == pytest.approx(0.3)  # no deviation budget: the full share


def test_a_loose_budget_keeps_the_configured_amplitude_and_share() -> None:
    exc = _excitation(Budget(1.0, 1.0, np.full(8, 1e6)), task_share=0.3)
    choice = choose(J, 0.01, exc.spectrum, Budget(1.0, 1.0, np.full(8, 1e6)), max_share=0.3)
    assert (choice.scale, choice.task_share) == (1.0, pytest.approx(0.3))
    plain = NullspaceExcitation(amplitude=np.full(8, 0.4), components=2, band=(2.0, 8.0), seed=0, sample_time=TS,
                                duration=0.0, fade=0.0, stop_residual=0.0, residual_window=1.0, omega_sat=10.0,
                                xi=0.01, task_share=0.3)
    np.testing.assert_allclose(exc.command(7, J, np.zeros(8))[1], plain.command(7, J, np.zeros(8))[1], atol=1e-15)


def test_no_budget_parameter_means_no_budget() -> None:
    assert ControllerParams(excitation='nullspace').excitation_budget() is None
    p = ControllerParams(excitation='nullspace', excitation_budget_rms=1e-3,
                         joint_acceleration_limits=(1.0,) * 8)
    budget = p.excitation_budget()
    assert budget is not None and budget.rms == 1e-3 and budget.peak == 0.0
    np.testing.assert_array_equal(budget.acceleration, np.ones(8))


@pytest.mark.parametrize('change, key', [
    ({'joint_acceleration_limits': (1.0, 2.0)}, 'joint_acceleration_limits'),
    ({'joint_acceleration_limits': (1.0,) * 7 + (0.0,)}, 'joint_acceleration_limits[7]'),
    ({'excitation_budget_rms': -1e-3}, 'excitation_budget_rms'),
    ({'excitation_budget_rms': 2e-3, 'excitation_budget_peak': 1e-3}, 'excitation_budget_peak'),
])
def test_bad_budget_parameters_are_refused_in_one_line(change: dict[str, object], key: str) -> None:
    with pytest.raises(ParameterError) as info:
        ControllerParams(**change)  # type: ignore[arg-type]
    assert info.value.key == key
    assert '\n' not in str(info.value)
