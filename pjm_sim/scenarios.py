"""The paper's three reference scenarios (Section 4) as functions of sim time.

A :class:`Reference` gives chi_d(t) and nu_d(t) (the feed-forward of eq. 33). Goals are offsets
from the initial end-effector position chi(0); see :mod:`pjm_sim.config` for the chosen values
and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pjm_sim.config import ScenarioParams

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

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Reference position (m) and velocity (m/s) at sim time ``t`` (s)."""
        p = self.params
        chi0 = np.array(self.chi0)
        if p.scenario == 'circle':
            w = 2.0 * math.pi / p.circle_period
            c = chi0 + np.array(p.circle_center_offset)
            r = p.circle_radius
            phase = w * t
            pos = c + np.array([r * math.cos(phase), r * math.sin(phase), 0.0])
            vel = np.array([-r * w * math.sin(phase), r * w * math.cos(phase), 0.0])
            return pos, vel
        goal = chi0 + np.array(p.goal_offset)
        if p.scenario == 'disturbance' and t >= p.disturbance_time:
            goal = goal + np.array(p.disturbance_offset)
        return goal, np.zeros(3)

    def step_times(self) -> tuple[float, ...]:
        """Times at which the reference jumps (t = 0 included)."""
        if self.params.scenario == 'disturbance':
            return (0.0, self.params.disturbance_time)
        return (0.0,)


def make_reference(params: ScenarioParams, chi0: FloatArray) -> Reference:
    """The reference of ``params.scenario`` anchored at ``chi0``."""
    c = np.asarray(chi0, dtype=float).reshape(3)
    return Reference(params, (float(c[0]), float(c[1]), float(c[2])))
