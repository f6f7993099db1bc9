"""Benchmark: one PJM/FREN control step against the same arithmetic written for speed.

The floor is the step's maths in plain Python floats (PJM update eq. 4, FREN gains eqs. 27-29
with triangular memberships, the 3x3 damped solve of eq. 34, eq. 32 and saturation), with no
validation and no numpy: what the arithmetic itself costs in Python here. Not a test.

    .venv/bin/python benchmarks/bench_controller.py [--json]
"""

from __future__ import annotations

import argparse

import numpy as np
from _rows import Row, emit, median_time

from pjm_control.controller import PJMController
from pjm_control.controller_params import ControllerParams


def _tri_gain(s: float, a: float, b: float, beta: tuple[float, ...]) -> float:
    if s <= -b:
        return beta[0]
    if s >= b:
        return beta[4]
    if s < -a:
        w = (s + b) / (b - a)
        return beta[0] * (1.0 - w) + beta[1] * w
    if s < 0.0:
        w = (s + a) / a
        return beta[1] * (1.0 - w) + beta[2] * w
    if s < a:
        w = s / a
        return beta[2] * (1.0 - w) + beta[3] * w
    w = (s - a) / (b - a)
    return beta[3] * (1.0 - w) + beta[4] * w


class FloorStep:
    """The control step's arithmetic in plain floats (the benchmark's floor)."""

    def __init__(self, params: ControllerParams, J0: np.ndarray) -> None:
        self.p = params
        self.J = [list(map(float, row)) for row in J0]
        self.q_prev: list[float] | None = None
        self.chi_prev: list[float] = []
        self.e_prev: list[float] = []
        self.betas = params.betas()

    def __call__(self, q: list[float], chi: list[float], chi_d: list[float]) -> list[float]:
        p, J = self.p, self.J
        inv = 1.0 / p.sample_time
        if self.q_prev is not None:
            w = [(a - b) * inv for a, b in zip(q, self.q_prev)]
            nu = [(a - b) * inv for a, b in zip(chi, self.chi_prev)]
            d = p.mu + sum(v * v for v in w)
            for i in range(3):
                row = J[i]
                r = (nu[i] - sum(a * b for a, b in zip(row, w))) * p.eta[i] / d
                J[i] = [a + r * b for a, b in zip(row, w)]
        e = [a - b for a, b in zip(chi, chi_d)]
        if self.q_prev is None:
            self.q_prev, self.chi_prev, self.e_prev = q, chi, e
            return [p.omega_0] * len(q)
        k = [_tri_gain(p.c1 * e[i] + p.c2 * self.e_prev[i], p.fren_small[i], p.fren_large[i], self.betas[i])
             for i in range(3)]
        u = [k[i] * e[i] for i in range(3)]
        j0, j1, j2 = J
        a = sum(x * x for x in j0) + p.xi
        b = sum(x * y for x, y in zip(j0, j1))
        c = sum(x * y for x, y in zip(j0, j2))
        dd = sum(x * x for x in j1) + p.xi
        ee = sum(x * y for x, y in zip(j1, j2))
        f = sum(x * x for x in j2) + p.xi
        c00, c01, c02 = dd * f - ee * ee, c * ee - b * f, b * ee - c * dd
        c11, c12, c22 = a * f - c * c, b * c - a * ee, a * dd - b * b
        det = -1.0 / (a * c00 + b * c01 + c * c02)
        y0 = (c00 * u[0] + c01 * u[1] + c02 * u[2]) * det
        y1 = (c01 * u[0] + c11 * u[1] + c12 * u[2]) * det
        y2 = (c02 * u[0] + c12 * u[1] + c22 * u[2]) * det
        sat = p.omega_sat
        omega = [min(max(y0 * x0 + y1 * x1 + y2 * x2, -sat), sat) for x0, x1, x2 in zip(j0, j1, j2)]
        self.q_prev, self.chi_prev, self.e_prev = q, chi, e
        return omega


def check_floor(params: ControllerParams, rng: np.random.Generator) -> float:
    """Largest difference between the controller's and the floor's commands over 200 steps."""
    controller = PJMController(params)
    floor = FloorStep(params, controller.J0)
    q, chi, goal = np.zeros(8), np.array([0.45, 0.0, 0.33]), np.array([0.85, 0.3, 0.23])
    worst = 0.0
    for _ in range(200):
        omega = controller.step(q, chi, goal).omega
        worst = max(worst, float(np.max(np.abs(omega - np.array(floor(q.tolist(), chi.tolist(), goal.tolist()))))))
        q = q + omega * params.sample_time
        chi = chi + rng.normal(scale=1e-3, size=3)
    return worst


def rows(*, calls: int = 5000) -> list[Row]:
    """Measure the step and its floor on the same inputs."""
    rng = np.random.default_rng(0)
    params = ControllerParams()
    worst = check_floor(params, rng)
    if worst > 1e-9:
        raise SystemExit(f'the floor does not compute the step (max |difference| {worst:.3g})')
    controller = PJMController(params)
    floor = FloorStep(params, controller.J0)
    q0, chi, goal = np.zeros(8), np.array([0.45, 0.0, 0.33]), np.array([0.85, 0.3, 0.23])
    qs = [q0 + rng.normal(scale=1e-3, size=8) for _ in range(64)]
    qs_list = [q.tolist() for q in qs]
    chi_l, goal_l = chi.tolist(), goal.tolist()
    controller.step(q0, chi, goal)
    floor(q0.tolist(), chi_l, goal_l)
    state = {'i': 0, 'j': 0}

    def step() -> None:
        i = state['i'] = (state['i'] + 1) & 63
        controller.step(qs[i], chi, goal)

    def floor_step() -> None:
        j = state['j'] = (state['j'] + 1) & 63
        floor(qs_list[j], chi_l, goal_l)

    t_step = median_time(step, calls, 7)
    t_floor = median_time(floor_step, calls, 7)
    return [Row('control step (PJMController.step)', t_step * 1e6, 'us', 'plain-float floor', t_floor * 1e6, 1.5,
                note=f'max rate on one core {1.0 / t_step:.0f} Hz')]


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    parser.add_argument('-n', type=int, default=5000, help='calls per timed run')
    args = parser.parse_args()
    emit(rows(calls=args.n), as_json=args.json)


if __name__ == '__main__':
    main()
