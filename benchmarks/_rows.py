"""The row format every benchmark reports, and the shared timing helper (not a test).

A row is one figure against a baseline measured in the same run: ``ratio = figure / baseline``
(or the inverse where higher is better, said by ``higher_is_better``), checked against a budget.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

__all__ = ['Row', 'emit', 'median_time']


@dataclass(frozen=True)
class Row:
    """One benchmark figure.

    Attributes:
        name: What is measured.
        figure: The measured value, in ``unit``.
        unit: Unit of ``figure`` and ``baseline``.
        baseline_name: What the figure is compared with.
        baseline: The baseline value, measured in the same run.
        budget: The largest acceptable ratio (or, with ``higher_is_better``, the smallest).
        higher_is_better: The ratio must be at least ``budget`` instead of at most.
        note: Anything a reader needs to interpret the row.
    """

    name: str
    figure: float
    unit: str
    baseline_name: str
    baseline: float
    budget: float
    higher_is_better: bool = False
    note: str = ''

    @property
    def ratio(self) -> float:
        """figure / baseline."""
        return self.figure / self.baseline if self.baseline else float('inf')

    @property
    def holds(self) -> bool:
        """Whether the ratio meets the budget."""
        return self.ratio >= self.budget if self.higher_is_better else self.ratio <= self.budget

    def as_dict(self) -> dict[str, object]:
        """The row with its ratio and verdict."""
        return {**asdict(self), 'ratio': self.ratio, 'holds': self.holds}


def median_time(fn: Callable[[], object], calls: int, repeats: int) -> float:
    """Median over ``repeats`` of the wall time per call of ``calls`` calls of ``fn`` [s]."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls)
    return statistics.median(samples)


def emit(rows: list[Row], *, as_json: bool) -> None:
    """Print the rows: a JSON list (for run_all.py) or a Markdown table."""
    if as_json:
        json.dump([r.as_dict() for r in rows], sys.stdout)
        sys.stdout.write('\n')
        return
    print(table([r.as_dict() for r in rows]))


def table(rows: list[dict[str, object]]) -> str:
    """A Markdown table of row dicts."""
    lines = ['| row | figure | baseline | ratio | budget | holds |', '|---|---|---|---|---|---|']
    for r in rows:
        sign = '>=' if r['higher_is_better'] else '<='
        lines.append(f"| {r['name']} | {r['figure']:.4g} {r['unit']} | {r['baseline_name']}: "
                     f"{r['baseline']:.4g} {r['unit']} | {r['ratio']:.2f} | {sign} {r['budget']:g} | "
                     f"{'yes' if r['holds'] else 'NO'} |")
    return '\n'.join(lines)
