"""Benchmark: one PJM/FREN control step against Python and numpy floors measured in the same run.

Not a test: it prints medians and ratios. The floors are (a) the same count of scalar float
operations as the step's arithmetic in plain Python, (b) a handful of small numpy calls of the
shapes the step uses (3x8 matrices), so the ratio shows how far the hot path is from what
Python itself costs here.

    .venv/bin/python benchmarks/bench_controller.py [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from pjm_control.controller import PJMController
from pjm_control.controller_params import ControllerParams


def _time(fn, n: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n)
    return statistics.median(samples)


def main() -> None:
    """Run and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', action='store_true', help='print a JSON dict')
    parser.add_argument('-n', type=int, default=5000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    c = PJMController(ControllerParams())
    q, chi, goal = np.zeros(8), np.array([0.45, 0.0, 0.33]), np.array([0.85, 0.3, 0.23])
    c.step(q, chi, goal)
    qs = [q + rng.normal(scale=1e-3, size=8) for _ in range(64)]
    state = {'i': 0}

    def step() -> None:
        i = state['i'] = (state['i'] + 1) & 63
        c.step(qs[i], chi, goal)

    floats = [float(v) for v in rng.normal(size=24)]

    def python_floor() -> None:  # ~250 scalar multiply-adds, the step's arithmetic count
        acc = 0.0
        for _ in range(10):
            for v in floats:
                acc += v * 1.0001
        return None

    J, w, r = rng.normal(size=(3, 8)), rng.normal(size=8), rng.normal(size=3)

    def numpy_floor() -> None:  # the step's array calls without its logic
        res = r - J @ w
        J2 = J + np.multiply.outer(res * 0.5, w)
        A = J2 @ J2.T
        y = np.array(A.tolist()[0])
        np.minimum(np.maximum(J2.T @ y, -0.6), 0.6)

    t_step = _time(step, args.n, 7)
    t_py = _time(python_floor, args.n, 7)
    t_np = _time(numpy_floor, args.n, 7)
    out = {'step_us': t_step * 1e6, 'python_floor_us': t_py * 1e6, 'numpy_floor_us': t_np * 1e6,
           'step_over_python_floor': t_step / t_py, 'step_over_numpy_floor': t_step / t_np,
           'max_rate_hz': 1.0 / t_step}
    if args.json:
        print(json.dumps(out))
        return
    print('| what | median per call | ratio step/it |')
    print('|---|---|---|')
    print(f"| control step | {out['step_us']:.1f} us | 1 |")
    print(f"| plain-float floor | {out['python_floor_us']:.1f} us | {out['step_over_python_floor']:.2f} |")
    print(f"| small-numpy floor | {out['numpy_floor_us']:.1f} us | {out['step_over_numpy_floor']:.2f} |")
    print(f"max control rate on one core: {out['max_rate_hz']:.0f} Hz")


if __name__ == '__main__':
    main()
