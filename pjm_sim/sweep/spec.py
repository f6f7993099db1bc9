"""The sweep SPEC: read and validate it, and expand it into the list of runs.

The format is documented in the README ("Sweeps, the initialization study and tuning"), with
examples in ``config/sweeps/``. Everything that can be checked without running is checked here,
so a bad spec is refused before anything runs, with one line naming the key: the file is read by
the hardened reader of parameter files (a regular UTF-8 file of bounded size and depth, no
duplicate keys); a parameter is set in one place only (cases, grid, sample or ``duration``); no
point is listed twice; the number of runs is counted before anything is expanded and refused
above a cap (:data:`DEFAULT_MAX_RUNS`, ``pjm sweep --max-runs``); the name stays one folder name.
The bounds of every single run are checked by :func:`pjm_sim.sweep.runner.check_tasks`; what only
a run can tell (a rank-deficient J_hat(0)) becomes that run's row (:mod:`pjm_sim.sweep.runner`).
"""

from __future__ import annotations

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

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.param_file import read_yaml_document  # the hardened reader of parameter files, its one import here
from pjm_control.param_spec import quote, read_ros_yaml, specs_of
from pjm_sim.run_config import SCENARIOS, RunConfig, ScenarioParams
from pjm_sim.sweep.keys import (
    INIT_KEY,
    LABEL_KEY,
    SECTIONS,
    SpecError,
    Target,
    check_value,
    key_kind,
    overlaps,
    resolve_key,
    targets_of,
)
from pjm_sim.sweep.sampling import SAMPLE_METHODS, Sample, is_number, parse_sample, sample_points

__all__ = ['DEFAULT_MAX_RUNS', 'INIT_KEY', 'LABEL_KEY', 'SAMPLE_METHODS', 'SECTIONS', 'TOP_KEYS', 'RunTask',
           'Sample', 'SpecError', 'SweepSpec', 'Target', 'check_value', 'describe', 'expand', 'load_spec',
           'parse_sample', 'parse_spec', 'read_spec', 'resolve_key', 'sample_points']

TOP_KEYS = ('name', 'base', 'scenarios', 'duration', 'tolerance', 'allow_unsafe_tuning', 'keep_bags',
            'cases', 'grid', 'sample')
DEFAULT_MAX_RUNS = 100_000
"""Most runs a spec may have unless ``--max-runs`` lifts the cap (counted before expanding)."""
MAX_NAME = 100
"""Longest sweep name; it names the folder ``runs/sweep-<name>``."""
_NAME = re.compile(r'^[A-Za-z0-9_+][A-Za-z0-9._+-]*$')


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: everything a worker needs (no file system is shared).

    Attributes:
        id: Hash of the resolved inputs and the case's label (:func:`run_id`); equal inputs give
            equal ids.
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

    @property
    def size(self) -> int:
        """The number of runs :func:`expand` gives."""
        points = math.prod(len(values) for _, values in self.grid)
        return len(self.scenarios) * len(self.cases) * points * (self.sample.n if self.sample else 1)


def _grid_size(raw: Any) -> int:
    """How many values ``grid.key`` has, without making them (a malformed axis counts 1: it is
    refused when parsed)."""
    if isinstance(raw, Mapping) and set(raw) == {'range'}:
        rng = raw['range']
        num = rng[2] if isinstance(rng, list) and len(rng) == 3 else 1
        return num if isinstance(num, int) and not isinstance(num, bool) and num >= 1 else 1
    if isinstance(raw, Mapping) and set(raw) == {'values'}:
        raw = raw['values']
    return len(raw) if isinstance(raw, list) and raw else 1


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
        raise SpecError(where, f'expected a list of values or {{range: [low, high, num]}}, got {quote(raw)}')
    if not raw:
        raise SpecError(where, 'empty: give at least one value')
    values = tuple(check_value(key, v) for v in raw)
    _once(where, values)
    return values


def _once(where: str, values: Sequence[Any]) -> None:
    """Refuse a value listed twice (it would be one run counted twice)."""
    seen: dict[Any, int] = {}
    for i, value in enumerate(values):
        if value in seen:
            raise SpecError(where, f'{quote(value)} is listed twice (entries {seen[value]} and {i}); give each '
                                   f'value once')
        seen[value] = i


