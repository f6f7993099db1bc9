"""The sweep SPEC: parse and validate it, and expand it into the list of runs.

The format is documented in the README ("Sweeps, the initialization study and tuning"), with
examples in ``config/sweeps/``. Everything that can be checked without running is checked here,
so a bad spec is refused before anything runs, with one line naming the key; what only a run can
tell (a tuning bound violated by a combination of values, a rank-deficient J_hat(0)) becomes that
run's row (:mod:`pjm_sim.sweep.runner`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.param_spec import ParamSpec, read_ros_yaml, specs_of
from pjm_sim.engines.common import INIT_CHOICES
from pjm_sim.run_config import SCENARIOS, RecorderParams, RunConfig, ScenarioParams, SimParams

__all__ = [
    'SAMPLE_METHODS',
    'SECTIONS',
    'RunTask',
    'SpecError',
    'SweepSpec',
    'Target',
    'expand',
    'load_spec',
    'parse_sample',
    'parse_spec',
    'resolve_key',
]

SAMPLE_METHODS = ('random', 'lhs')
SECTIONS: dict[str, tuple[str, type]] = {
    SimParams.node_name: ('sim', SimParams),
    ControllerParams.node_name: ('controller', ControllerParams),
    ScenarioParams.node_name: ('scenario', ScenarioParams),
    RecorderParams.node_name: ('recorder', RecorderParams),
}
"""Node section -> (RunConfig attribute, parameter set)."""
_SET_OF = {attr: cls for attr, cls in SECTIONS.values()}
INIT_KEY = 'init'
"""The J_hat(0) choice of ``pjm run --init`` (``true`` = the plant Jacobian at q0)."""
LABEL_KEY = 'label'
"""A case's name in the results (column ``case``)."""
TOP_KEYS = ('name', 'base', 'scenarios', 'duration', 'tolerance', 'allow_unsafe_tuning', 'keep_bags',
            'cases', 'grid', 'sample')
_KEY = re.compile(r'^(?:(?P<node>pjm_[a-z]+)\.)?(?P<name>[a-z_][a-z0-9_]*)(?:\[(?P<index>\d+)\])?$')


class SpecError(ParameterError):
    """A sweep spec is malformed; the message names the offending key."""


