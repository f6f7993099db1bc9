"""Excitation within a disturbance budget: its scale and task share from the current J_hat (issue 22).

A budgeted excitation (:class:`~pjm_control.excitation.NullspaceExcitation` with a :class:`Budget`)
commands ``c (N + rho (I - N)) d`` instead of ``(N + rho_0 (I - N)) d``: every step, the scale
c in (0, 1] of the configured amplitude and the task share rho in [0, rho_max] are chosen so that,
*on the controller's own model* (chi moved by J_hat omega, the current J_hat held), the excitation

* moves the end effector by at most ``rms`` (RMS) and ``peak`` [m] on every task axis, and
* asks no joint j for more than ``acceleration[j]`` [joint unit / s^2].

The bounds are analytic, from the multisine's known spectrum (doc/excitation.md): with
P = N + rho (I - N) = I - (1 - rho) G, G = J^T (J J^T + xi I)^-1 J, and B = J_hat P, component m
of joint l (velocity amplitude A_lm, angular frequency w_lm, phase phi_lm, sampled every Ts) moves
axis i by B_il u_lm sin(...) + B_il u_lm cos(phi'_lm), with u_lm = A_lm Ts / (2 sin(w_lm Ts / 2))
the amplitude of the summed (discrete) sine and the constant its start leaves. Every frequency is
distinct, so per axis::

    rms_i^2 = sum_l B_il^2 sum_m u_lm^2 / 2 + (sum_l B_il sum_m u_lm cos phi'_lm)^2
    peak_i <= sum_l |B_il| sum_m u_lm (1 + |cos phi'_lm|)
    acc_j  <= sum_l |P_jl| sum_m A_lm 2 sin(w_lm Ts / 2) / Ts          (per-sample change / Ts)

all proportional to c. The rule: the amplitude from the acceleration limits, the share from the
deviation budget. c is the largest scale (<= 1) that the limits allow at every share of the grid
(so the share does not change what the joints are asked for), lowered further if the null-space
part alone (rho = 0, its leak xi (J J^T + xi I)^-1 J d) exceeds the deviation budget; rho is then the
largest share up to rho_max (a grid of :data:`SHARE_GRID`, refined as finely once more) whose
deviation at that c fits the budget. What the model
cannot see, (J* - J_hat) P d, is not bounded here; the run's measured cost is
:mod:`pjm_sim.excitation_cost`'s deviation from the unexcited twin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ['SHARE_GRID', 'Budget', 'BudgetChoice', 'Spectrum', 'choose', 'predict']

FloatArray = NDArray[np.float64]
SHARE_GRID = 51
"""Number of task shares 0, rho_max / 50, ..., rho_max tried per step."""


@dataclass(frozen=True)
class Budget:
    """A stated disturbance budget; 0 (or None) leaves a bound out.

    Attributes:
        rms: Largest RMS end-effector deviation per task axis, m.
        peak: Largest peak end-effector deviation per task axis, m.
        acceleration: Largest commanded acceleration per joint (joint unit / s^2), shape (n,), or None.
    """

    rms: float = 0.0
    peak: float = 0.0
    acceleration: FloatArray | None = None


@dataclass(frozen=True)
class Spectrum:
    """Per-joint sums over the multisine's components, for the unit scale c = 1 (see the module).

    Attributes:
        ac2: sum_m u_lm^2 / 2, the mean square of joint l's summed excitation (m^2 or rad^2).
        dc: sum_m u_lm cos phi'_lm, the constant its start leaves.
        peak: sum_m u_lm (1 + abs(cos phi'_lm)), a bound of its largest excursion.
        acceleration: sum_m A_lm 2 sin(w_lm Ts / 2) / Ts, a bound of its per-sample change over Ts.
    """

    ac2: FloatArray
    dc: FloatArray
    peak: FloatArray
    acceleration: FloatArray

    @classmethod
    def of(cls, amplitude: FloatArray, omega: FloatArray, phases: FloatArray, *, sample_time: float,
           first_step: int = 1) -> Spectrum:
        """From the multisine's amplitude per component A (n, M), angular frequencies w (n, M) [rad/s]
        and phases (n, M); the excitation starts at step ``first_step`` (the controller's first
        command after omega(0))."""
        half = 0.5 * omega * sample_time
        u = amplitude * sample_time / (2.0 * np.sin(half))
        # sum_{k >= first} Ts A sin(w k Ts + phi) = u cos(phi + w (first - 1/2) Ts) - u cos(...t...)
        start = np.cos(phases + omega * sample_time * (first_step - 0.5))
        return cls(ac2=np.asarray((u ** 2).sum(axis=1) / 2.0), dc=np.asarray((u * start).sum(axis=1)),
                   peak=np.asarray((u * (1.0 + np.abs(start))).sum(axis=1)),
                   acceleration=np.asarray((amplitude * 2.0 * np.sin(half) / sample_time).sum(axis=1)))


@dataclass(frozen=True)
class BudgetChoice:
    """The scale and share chosen at one step, with what the model predicts for them.

    Attributes:
        scale: c in [0, 1], the factor on the configured amplitude.
        task_share: rho in [0, rho_max].
        rms: Predicted RMS deviation per task axis, m, shape (3,).
        peak: Bound of the peak deviation per task axis, m, shape (3,).
        acceleration: Bound of the commanded acceleration per joint, shape (n,).
    """

    scale: float
    task_share: float
    rms: FloatArray
    peak: FloatArray
    acceleration: FloatArray


def predict(J_hat: FloatArray, xi: float, spectrum: Spectrum,
            shares: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """rms (S, 3), peak (S, 3) and acceleration (S, n) at c = 1 for each share in ``shares`` (S,)."""
    return _evaluate(_gram(J_hat, xi), J_hat, spectrum, np.asarray(shares, dtype=np.float64))


def _gram(J_hat: FloatArray, xi: float) -> FloatArray:
    """G = J^T (J J^T + xi I)^-1 J, so that N = I - G (eq. 12/34's damped pseudo-inverse)."""
    A = J_hat @ J_hat.T
    A[np.diag_indices_from(A)] += xi
    return np.asarray(J_hat.T @ np.linalg.solve(A, J_hat), dtype=np.float64)


def _evaluate(G: FloatArray, J_hat: FloatArray, spectrum: Spectrum,
              shares: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    keep = (1.0 - shares)[:, None, None]
    B = J_hat[None] - keep * (J_hat @ G)[None]  # J_hat P(rho), (S, 3, n)
    P = np.eye(J_hat.shape[1])[None] - keep * G[None]  # (S, n, n)
    rms = np.sqrt((B ** 2) @ spectrum.ac2 + (B @ spectrum.dc) ** 2)
    return rms, np.abs(B) @ spectrum.peak, np.abs(P) @ spectrum.acceleration


def _limit(value: FloatArray, bound: float | FloatArray) -> FloatArray:
    """bound / value per share (the largest c that keeps c value <= bound), the smallest over the last axis."""
    return np.asarray((bound / np.maximum(value, 1e-300)).min(axis=-1), dtype=np.float64)


def _deviation_scales(rms: FloatArray, peak: FloatArray, budget: Budget) -> FloatArray:
    c = np.ones(rms.shape[0])
    if budget.rms > 0.0:
        c = np.minimum(c, _limit(rms, budget.rms))
    if budget.peak > 0.0:
        c = np.minimum(c, _limit(peak, budget.peak))
    return c


def choose(J_hat: FloatArray, xi: float, spectrum: Spectrum, budget: Budget, *, max_share: float) -> BudgetChoice:
    """The scale and task share of this step: c from the acceleration limits, valid at every share of
    the grid (and lowered if rho = 0 already exceeds the deviation budget), then the largest share on
    the grid, refined :data:`SHARE_GRID` times finer, whose deviation at that c fits the budget."""
    G = _gram(J_hat, xi)
    shares = np.linspace(0.0, max_share, SHARE_GRID) if max_share > 0.0 else np.zeros(1)
    rms, peak, acc = _evaluate(G, J_hat, spectrum, shares)
    scale = 1.0
    if budget.acceleration is not None:
        scale = min(scale, float(_limit(acc, budget.acceleration).min()))
    scale = min(scale, float(_deviation_scales(rms[:1], peak[:1], budget)[0]))
    fits = np.flatnonzero(_deviation_scales(rms, peak, budget) >= scale * (1.0 - 1e-12))
    i = int(fits[-1])  # 0 fits by construction
    if i + 1 < shares.size and shares.size > 1:  # refine between the last share that fits and the next
        fine = np.linspace(shares[i], shares[i + 1], SHARE_GRID)
        f_rms, f_peak, f_acc = _evaluate(G, J_hat, spectrum, fine)
        j = int(np.flatnonzero(_deviation_scales(f_rms, f_peak, budget) >= scale * (1.0 - 1e-12))[-1])
        share, rms_i, peak_i, acc_i = float(fine[j]), f_rms[j], f_peak[j], f_acc[j]
    else:
        share, rms_i, peak_i, acc_i = float(shares[i]), rms[i], peak[i], acc[i]
    if not math.isfinite(scale):
        scale = 0.0
    return BudgetChoice(scale, share, scale * rms_i, scale * peak_i, scale * acc_i)
