"""The ``sample`` section of a sweep spec: seeded random or Latin-hypercube points over axes."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pjm_sim.sweep.keys import SpecError, check_value, key_kind

__all__ = ['SAMPLE_METHODS', 'Sample', 'is_number', 'parse_sample', 'sample_points']

SAMPLE_METHODS = ('random', 'lhs')


def is_number(value: Any) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class Sample:
    """Seeded random or Latin-hypercube points over ``[low, high]`` axes."""

    method: str
    n: int
    seed: int
    axes: tuple[tuple[str, float | int, float | int], ...]


def parse_sample(raw: Any, *, where: str = 'sample') -> Sample | None:
    """A ``sample`` section (``where`` names it in errors); no point is drawn yet.

    Raises:
        SpecError: naming the key.
    """
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise SpecError(where, 'expected {method: random|lhs, n: N, seed: S, axes: {key: [low, high]}}')
    extra = sorted(set(raw) - {'method', 'n', 'seed', 'axes'})
    if extra:
        raise SpecError(f'{where}.{extra[0]}', 'unknown key; use method, n, seed, axes')
    method = raw.get('method', 'lhs')
    if method not in SAMPLE_METHODS:
        raise SpecError(f'{where}.method', f'{method!r} is not one of {", ".join(SAMPLE_METHODS)}')
    n, seed = raw.get('n'), raw.get('seed', 0)
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise SpecError(f'{where}.n', f'expected an integer >= 1, got {n!r}')
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SpecError(f'{where}.seed', f'expected an integer >= 0, got {seed!r}')
    axes_raw = raw.get('axes')
    if not isinstance(axes_raw, Mapping) or not axes_raw:
        raise SpecError(f'{where}.axes', 'expected a non-empty mapping of key: [low, high]')
    axes = []
    for key, bounds in axes_raw.items():
        key, at = str(key), f'{where}.axes.{key}'
        if not (isinstance(bounds, list) and len(bounds) == 2 and all(map(is_number, bounds))):
            raise SpecError(at, f'expected [low, high], got {bounds!r}')
        low, high = bounds
        if not low < high:
            raise SpecError(at, f'empty range [{low!r}, {high!r}]: need low < high')
        kind = key_kind(key)
        if kind not in ('double', 'integer'):
            raise SpecError(at, f'sampling needs a numeric parameter; {key} is {kind}: use grid or cases')
        if kind == 'integer' and not (isinstance(low, int) and isinstance(high, int)):
            raise SpecError(at, f'{key} is an integer: give integer bounds, got {bounds!r}')
        for v in bounds:
            check_value(key, float(v) if kind == 'double' else v)
        axes.append((key, low, high))
    return Sample(method, n, seed, tuple(axes))


def sample_points(sample: Sample) -> list[tuple[tuple[str, Any], ...]]:
    """The ``n`` seeded points of a sample (Latin hypercube: one point per stratum and axis)."""
    rng = np.random.default_rng(sample.seed)
    d = len(sample.axes)
    if sample.method == 'lhs':
        strata = np.stack([rng.permutation(sample.n) for _ in range(d)], axis=1)
        unit = (strata + rng.random((sample.n, d))) / sample.n
    else:
        unit = rng.random((sample.n, d))
    points = []
    for row in unit:
        point: list[tuple[str, float]] = []
        for u, (key, low, high) in zip(row, sample.axes):
            if key_kind(key) == 'integer':
                point.append((key, int(min(high, math.floor(low + u * (high - low + 1))))))
            else:
                point.append((key, float(low + u * (high - low))))
        points.append(tuple(point))
    return points