@dataclass(frozen=True)
class Target:
    """Where a swept key lands: one parameter (or one entry of a list parameter) of one node.

    Attributes:
        attr: RunConfig attribute (``sim``, ``controller``, ``scenario``, ``recorder``).
        name: Parameter name.
        index: Entry of a list parameter, or ``None`` for the whole value.
    """

    attr: str
    name: str
    index: int | None = None


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: everything a worker needs (no file system is shared).

    Attributes:
        id: Hash of the resolved inputs (:func:`run_id`); equal inputs give equal ids.
        index: Position in the sweep, the order of ``results.parquet``.
        scenario: Reference scenario.
        assignments: ``(key, value)`` pairs applied over the base parameters, in spec order.
        base: The base parameter file's sections (``{node: params}``).
        duration: Run length in s of sim time (``None``: the scenario's).
        tolerance: Settling tolerance of the analysis, m.
        allow_unsafe_tuning: Run configurations that violate a tuning bound instead of refusing them.
        keep_bag: Send the bag back to the driver.
        case: The case's label ('' when the spec has no cases).
        tags: Extra ``(column, value)`` pairs copied into the row (e.g. the tuning trial).
    """

    id: str
    index: int
    scenario: str
    assignments: tuple[tuple[str, Any], ...]
    base: Mapping[str, Mapping[str, Any]]
    duration: float | None = None
    tolerance: float = 0.01
    allow_unsafe_tuning: bool = False
    keep_bag: bool = False
    case: str = ''
    tags: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Sample:
    """Seeded random or Latin-hypercube points over ``[low, high]`` axes."""

    method: str
    n: int
    seed: int
    axes: tuple[tuple[str, float | int, float | int], ...]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec.

    Attributes:
        name: Name of the sweep (default: the spec file's stem).
        base: Sections of the base parameter file (``{}``: the paper's defaults).
        scenarios: Scenarios every point runs in.
        duration, tolerance, allow_unsafe_tuning, keep_bags: As in :class:`RunTask`.
        cases: Assignment sets crossed with the grid (each may carry a ``label``).
        grid: ``(key, values)`` per grid axis; the points are their Cartesian product.
        sample: Random or Latin-hypercube points crossed with the grid, or ``None``.
    """

    name: str
    base: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    scenarios: tuple[str, ...] = ('regulation',)
    duration: float | None = None
    tolerance: float = 0.01
    allow_unsafe_tuning: bool = False
    keep_bags: bool = False
    cases: tuple[tuple[tuple[str, Any], ...], ...] = ((),)
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    sample: Sample | None = None

    @property
    def keys(self) -> tuple[str, ...]:
        """Every swept key, in spec order (the value columns of the results)."""
        keys = [k for case in self.cases for k, _ in case if k != LABEL_KEY]
        keys += [k for k, _ in self.grid] + [k for k, _, _ in (self.sample.axes if self.sample else ())]
        return tuple(dict.fromkeys(keys))


def resolve_key(key: str, base: RunConfig | None = None) -> tuple[Target, ...]:
    """The parameters a swept key sets.

    ``name`` sets every node that declares it (like a ``/**`` section), ``pjm_node.name`` that node
    only; ``name[i]`` sets entry ``i`` of a list parameter (checked against ``base``'s length).

    Raises:
        SpecError: unknown key, an index on a scalar or out of range.
    """
    match = _KEY.match(key)
    if match is None:
        raise SpecError(key, 'not a parameter key; write name, name[i] or pjm_node.name[i]')
    node, name, index = match['node'], match['name'], match['index']
    if node is not None and node not in SECTIONS:
        raise SpecError(key, f'unknown node {node!r}; use {", ".join(SECTIONS)}')
    if name == 'scenario':
        raise SpecError(key, 'the scenario is not an axis: list it under scenarios')
    sections = [node] if node else list(SECTIONS)
    targets = []
    for section in sections:
        attr, cls = SECTIONS[section]
        spec = specs_of(cls).get(name)
        if spec is None:
            continue
        idx = None if index is None else int(index)
        if idx is not None:
            if not spec.kind.endswith('_array'):
                raise SpecError(key, f'{name} of {section} is a single value, not a list: drop [{idx}]')
            size = len(getattr(getattr(base, attr), name)) if base is not None else spec.length
            if size is not None and idx >= size:
                raise SpecError(key, f'index {idx} is out of range: {name} has {size} entries')
        targets.append(Target(attr, name, idx))
    if not targets:
        where = node or 'any pjm node'
        raise SpecError(key, f'unknown parameter: {where} declares no {name!r} (see README, "Parameters")')
    return tuple(targets)


def _element_spec(key: str) -> ParamSpec:
    """The spec one value of ``key`` must satisfy (an entry's for ``name[i]``)."""
    target = resolve_key(key)[0]
    spec = specs_of(_SET_OF[target.attr])[target.name]
    if target.index is not None:
        return dataclasses.replace(spec, kind=spec.kind[:-6], length=None)
    return spec


def check_value(key: str, value: Any) -> Any:
    """``value`` checked for ``key`` (its type and hard bound), normalised.

    Raises:
        SpecError: wrong type or outside the parameter's bound.
    """
    if key == INIT_KEY:
        if value not in INIT_CHOICES:
            raise SpecError(key, f'{value!r} is not one of {", ".join(INIT_CHOICES)}')
        return value
    try:
        return _element_spec(key).check(key, value)
    except SpecError:
        raise
    except ParameterError as exc:
        raise SpecError(key, exc.reason) from exc


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _grid_values(key: str, raw: Any) -> tuple[Any, ...]:
    where = f'grid.{key}'
    if isinstance(raw, Mapping):
        extra = sorted(set(raw) - {'values', 'range'})
        if extra or len(raw) != 1:
            raise SpecError(where, 'give exactly one of values: [...] or range: [low, high, num]')
        if 'values' in raw:
            raw = raw['values']
        else:
            return _range(where, key, raw['range'])
    if not isinstance(raw, list):
        raise SpecError(where, f'expected a list of values or {{range: [low, high, num]}}, got {raw!r}')
    if not raw:
        raise SpecError(where, 'empty: give at least one value')
    return tuple(check_value(key, v) for v in raw)


def _range(where: str, key: str, raw: Any) -> tuple[Any, ...]:
    if not (isinstance(raw, list) and len(raw) == 3 and all(map(_is_number, raw))):
        raise SpecError(where, f'range must be [low, high, num], got {raw!r}')
    low, high, num = raw
    if not isinstance(num, int) or num < 1:
        raise SpecError(where, f'range num must be an integer >= 1, got {num!r}')
    if high < low or (num > 1 and high == low):
        raise SpecError(where, f'empty range [{low!r}, {high!r}]: need low < high')
    kind = _kind(key)
    points = np.linspace(float(low), float(high), num)
    if kind == 'integer':
        values = tuple(dict.fromkeys(int(round(v)) for v in points))
        if len(values) != num:
            raise SpecError(where, f'{num} integer points do not fit in [{low}, {high}]')
        return tuple(check_value(key, v) for v in values)
    if kind != 'double':
        raise SpecError(where, f'range needs a numeric parameter; {key} is {kind}: list its values')
    return tuple(check_value(key, float(v)) for v in points)


def _kind(key: str) -> str:
    return 'string' if key == INIT_KEY else _element_spec(key).kind


def _parse_cases(raw: Any) -> tuple[tuple[tuple[str, Any], ...], ...]:
    if raw is None:
        return ((),)
    if not isinstance(raw, list) or not raw:
        raise SpecError('cases', 'expected a non-empty list of {key: value} mappings')
    cases = []
    for i, case in enumerate(raw):
        if not isinstance(case, Mapping) or not case:
            raise SpecError(f'cases[{i}]', f'expected a mapping of key: value, got {case!r}')
        items = []
        for key, value in case.items():
            key = str(key)
            if key == LABEL_KEY:
                items.append((key, str(value)))
                continue
            try:
                items.append((key, check_value(key, value)))
            except SpecError as exc:
                raise SpecError(f'cases[{i}].{key}', exc.reason) from exc
        cases.append(tuple(items))
    return tuple(cases)


def parse_sample(raw: Any, *, where: str = 'sample') -> Sample | None:
    """A ``sample`` section (``where`` names it in errors).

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
        if not (isinstance(bounds, list) and len(bounds) == 2 and all(map(_is_number, bounds))):
            raise SpecError(at, f'expected [low, high], got {bounds!r}')
        low, high = bounds
        if not low < high:
            raise SpecError(at, f'empty range [{low!r}, {high!r}]: need low < high')
        kind = _kind(key)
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
            if _kind(key) == 'integer':
                point.append((key, int(min(high, math.floor(low + u * (high - low + 1))))))
            else:
                point.append((key, float(low + u * (high - low))))
        points.append(tuple(point))
    return points


def _scenarios(raw: Any) -> tuple[str, ...]:
    raw = ['regulation'] if raw is None else [raw] if isinstance(raw, str) else raw
    if not isinstance(raw, list) or not raw:
        raise SpecError('scenarios', 'expected a non-empty list of scenarios')
    for s in raw:
        if s not in SCENARIOS:
            raise SpecError('scenarios', f'unknown scenario {s!r}; use {", ".join(SCENARIOS)}')
    return tuple(dict.fromkeys(raw))


def _number(doc: Mapping[str, Any], key: str, default: float | None, *, positive: bool = True) -> float | None:
    value = doc.get(key, default)
    if value is None:
        return None
    if not _is_number(value) or (positive and value <= 0):
        raise SpecError(key, f'expected a number > 0, got {value!r}')
    return float(value)


def _flag(doc: Mapping[str, Any], key: str) -> bool:
    value = doc.get(key, False)
    if not isinstance(value, bool):
        raise SpecError(key, f'expected true or false, got {value!r}')
    return value


def _base(raw: Any, where: Path | None) -> dict[str, dict[str, Any]]:
    if raw is None:
        return {}
    if not isinstance(raw, str):
        raise SpecError('base', f'expected the path of a parameter file, got {raw!r}')
    path = Path(raw)
    if not path.is_absolute() and where is not None:
        path = where / path
    if not path.exists():
        raise SpecError('base', f'{path}: no such parameter file')
    return read_ros_yaml(path)


def _check_base(spec: SweepSpec) -> None:
    """The base file loads for every scenario; every swept key and index fits it."""
    sections = {k: dict(v) for k, v in spec.base.items()}
    sections.setdefault(ControllerParams.node_name, {})['allow_unsafe_tuning'] = True
    for scenario in spec.scenarios:
        try:
            config = RunConfig.from_sections(sections, scenario=scenario)
        except ParameterError as exc:
            raise SpecError(f'base: {exc.key}' if exc.key else 'base', exc.reason) from exc
        for key in spec.keys:
            if key != INIT_KEY:
                resolve_key(key, config)


def parse_spec(doc: Any, *, name: str = 'sweep', where: Path | None = None,
               extra_keys: Sequence[str] = ()) -> SweepSpec:
    """A validated :class:`SweepSpec` from the parsed YAML ``doc``.

    ``where`` is the folder a relative ``base`` is taken from; ``extra_keys`` are top-level keys a
    caller handles itself (``pjm tune``'s), ignored here.

    Raises:
        SpecError: one line naming the key.
    """
    if not isinstance(doc, Mapping):
        raise SpecError(None, 'a sweep spec is a mapping (see config/sweeps/)')
    unknown = sorted(set(map(str, doc)) - set(TOP_KEYS) - set(extra_keys))
    if unknown:
        raise SpecError(unknown[0], f'unknown spec key; use {", ".join(TOP_KEYS + tuple(extra_keys))}')
    grid_raw = doc.get('grid') or {}
    if not isinstance(grid_raw, Mapping):
        raise SpecError('grid', 'expected a mapping of key: values')
    grid = tuple((str(k), _grid_values(str(k), v)) for k, v in grid_raw.items())
    spec = SweepSpec(
        name=str(doc.get('name', name)),
        base=_base(doc.get('base'), where),
        scenarios=_scenarios(doc.get('scenarios')),
        duration=_number(doc, 'duration', None),
        tolerance=float(_number(doc, 'tolerance', 0.01) or 0.01),
        allow_unsafe_tuning=_flag(doc, 'allow_unsafe_tuning'),
        keep_bags=_flag(doc, 'keep_bags'),
        cases=_parse_cases(doc.get('cases')),
        grid=grid,
        sample=parse_sample(doc.get('sample')),
    )
    _check_base(spec)
    return spec


def load_spec(path: str | Path, *, extra_keys: Sequence[str] = ()) -> tuple[SweepSpec, dict[str, Any]]:
    """Read and validate a spec file; also returns the raw document (for callers' extra keys).

    Raises:
        SpecError: unreadable, not YAML, or invalid (one line naming the key).
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SpecError(None, f'cannot read sweep spec {path}: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise SpecError(None, f'{path}: not valid YAML: {str(exc).splitlines()[0]}') from exc
    return parse_spec(doc, name=path.stem, where=path.parent, extra_keys=extra_keys), doc


def run_id(payload: Mapping[str, Any]) -> str:
    """A stable hash of a run's resolved inputs (floats by their exact repr)."""
    text = json.dumps(payload, sort_keys=True, default=repr, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def make_task(spec: SweepSpec, *, index: int, scenario: str, assignments: tuple[tuple[str, Any], ...],
              case: str = '', tags: tuple[tuple[str, Any], ...] = ()) -> RunTask:
    """One :class:`RunTask` with its id."""
    payload = {'scenario': scenario, 'assignments': [list(a) for a in assignments], 'base': spec.base,
               'duration': spec.duration, 'tolerance': spec.tolerance,
               'allow_unsafe_tuning': spec.allow_unsafe_tuning, 'tags': [list(t) for t in tags]}
    return RunTask(run_id(payload), index, scenario, assignments, spec.base, spec.duration, spec.tolerance,
                   spec.allow_unsafe_tuning, spec.keep_bags, case, tags)


def expand(spec: SweepSpec, *, start: int = 0, extra: tuple[tuple[str, Any], ...] = (),
           tags: tuple[tuple[str, Any], ...] = ()) -> list[RunTask]:
    """Every run of ``spec``: scenarios x cases x grid x sample points, in that order.

    ``extra`` assignments are applied last (a tuning trial's values); ``start`` is the first index.
    """
    grid_points = list(itertools.product(*[[(k, v) for v in values] for k, values in spec.grid]))
    sampled = sample_points(spec.sample) if spec.sample else [()]
    tasks: list[RunTask] = []
    for scenario in spec.scenarios:
        for case in spec.cases:
            label = next((str(v) for k, v in case if k == LABEL_KEY), '')
            case_items = tuple((k, v) for k, v in case if k != LABEL_KEY)
            if not label and case_items:
                label = ', '.join(f'{k}={v}' for k, v in case_items)
            for point in grid_points:
                for drawn in sampled:
                    assignments = case_items + tuple(point) + tuple(drawn) + extra
                    tasks.append(make_task(spec, index=start + len(tasks), scenario=scenario,
                                           assignments=assignments, case=label, tags=tags))
    return tasks
