"""The paper's three reference scenarios (Section 4), and ``identify``, as functions of sim time.

A :class:`Reference` gives chi_d(t) and the feed-forward nu_d of eq. (33). Goals are offsets
from the initial end-effector position chi(0); the values are :class:`~pjm_sim.run_config.ScenarioParams`'
defaults (why: README, "Choices the paper leaves open").

Eq. (33) feeds nu_d(k+1), and (A4)-(A6) show what cancels the reference motion in the discrete
loop: Delta chi_d(k+1) = chi_d(k+1) - chi_d(k). With a sample time, nu_d at step k is therefore the
forward difference (chi_d(t + Ts) - chi_d(t)) / Ts of the smooth reference, not its derivative at
t (which lags by half a sample on the circle). A setpoint jump (the disturbance) gets no
feed-forward: nu_d = 0 for piecewise-constant references.

``identify`` (not in the paper; issue 11) regulates to chi(0) itself, so that the end effector
holds still while the controller's null-space excitation teaches J_hat the robot's Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pjm_control.pose import quat_from_rotvec
from pjm_control.rotation import quat_mul
from pjm_sim.run_config import ScenarioParams

__all__ = ['Reference', 'make_reference']

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """chi_d(t), nu_d(t) of one scenario.

    Attributes:
        params: The scenario parameters.
        chi0: Initial end-effector position chi(0) the offsets are taken from, m.
    """

    params: ScenarioParams
    chi0: tuple[float, float, float]
    sample_time: float | None = None
    orientation0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def orientation(self, t: float) -> tuple[float, float, float, float]:
        """Goal orientation at sim time ``t`` as a quaternion (x, y, z, w), for task pose: R_goal = Exp(r) R_0
        (regulation, disturbance; Exp(r2) R_goal after the disturbance), R_0 (circle, identify). The goal
        turns only by jumps, so its feed-forward angular velocity is zero."""
        p = self.params
        if p.scenario in ('circle', 'identify'):
            return self.orientation0
        goal = quat_mul(quat_from_rotvec(p.goal_orientation_offset), self.orientation0)
        if p.scenario == 'disturbance' and t >= p.disturbance_time:
            goal = quat_mul(quat_from_rotvec(p.disturbance_orientation_offset), goal)
        return goal

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Reference position chi_d(t) (m) and feed-forward nu_d (m/s) at sim time ``t`` (s)."""
        p = self.params
        if p.scenario == 'circle':
            pos = self._circle(t)
            if self.sample_time:
                return pos, (self._circle(t + self.sample_time) - pos) / self.sample_time
            w = 2.0 * math.pi / p.circle_period
            r = p.circle_radius
            return pos, np.array([-r * w * math.sin(w * t), r * w * math.cos(w * t), 0.0])
        chi0 = np.array(self.chi0)
        if p.scenario == 'identify':
            return chi0, np.zeros(3)
        goal = chi0 + np.array(p.goal_offset)
        if p.scenario == 'disturbance' and t >= p.disturbance_time:
            goal = goal + np.array(p.disturbance_offset)
        return goal, np.zeros(3)

    def _circle(self, t: float) -> FloatArray:
        p = self.params
        phase = 2.0 * math.pi / p.circle_period * t
        c = np.array(self.chi0) + np.array(p.circle_center_offset)
        return c + np.array([p.circle_radius * math.cos(phase), p.circle_radius * math.sin(phase), 0.0])

    def step_times(self) -> tuple[float, ...]:
        """Times at which the reference jumps (t = 0 included)."""
        if self.params.scenario == 'disturbance':
            return (0.0, self.params.disturbance_time)
        return (0.0,)


def make_reference(params: ScenarioParams, chi0: FloatArray, *, sample_time: float | None = None,
                   orientation0: tuple[float, float, float, float] | None = None) -> Reference:
    """The reference of ``params.scenario`` anchored at ``chi0``.

    Args:
        params: Scenario parameters.
        chi0: Initial end-effector position, m.
        sample_time: Ts for the discrete feed-forward of eq. (33); ``None`` gives the analytic
            derivative instead.
        orientation0: Initial end-effector orientation R_0 (quaternion x, y, z, w), for task pose.
    """
    c = np.asarray(chi0, dtype=float).reshape(3)
    if orientation0 is None:
        return Reference(params, (float(c[0]), float(c[1]), float(c[2])), sample_time or None)
    x, y, z, w = (float(v) for v in orientation0)
    return Reference(params, (float(c[0]), float(c[1]), float(c[2])), sample_time or None, (x, y, z, w))