def _range(where: str, key: str, raw: Any) -> tuple[Any, ...]:
    if not (isinstance(raw, list) and len(raw) == 3 and all(map(is_number, raw))):
        raise SpecError(where, f'range must be [low, high, num], got {quote(raw)}')
    low, high, num = raw
    if not isinstance(num, int) or num < 1:
        raise SpecError(where, f'range num must be an integer >= 1, got {num!r}')
    if high < low or (num > 1 and high == low):
        raise SpecError(where, f'empty range [{low!r}, {high!r}]: need low < high')
    kind = key_kind(key)
    points = np.linspace(float(low), float(high), num)
    if kind == 'integer':
        values = tuple(dict.fromkeys(int(round(v)) for v in points))
        if len(values) != num:
            raise SpecError(where, f'{num} integer points do not fit in [{low}, {high}]')
        return tuple(check_value(key, v) for v in values)
    if kind != 'double':
        raise SpecError(where, f'range needs a numeric parameter; {key} is {kind}: list its values')
    values = tuple(check_value(key, float(v)) for v in points)
    _once(where, values)
    return values


def _label(where: str, value: Any) -> str:
    if not isinstance(value, str):
        raise SpecError(where, f'expected a string, got {quote(value)} (quote it)')
    if not value or '\0' in value or len(value) > 256:
        raise SpecError(where, f'{quote(value)}: give 1 to 256 characters without NUL')
    return value


def _parse_cases(raw: Any) -> tuple[tuple[tuple[str, Any], ...], ...]:
    if raw is None:
        return ((),)
    if not isinstance(raw, list) or not raw:
        raise SpecError('cases', 'expected a non-empty list of {key: value} mappings')
    cases: list[tuple[tuple[str, Any], ...]] = []
    labels: dict[str, int] = {}
    for i, case in enumerate(raw):
        if not isinstance(case, Mapping) or not case:
            raise SpecError(f'cases[{i}]', f'expected a mapping of key: value, got {quote(case)}')
        items = []
        for key, value in case.items():
            key = str(key)
            if key == LABEL_KEY:
                label = _label(f'cases[{i}].label', value)
                if label in labels:
                    raise SpecError(f'cases[{i}].label', f'{quote(label)} is also the label of cases[{labels[label]}]: '
                                                         f'give each case its own label')
                labels[label] = i
                items.append((key, label))
                continue
            try:
                items.append((key, check_value(key, value)))
            except SpecError as exc:
                raise SpecError(f'cases[{i}].{key}', exc.reason) from exc
        cases.append(tuple(items))
    return tuple(cases)


def _scenarios(raw: Any) -> tuple[str, ...]:
    raw = ['regulation'] if raw is None else [raw] if isinstance(raw, str) else raw
    if not isinstance(raw, list) or not raw:
        raise SpecError('scenarios', 'expected a non-empty list of scenarios')
    for s in raw:
        if s not in SCENARIOS:
            raise SpecError('scenarios', f'unknown scenario {quote(s)}; use {", ".join(SCENARIOS)}')
    _once('scenarios', raw)
    return tuple(raw)


def _number(doc: Mapping[str, Any], key: str, default: float | None, *, positive: bool = True) -> float | None:
    value = doc.get(key, default)
    if value is None:
        return None
    if not is_number(value) or (positive and value <= 0):
        raise SpecError(key, f'expected a number > 0, got {quote(value)}')
    return float(value)


def _duration(doc: Mapping[str, Any]) -> float | None:
    """The run length, within the bound ``pjm run --duration`` obeys (pjm_reference duration)."""
    value = _number(doc, 'duration', None)
    if value is not None:
        try:
            specs_of(ScenarioParams)['duration'].check('duration', value)
        except ParameterError as exc:
            raise SpecError('duration', f'{exc.reason}, like pjm run --duration') from None
    return value


def _flag(doc: Mapping[str, Any], key: str) -> bool:
    value = doc.get(key, False)
    if not isinstance(value, bool):
        raise SpecError(key, f'expected true or false, got {quote(value)}')
    return value


def _name(doc: Mapping[str, Any], default: str) -> str:
    """The sweep's name: one folder name (``runs/sweep-<name>``), nothing that leaves it."""
    given = 'name' in doc
    value = doc['name'] if given else default
    if not (isinstance(value, str) and len(value) <= MAX_NAME and _NAME.match(value)):
        why = f'{quote(value)} is not a folder name of letters, digits and . _ + - (at most {MAX_NAME}, ' \
              f'no /): it names runs/sweep-<name>'
        raise SpecError('name', why if given else f'{why}; the spec file is named so: give name: in the spec')
    return value


def _base(raw: Any, where: Path | None) -> dict[str, dict[str, Any]]:
    """The base file's sections; a list of files is merged in order, a later file's keys winning per node."""
    if raw is None:
        return {}
    files = raw if isinstance(raw, list) and raw else [raw]
    sections: dict[str, dict[str, Any]] = {}
    for i, file in enumerate(files):
        key = f'base[{i}]' if isinstance(raw, list) else 'base'
        if not isinstance(file, str):
            raise SpecError(key, f'expected the path of a parameter file, got {quote(file)}')
        path = Path(file)
        if not path.is_absolute() and where is not None:
            path = where / path
        if not path.exists():
            raise SpecError(key, f'{path}: no such parameter file')
        for node, params in read_ros_yaml(path).items():
            sections.setdefault(node, {}).update(params)
    return sections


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


