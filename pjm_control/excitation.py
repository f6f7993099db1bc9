"""Null-space excitation of the joint command, so that the PJM update (eq. 4) can learn J*.

The youBot is redundant (n = 8 joints, m = 3 task axes): joint motion in the null space of J_hat
does not move the end effector to first order, so any end-effector motion it causes is model
error, exactly what eq. (4) corrects. The command becomes

    omega(k) = sat(omega_task(k) + s(k) (N(k) + rho (I - N(k))) d(k))
    omega_task = -J_hat_dagger (K_s e - nu_d)

with N = I - J_hat_dagger J_hat built from the damped pseudo-inverse of eq. (12)/(34)
(J_hat N = xi (J_hat J_hat^T + xi I)^-1 J_hat, i.e. ~0 up to xi), d(k) a seeded multisine,
rho the ``task_share`` of d kept outside the null space (null-space motion alone cannot reveal
errors of the form J* = A J_hat: doc/excitation.md) and s(k) in [0, 1] the task-priority
scale: the largest s for which no joint leaves [-omega_sat, omega_sat] that the task alone
keeps inside; s = 0 while the task alone saturates.

d_j(t) = g(t) a_j (1/M) sum_m sin(2 pi f_jm t + phi_jm): M components per joint, every frequency
of every joint distinct (stratified over the band, so distinct by construction), phases uniform,
both from one seed; ``|d_j| <= a_j``. The envelope g is 1, then a cosine fade over ``fade`` seconds
that ends at ``duration`` (0: never ends). The adaptive rule fades early: once the low-passed
relative prediction residual ||nu - J_hat omega|| / ||omega|| falls below ``stop_residual``,
the fade starts at that step (and the excitation stays off).

With a :class:`~pjm_control.excitation_budget.Budget` the command is ``c (N + rho (I - N)) d``,
c and rho chosen every step from the budget and the current J_hat
(:mod:`pjm_control.excitation_budget`); ``task_share`` is then the largest rho it may choose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pjm_control.excitation_budget import Budget, BudgetChoice, Spectrum, choose
from pjm_control.law import saturate

__all__ = [
    'EXCITATIONS',
    'MIN_RESIDUAL_OMEGA',
    'NullspaceExcitation',
    'multisine_plan',
    'nullspace_projector',
    'priority_scale',
    'project_nullspace',
]

FloatArray = NDArray[np.float64]
EXCITATIONS = ('none', 'nullspace')
"""The choices of the ``excitation`` parameter."""
MIN_RESIDUAL_OMEGA = 1e-3
"""||omega|| (m/s or rad/s) below which a step does not update the residual filter (no information)."""


def multisine_plan(n: int, *, components: int, band: tuple[float, float],
                   seed: int) -> tuple[FloatArray, FloatArray]:
    """Frequencies (Hz) and phases (rad) of the multisine, each of shape (n, components).

    The band is cut into n * components equal bins; a seeded permutation gives each (joint,
    component) one bin and a uniform frequency inside it, so no two frequencies are equal.
    """
    rng = np.random.default_rng(seed)
    count = n * components
    low, high = band
    width = (high - low) / count
    bins = rng.permutation(count)
    freqs = low + width * (bins + rng.uniform(0.05, 0.95, count))
    phases = rng.uniform(0.0, 2.0 * math.pi, count)
    return freqs.reshape(n, components), phases.reshape(n, components)


def nullspace_projector(J_hat: FloatArray, xi: float) -> FloatArray:
    """N = I - J_hat_dagger J_hat with the damped pseudo-inverse of eq. (12)/(34) (n x n)."""
    A = J_hat @ J_hat.T
    A[np.diag_indices_from(A)] += xi
    return np.asarray(np.eye(J_hat.shape[1]) - J_hat.T @ np.linalg.solve(A, J_hat), dtype=np.float64)


def project_nullspace(J_hat: FloatArray, xi: float, d: FloatArray, *, task_share: float = 0.0) -> FloatArray:
    """(N + rho (I - N)) d = d - (1 - rho) J^T (J J^T + xi I)^-1 J d, through an m x m solve.

    ``task_share`` rho = 0 gives the null-space projection N d; rho > 0 keeps that share of the
    row-space (end-effector moving) part of d.
    """
    A = J_hat @ J_hat.T
    A[np.diag_indices_from(A)] += xi
    return np.asarray(d - (1.0 - task_share) * (J_hat.T @ np.linalg.solve(A, J_hat @ d)), dtype=np.float64)


def priority_scale(omega_task: FloatArray, excitation: FloatArray, omega_sat: float) -> float:
    """Largest s in [0, 1] with ``|omega_task + s excitation| <= omega_sat`` on every joint.

    0 when the task alone already leaves the saturation box: the excitation never makes the
    task command clip, and never changes a command the task saturates.
    """
    if float(np.max(np.abs(omega_task))) > omega_sat:
        return 0.0
    moving = np.abs(excitation) > 0.0
    if not np.any(moving):
        return 1.0
    ex = excitation[moving]
    room = (omega_sat - np.sign(ex) * omega_task[moving]) / np.abs(ex)
    return float(min(1.0, max(0.0, float(room.min()))))


@dataclass(frozen=True)
class _Plan:
    amplitude: FloatArray  # (n,), m/s or rad/s
    omega: FloatArray  # (n, M) angular frequencies, rad/s
    phases: FloatArray  # (n, M)
    sample_time: float
    duration: float
    fade: float
    stop_residual: float
    residual_window: float
    task_share: float
    omega_sat: float
    xi: float


class NullspaceExcitation:
    """The excitation term of one controller (its adaptive state is reset with the controller).

    Args:
        amplitude: a_j per joint (m/s or rad/s), shape (n,).
        components: Sines per joint M.
        band: Frequency band [low, high] in Hz.
        seed: Seed of the frequencies and phases.
        sample_time: Ts (s); d(k) is evaluated at t = k Ts.
        duration: Time at which the excitation has faded out (s); 0: never.
        fade: Length of the cosine fade-out (s).
        stop_residual: Relative residual below which the fade starts early (0: off).
        residual_window: Time constant of the residual's low-pass filter (s).
        omega_sat: Per-joint saturation (m/s or rad/s).
        xi: Damping factor of the pseudo-inverse.
        task_share: Share rho of d's row-space part kept (0: pure null space); with a budget the
            largest share it may choose.
        budget: Disturbance budget that scales the excitation every step (None: the fixed amplitude
            and share).
    """

    def __init__(self, *, amplitude: FloatArray, components: int, band: tuple[float, float], seed: int,
                 sample_time: float, duration: float, fade: float, stop_residual: float,
                 residual_window: float, omega_sat: float, xi: float, task_share: float = 0.0,
                 budget: Budget | None = None) -> None:
        amp = np.asarray(amplitude, dtype=np.float64)
        freqs, phases = multisine_plan(amp.size, components=components, band=band, seed=seed)
        self._plan = _Plan(amp / components, 2.0 * math.pi * freqs, phases, sample_time, duration, fade,
                           stop_residual, residual_window, task_share, omega_sat, xi)
        self._budget = budget
        per_component = np.repeat((amp / components)[:, None], components, axis=1)
        self._spectrum = Spectrum.of(per_component, self._plan.omega, phases, sample_time=sample_time)
        self._choice: BudgetChoice | None = None
        self.reset()

    @property
    def spectrum(self) -> Spectrum:
        """The multisine's per-joint spectrum sums at scale 1 (:class:`~pjm_control.excitation_budget.Spectrum`)."""
        return self._spectrum

    @property
    def last_choice(self) -> BudgetChoice | None:
        """The budget's choice at the last excited step (None without a budget, or before one)."""
        return self._choice

    @property
    def frequencies_hz(self) -> FloatArray:
        """The multisine frequencies, (n, M), Hz."""
        return self._plan.omega / (2.0 * math.pi)

    @property
    def fade_start(self) -> float | None:
        """Sim time at which the fade-out starts (None: never, duration 0 and not stopped)."""
        return self._fade_start

    def reset(self) -> None:
        """Back to k = 0: full envelope, residual filter empty."""
        p = self._plan
        self._fade_start: float | None = max(0.0, p.duration - p.fade) if p.duration > 0.0 else None
        self._residual: float | None = None
        self._choice = None

    def envelope(self, t: float) -> float:
        """g(t) in [0, 1]: 1, then a cosine fade of ``fade`` s from :attr:`fade_start`, then 0."""
        start = self._fade_start
        if start is None or t <= start:
            return 1.0
        fade = self._plan.fade
        if fade <= 0.0 or t >= start + fade:
            return 0.0
        return 0.5 * (1.0 + math.cos(math.pi * (t - start) / fade))

    def signal(self, k: int) -> FloatArray:
        """d(k) before projection and priority scaling, shape (n,)."""
        p = self._plan
        t = k * p.sample_time
        g = self.envelope(t)
        if g == 0.0:
            return np.zeros(p.amplitude.size)
        return np.asarray(g * p.amplitude * np.sin(p.omega * t + p.phases).sum(axis=1), dtype=np.float64)

    def observe(self, k: int, residual_norm: float, omega_norm: float) -> None:
        """Feed one step's prediction residual ||nu - J_hat(k-1) omega|| and ||omega|| (adaptive rule)."""
        p = self._plan
        if p.stop_residual <= 0.0 or omega_norm < MIN_RESIDUAL_OMEGA:
            return
        ratio = residual_norm / omega_norm
        prev = self._residual
        a = min(1.0, p.sample_time / p.residual_window)
        self._residual = ratio if prev is None else prev + a * (ratio - prev)
        t = k * p.sample_time
        started = self._fade_start is not None and t >= self._fade_start
        if not started and self._residual < p.stop_residual and t >= p.residual_window:
            self._fade_start = t

    def command(self, k: int, J_hat: FloatArray, omega_task: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The saturated command and its excitation part s N d at step k.

        Returns:
            ``(omega, part)``: ``omega = sat(omega_task + part)``, ``part = s N d``.
        """
        p = self._plan
        d = self.signal(k)
        if not np.any(d):
            return saturate(omega_task, p.omega_sat), d
        share = p.task_share
        if self._budget is not None:
            choice = choose(J_hat, p.xi, self._spectrum, self._budget, max_share=share)
            self._choice = choice
            d, share = choice.scale * d, choice.task_share
        nd = project_nullspace(J_hat, p.xi, d, task_share=share)
        part = priority_scale(omega_task, nd, p.omega_sat) * nd
        return saturate(omega_task + part, p.omega_sat), part
