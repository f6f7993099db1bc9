"""An analytic youBot-like kinematic model for closed-loop tests of the core (no PyBullet)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pjm_control.controller import ControlOutput, PJMController
from pjm_control.controller_params import ControllerParams

# Mount offset and link lengths of a youBot-like arm (m), test values only.
MOUNT = np.array([0.143, 0.0, 0.046 + 0.084 + 0.147])
LINKS = (0.155, 0.135, 0.218)
Q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.6, 0.9, 0.5, 0.0])


def forward(q: np.ndarray) -> np.ndarray:
    """End-effector position of the model: base (x, y, yaw) + yaw/pitch/pitch/pitch/roll arm."""
    x, y, th, q1, q2, q3, q4, _ = q
    l1, l2, l3 = LINKS
    a2, a3, a4 = q2, q2 + q3, q2 + q3 + q4
    r = l1 * np.sin(a2) + l2 * np.sin(a3) + l3 * np.sin(a4)
    h = l1 * np.cos(a2) + l2 * np.cos(a3) + l3 * np.cos(a4)
    c, s = np.cos(th), np.sin(th)
    mx, my = c * MOUNT[0] - s * MOUNT[1], s * MOUNT[0] + c * MOUNT[1]
    yaw = th + q1
    return np.array([x + mx + r * np.cos(yaw), y + my + r * np.sin(yaw), MOUNT[2] + h])


def jacobian(q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """Central-difference position Jacobian of :func:`forward`."""
    J = np.zeros((3, q.size))
    for j in range(q.size):
        dq = np.zeros(q.size)
        dq[j] = h
        J[:, j] = (forward(q + dq) - forward(q - dq)) / (2 * h)
    return J


def closed_loop(params: ControllerParams, seconds: float, *, q0: np.ndarray = Q0,
                goal_offset: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[PJMController, np.ndarray, list[Any]]:
    """Drive the model from ``q0`` to ``forward(q0) + goal_offset`` (a zero offset holds chi(0), the
    identify scenario) for ``seconds``; the plant integrates q += omega Ts exactly.

    Returns:
        The controller, the final q and every step's :class:`~pjm_control.controller.ControlOutput`.
    """
    c = PJMController(params)
    q = q0.copy()
    goal = forward(q) + np.asarray(goal_offset, dtype=float)
    outs: list[ControlOutput] = []
    for _ in range(int(round(seconds / params.sample_time))):
        out = c.step(q, forward(q), goal)
        outs.append(out)
        q = q + out.omega * params.sample_time
    return c, q, outs