def _places(spec: SweepSpec) -> list[tuple[str, str, str, tuple[Target, ...]]]:
    """(group, where, key, targets) of every place the spec sets a value; cases[i] are one group
    each, the other groups are grid, sample and the top-level duration."""
    places: list[tuple[str, str, str, tuple[Target, ...]]] = []
    if spec.duration:
        places.append(('duration', 'duration', 'duration', (Target('scenario', 'duration'),)))
    for i, case in enumerate(spec.cases):
        places += [(f'cases[{i}]', f'cases[{i}].{k}', k, targets_of(k)) for k, _ in case if k != LABEL_KEY]
    places += [('grid', f'grid.{k}', k, targets_of(k)) for k, _ in spec.grid]
    axes = spec.sample.axes if spec.sample else ()
    places += [('sample', f'sample.axes.{k}', k, targets_of(k)) for k, _, _ in axes]
    return places


def _check_places(spec: SweepSpec) -> None:
    """Each parameter is set in one place: one key of one case (the cases may each set it), or
    one key of the grid, the sample or the top-level ``duration``.

    Raises:
        SpecError: naming both places.
    """
    by_param: dict[tuple[str, str], list[tuple[str, str, Target]]] = {}
    for group, where, _, targets in _places(spec):
        for target in targets:
            by_param.setdefault((target.attr, target.name), []).append((group, where, target))
    for (attr, name), entries in by_param.items():
        first: dict[str, str] = {}
        before: dict[str, list[tuple[str, Target]]] = {}
        for group, where, target in entries:
            kind = 'cases' if group.startswith('cases[') else group
            clash = next((w for w, t in before.get(group, ()) if overlaps(t, target)), None)
            clash = clash or next((w for k, w in first.items() if k != kind), None)
            if clash is not None:
                node = next(s for s, (a, _) in SECTIONS.items() if a == attr)
                raise SpecError(where, f'sets {node} {name}, which {clash} sets too; set each parameter in one '
                                       f'place (cases, grid, sample or duration)')
            first.setdefault(kind, where)
            before.setdefault(group, []).append((where, target))


def _size_of(scenarios: int, cases: int, sample: Sample | None,
             grid: Mapping[str, Any]) -> tuple[int, str]:
    """The number of runs and how it comes about, counted from the raw spec."""
    factors = [(scenarios, f'{scenarios} scenario(s)'), (cases, f'{cases} case(s)')]
    factors += [(_grid_size(v), f'{_grid_size(v)} (grid.{k})') for k, v in grid.items()]
    if sample is not None:
        factors.append((sample.n, f'{sample.n} (sample.n)'))
    return math.prod(n for n, _ in factors), ' x '.join(text for _, text in factors)


def parse_spec(doc: Any, *, name: str = 'sweep', where: Path | None = None,
               extra_keys: Sequence[str] = (), max_runs: int | None = DEFAULT_MAX_RUNS) -> SweepSpec:
    """A validated :class:`SweepSpec` from the parsed YAML ``doc``.

    ``where`` is the folder a relative ``base`` is taken from; ``extra_keys`` are top-level keys a
    caller handles itself (``pjm tune``'s), ignored here; ``max_runs`` caps the number of runs
    (``None``: no cap), counted before any value is made.

    Raises:
        SpecError: one line naming the key.
    """
    if not isinstance(doc, Mapping):
        raise SpecError(None, 'a sweep spec is a mapping (see config/sweeps/)')
    unknown = sorted(set(map(str, doc)) - set(TOP_KEYS) - set(extra_keys))
    if unknown:
        raise SpecError(unknown[0][:100], f'unknown spec key; use {", ".join(TOP_KEYS + tuple(extra_keys))}')
    grid_raw = doc.get('grid') or {}
    if not isinstance(grid_raw, Mapping):
        raise SpecError('grid', 'expected a mapping of key: values')
    scenarios, cases, sample = _scenarios(doc.get('scenarios')), _parse_cases(doc.get('cases')), \
        parse_sample(doc.get('sample'))
    total, how = _size_of(len(scenarios), len(cases), sample, grid_raw)
    if max_runs is not None and total > max_runs:
        shown = f'{total:,}' if total < 10 ** 15 else f'{float(total):.3g}'
        raise SpecError(None, f'{shown} runs ({how}), more than the cap of {max_runs:,}: make the spec smaller, '
                              f'or lift the cap with --max-runs {total}')
    spec = SweepSpec(
        name=_name(doc, name),
        base=_base(doc.get('base'), where),
        scenarios=scenarios,
        duration=_duration(doc),
        tolerance=float(_number(doc, 'tolerance', 0.01) or 0.01),
        allow_unsafe_tuning=_flag(doc, 'allow_unsafe_tuning'),
        keep_bags=_flag(doc, 'keep_bags'),
        cases=cases,
        grid=tuple((str(k), _grid_values(str(k), v)) for k, v in grid_raw.items()),
        sample=sample,
    )
    _check_places(spec)
    _check_base(spec)
    return spec


