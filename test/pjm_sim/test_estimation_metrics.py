"""The estimator keys of report.json on synthetic runs whose answers are known (issue 21)."""

from __future__ import annotations

import numpy as np
import pytest

from pjm_control.controller_params import ControllerParams
from pjm_sim.analysis import RunData
from pjm_sim.estimation_metrics import ESTIMATOR_KEYS, estimator_metrics, markdown_rows
from pjm_sim.run_config import RunConfig

TS, STEPS, C = 0.01, 401, 0.2
NAMES = ('a', 'b', 'c', 'd')
HADAMARD = np.array([[1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]], dtype=float)
J_TRUE = np.array([[0.3, 0.0, 0.1, 0.2], [0.0, 0.4, 0.0, 0.1], [0.1, 0.1, 0.5, 0.0]])


def _run(J_hat: np.ndarray, *, omega_rows: np.ndarray | None = None) -> RunData:
    """Joints moving with omega(k) cycling through the rows of C * H4 (mean omega omega^T = C^2 I)."""
    rows = C * HADAMARD if omega_rows is None else omega_rows
    omega = np.array([rows[k % len(rows)] for k in range(STEPS - 1)])
    q = np.vstack([np.zeros(4), np.cumsum(omega * TS, axis=0)])
    ee = q @ J_TRUE.T  # a constant Jacobian: nu = J* omega exactly
    zeros3 = np.zeros((STEPS, 3))
    config = RunConfig(controller=ControllerParams(
        joint_names=NAMES, init_joint_types=('revolute',) * 4, init_joint_axes=('any',) * 4, init_b0=(0.0,) * 4,
        init_c0=(0.0,) * 4, init_d0=(0.0,) * 4, init_method='zero', estimator='rls'))
    return RunData(t=np.arange(STEPS) * TS, error=zeros3, reference=zeros3, reference_velocity=zeros3, ee=ee,
                   gains=zeros3, fren_input=zeros3, q=q, dq=q, omega=np.vstack([omega, omega[-1:]]), J_hat=J_hat,
                   J_true=np.repeat(J_TRUE[None], STEPS, axis=0), joint_names=NAMES, config=config, metadata={},
                   has_params=True, state_joint_names=NAMES)


def test_a_half_sized_estimate_has_relative_error_one_half_everywhere() -> None:
    out = estimator_metrics(_run(np.repeat(0.5 * J_TRUE[None], STEPS, axis=0)), None)
    assert out['estimator'] == 'rls'
    assert out['relative_estimation_error_final'] == pytest.approx(0.5)
    assert out['relative_estimation_error_at_s'] == {'1': pytest.approx(0.5), '2': pytest.approx(0.5),
                                                     '5': None, '10': None, '20': None}
    held = out['held_out_prediction_error']
    assert held['relative'] == pytest.approx(0.5) and held['relative_final'] == pytest.approx(0.5)
    exc = out['excitation_eigenvalue_min']
    assert exc['min'] == pytest.approx(C ** 2) and exc['final'] == pytest.approx(C ** 2)
    assert len(markdown_rows(out)) == 5


def test_the_held_out_estimate_is_one_window_old() -> None:
    """J_hat exact from 2 s on: predictions of steps after 3 s are exact, those before are not."""
    J_hat = np.repeat(np.zeros_like(J_TRUE)[None], STEPS, axis=0)
    J_hat[200:] = J_TRUE
    held = estimator_metrics(_run(J_hat), None)['held_out_prediction_error']
    assert held['relative_final'] == pytest.approx(0.0, abs=1e-12)
    assert held['relative'] == pytest.approx(np.sqrt(200 / 300))  # steps 101..300 of 101..400 use J_hat = 0


def test_an_unexcited_direction_gives_a_zero_eigenvalue() -> None:
    rows = C * HADAMARD[:3] * np.array([1.0, 1.0, 1.0, 0.0])  # joint d never moves
    exc = estimator_metrics(_run(np.repeat(J_TRUE[None], STEPS, axis=0), omega_rows=rows), None)[
        'excitation_eigenvalue_min']
    assert exc['min'] == pytest.approx(0.0, abs=1e-12) and exc['median'] == pytest.approx(0.0, abs=1e-12)


def test_the_eq41_level_is_crossed_when_the_series_says() -> None:
    data = _run(np.repeat(J_TRUE[None], STEPS, axis=0))
    eps = np.linspace(0.3, 0.0, STEPS)
    out = estimator_metrics(data, eps)
    first = int(np.flatnonzero(eps < 0.143)[0])
    assert out['estimation_error_first_below_0_143_s'] == pytest.approx(first * TS)


def test_the_keys_are_the_documented_ones() -> None:
    out = estimator_metrics(_run(np.repeat(J_TRUE[None], STEPS, axis=0)), None)
    assert tuple(out) == ESTIMATOR_KEYS