def read_spec(path: str | Path, *, what: str = 'sweep spec') -> Any:
    """The YAML document of a spec file, read like a parameter file (``pjm run --params``): a
    regular UTF-8 file (a FIFO or device is refused without blocking) of bounded size and depth,
    without anchors, duplicate or non-string keys.

    Raises:
        SpecError: one line naming the file (and line) and the rule.
    """
    try:
        return read_yaml_document(path)
    except ParameterError as exc:
        message = str(exc).replace('parameter files', f'{what}s').replace('parameter file', what)
        raise SpecError(None, message) from None


def load_spec(path: str | Path, *, extra_keys: Sequence[str] = (),
              max_runs: int | None = DEFAULT_MAX_RUNS) -> tuple[SweepSpec, dict[str, Any]]:
    """Read (:func:`read_spec`) and validate a spec file; also returns the raw document (for
    callers' extra keys).

    Raises:
        SpecError: unreadable, not YAML, or invalid (one line naming the key).
    """
    path = Path(path)
    doc = read_spec(path)
    return parse_spec(doc, name=path.stem, where=path.parent, extra_keys=extra_keys, max_runs=max_runs), doc


def run_id(payload: Mapping[str, Any]) -> str:
    """A stable hash of a run's resolved inputs (floats by their exact repr)."""
    text = json.dumps(payload, sort_keys=True, default=repr, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def make_task(spec: SweepSpec, *, index: int, scenario: str, assignments: tuple[tuple[str, Any], ...],
              case: str = '', tags: tuple[tuple[str, Any], ...] = (), label: str = '') -> RunTask:
    """One :class:`RunTask` with its id; an explicit case ``label`` is part of the id (two cases
    with equal values and different labels are two runs)."""
    payload = {'scenario': scenario, 'assignments': [list(a) for a in assignments], 'base': spec.base,
               'duration': spec.duration, 'tolerance': spec.tolerance,
               'allow_unsafe_tuning': spec.allow_unsafe_tuning, 'tags': [list(t) for t in tags]}
    if label:
        payload['label'] = label
    return RunTask(run_id(payload), index, scenario, assignments, spec.base, spec.duration, spec.tolerance,
                   spec.allow_unsafe_tuning, spec.keep_bags, case, tags)


def expand(spec: SweepSpec, *, start: int = 0, extra: tuple[tuple[str, Any], ...] = (),
           tags: tuple[tuple[str, Any], ...] = ()) -> list[RunTask]:
    """Every run of ``spec``: scenarios x cases x grid x sample points, in that order.

    ``extra`` assignments are applied last (a tuning trial's values); ``start`` is the first index.

    Raises:
        SpecError: two runs are the same run (equal cases, or a sample that draws a point twice).
    """
    grid_points = list(itertools.product(*[[(k, v) for v in values] for k, values in spec.grid]))
    sampled = sample_points(spec.sample) if spec.sample else [()]
    tasks: list[RunTask] = []
    seen: dict[str, int] = {}
    for scenario in spec.scenarios:
        for case in spec.cases:
            label = next((str(v) for k, v in case if k == LABEL_KEY), '')
            case_items = tuple((k, v) for k, v in case if k != LABEL_KEY)
            shown = label or ', '.join(f'{k}={v}' for k, v in case_items)
            for point in grid_points:
                for drawn in sampled:
                    task = make_task(spec, index=start + len(tasks), scenario=scenario,
                                     assignments=case_items + tuple(point) + tuple(drawn) + extra, case=shown,
                                     tags=tags, label=label)
                    if task.id in seen:
                        raise SpecError(None, f'runs {seen[task.id]} and {describe(task)} are the same run: give '
                                              f'each case and point once (an integer sample axis with fewer '
                                              f'values than n repeats points)')
                    seen[task.id] = task.index
                    tasks.append(task)
    return tasks


def describe(task: RunTask) -> str:
    """A run in a few words: ``run 3 (regulation, case paper, mu=1.0)`` (clipped)."""
    text = ', '.join([task.scenario] + ([f'case {task.case}'] if task.case else [])
                     + [f'{k}={v}' for k, v in task.assignments])
    return f'run {task.index} ({text if len(text) <= 200 else text[:200] + "..."})'
