"""``pjm tune``: seeded Optuna (TPE) search for eta, mu, beta, C1, C2 on the Dask executor.

A tuning spec is a sweep spec (its runs are the training set of every trial) plus ``search``,
``objective``, ``held_out``, ``trials``, ``seed`` and ``startup_trials`` (doc/studies.md;
example: ``config/sweeps/tune_youbot.yaml``). Only admissible configurations are proposed: each
searched value is drawn inside its own range cut down by the tuning bound it is subject to, given
the values drawn before it -- eta by eq. (24) with the drawn mu, C2 < C1 (A12), beta by (A10) and
the discrete (A14) -- and a proposal the controller still refuses is marked failed without a run.
The best configuration and the defaults are then both measured on held-out goals.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.tuning import upper_bound
from pjm_sim.run_config import RunConfig
from pjm_sim.sweep.executor import dask_client, execute, worker_count
from pjm_sim.sweep.results import ResultStore
from pjm_sim.sweep.runner import build_config
from pjm_sim.sweep.spec import SpecError, SweepSpec, expand, parse_sample, parse_spec, read_spec, resolve_key

__all__ = ['Dim', 'Objective', 'TuneSpec', 'load_tune_spec', 'run_tuning']

TUNE_KEYS = ('held_out', 'search', 'objective', 'trials', 'seed', 'startup_trials')
METRICS = ('iae', 'settling', 'rms')
_WEIGHTS = ('saturation_penalty', 'unsettled_penalty', 'failed_value', 'estimation_weight')
TRIALS_PER_DIM = 10
"""Default budget: 10 trials per searched value (``trials`` and ``startup_trials`` unset in the spec).
A search with fewer completed trials than this says it cannot conclude."""
STARTUP_PER_DIM = 2
"""Default random (TPE start-up) trials per searched value."""
_FIRST = ('mu', 'omega_sat', 'c1')
"""Drawn before the values their bounds depend on."""


@dataclass(frozen=True)
class Dim:
    """One searched value: ``key`` in ``[low, high]`` (log-uniform if ``log``); ``scale``: a factor on
    the base value of the whole list parameter ``key``."""

    key: str
    low: float
    high: float
    log: bool = False
    scale: bool = False


@dataclass(frozen=True)
class Objective:
    """Cost of one run: the metric plus penalties; a trial's objective is the mean over its runs.

    Attributes:
        metric: ``iae`` (sum over axes of the integral of ``|e_i|`` dt, m s), ``settling`` (slowest
            axis, s; the run length if unsettled) or ``rms`` (sum of the second-half RMS errors, m).
        saturation_penalty: Times the fraction of steps with a saturated joint.
        unsettled_penalty: Per axis that does not settle.
        failed_value: Cost of a run that failed or was refused.
        estimation_weight: Times the run's final estimation error ||epsilon|| = ||J* - J_hat||
            (Frobenius, report.json ``estimation_error_final``): 0 tunes for control alone.
    """

    metric: str = 'iae'
    saturation_penalty: float = 0.0
    unsettled_penalty: float = 1.0
    failed_value: float = 100.0
    estimation_weight: float = 0.0

    def cost(self, row: Mapping[str, Any]) -> float:
        """The cost of one results row."""
        if row.get('error') is not None:
            return self.failed_value
        settle = [row.get(f'settling_time_s.{a}') for a in 'xyz']
        unsettled = sum(1 for v in settle if v is None or (isinstance(v, float) and math.isnan(v)))
        if self.metric == 'iae':
            value = float(row['iae_m_s'])
        elif self.metric == 'settling':
            value = float(row['duration_s']) if unsettled else max(float(v) for v in settle if v is not None)
        else:
            value = sum(float(row[f'rms_error_m.{a}']) for a in 'xyz')
        eps = row.get('estimation_error_final') if self.estimation_weight else 0.0
        if eps is None or (isinstance(eps, float) and math.isnan(eps)):
            return self.failed_value
        return (value + self.saturation_penalty * float(row['saturated_fraction']) + self.unsettled_penalty * unsettled
                + self.estimation_weight * float(eps))

    def describe(self) -> str:
        """The objective in words, for the summary."""
        text = (f'`{self.metric}` + {self.unsettled_penalty:g} per unsettled axis'
                + (f' + {self.saturation_penalty:g} x saturated share' if self.saturation_penalty else ''))
        return text + (f' + {self.estimation_weight:g} x final ‖ε‖' if self.estimation_weight else
                       ' (control error only: estimation_weight 0)')


@dataclass(frozen=True)
class TuneSpec:
    """A validated tuning spec: training and held-out runs, search space, objective, budget."""

    train: SweepSpec
    held_out: SweepSpec
    dims: tuple[Dim, ...]
    objective: Objective
    trials: int = 20
    seed: int = 0
    startup_trials: int = 8

    @property
    def enough_trials(self) -> int:
        """Completed trials needed to draw a conclusion: :data:`TRIALS_PER_DIM` per searched value."""
        return TRIALS_PER_DIM * len(self.dims)


def _dims(raw: Any, base: ControllerParams) -> tuple[Dim, ...]:
    if not isinstance(raw, Mapping) or not raw:
        raise SpecError('search', 'expected a mapping of key: [low, high] or {low, high, log} or {scale: [low, high]}')
    dims = []
    for key, value in raw.items():
        key, where = str(key), f'search.{key}'
        targets = resolve_key(key)
        if any(t.attr != 'controller' for t in targets):
            raise SpecError(where, 'only pjm_controller parameters are tuned')
        kind = type(getattr(base, targets[0].name))
        scale = isinstance(value, Mapping) and 'scale' in value
        if scale:
            if kind is not tuple or targets[0].index is not None:
                raise SpecError(where, 'scale applies to a whole list parameter (e.g. beta_z)')
            value = value['scale']
        elif targets[0].index is None and kind is tuple:
            raise SpecError(where, f'{key} is a list: search one entry ({key}[0]) or {{scale: [low, high]}}')
        log = bool(value.get('log', False)) if isinstance(value, Mapping) else False
        bounds = [value.get('low'), value.get('high')] if isinstance(value, Mapping) else value
        if not (isinstance(bounds, list) and len(bounds) == 2
                and all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)):
            raise SpecError(where, f'expected [low, high], got {value!r}')
        low, high = float(bounds[0]), float(bounds[1])
        if not low < high or (log and low <= 0):
            raise SpecError(where, f'empty range [{low!r}, {high!r}]: need low < high (and low > 0 with log)')
        dims.append(Dim(key, low, high, log, scale))
    return tuple(sorted(dims, key=lambda d: (d.key not in _FIRST, _FIRST.index(d.key) if d.key in _FIRST else 0)))


def _objective(raw: Any) -> Objective:
    raw = raw or {}
    if not isinstance(raw, Mapping):
        raise SpecError('objective', 'expected {metric: iae|settling|rms, saturation_penalty, unsettled_penalty}')
    extra = sorted(set(raw) - {'metric', *_WEIGHTS})
    if extra:
        raise SpecError(f'objective.{extra[0]}', f'unknown key; use metric, {", ".join(_WEIGHTS)}')
    if raw.get('metric', 'iae') not in METRICS:
        raise SpecError('objective.metric', f'{raw.get("metric")!r} is not one of {", ".join(METRICS)}')
    for key in _WEIGHTS:
        if key in raw and not (isinstance(raw[key], (int, float)) and raw[key] >= 0):
            raise SpecError(f'objective.{key}', f'expected a number >= 0, got {raw[key]!r}')
    kwargs: dict[str, Any] = {k: (float(v) if k != 'metric' else v) for k, v in raw.items()}
    return Objective(**kwargs)


def _count(doc: Mapping[str, Any], key: str, default: int, low: int) -> int:
    value = doc.get(key, default)
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise SpecError(key, f'expected an integer >= {low}, got {value!r}')
    return value


def load_tune_spec(path: str | Path) -> TuneSpec:
    """Read and validate a tuning spec.

    Raises:
        SpecError: one line naming the key.
    """
    path = Path(path)
    doc = read_spec(path, what='tuning spec')
    train = parse_spec(doc, name=path.stem, where=path.parent, extra_keys=TUNE_KEYS)
    held = parse_sample(doc.get('held_out'), where='held_out')
    if held is None:
        raise SpecError('held_out', 'give held-out goals: {method, n, seed, axes} like sample')
    base = _base_config(train).controller
    dims = _dims(doc.get('search'), base)
    return TuneSpec(train, replace(train, sample=held), dims, _objective(doc.get('objective')),
                    _count(doc, 'trials', TRIALS_PER_DIM * len(dims), 1), _count(doc, 'seed', 0, 0),
                    _count(doc, 'startup_trials', STARTUP_PER_DIM * len(dims), 1))


def _base_config(spec: SweepSpec) -> RunConfig:
    sections = {k: dict(v) for k, v in spec.base.items()}
    return RunConfig.from_sections(sections, scenario=spec.scenarios[0])


def _upper(dim: Dim, values: Mapping[str, Any], base: ControllerParams) -> float:
    """The bound ``dim`` is subject to (:func:`pjm_control.tuning.upper_bound`), given the values drawn so far."""
    name = resolve_key(dim.key)[0].name
    top = upper_bound(name, base.replace(allow_unsafe_tuning=True, **values))
    if dim.scale and math.isfinite(top):
        top /= max(abs(v) for v in getattr(base, name)) or 1.0
    return top


def suggest(trial: Any, dims: Sequence[Dim], base: ControllerParams) -> tuple[tuple[str, Any], ...] | None:
    """The trial's assignments, drawn inside the bounds; ``None`` if a cut-down range is empty."""
    values: dict[str, Any] = {}
    out: list[tuple[str, Any]] = []
    for dim in dims:
        low, high = dim.low, min(dim.high, _upper(dim, values, base))
        u = trial.suggest_float(dim.key, 0.0, 1.0)
        if high < low:
            return None
        v = low * (high / low) ** u if dim.log else low + u * (high - low)
        name = resolve_key(dim.key)[0].name
        if dim.scale:
            out.append((name, tuple(float(b * v) for b in getattr(base, name))))
            trial.set_user_attr(f'{dim.key}*', v)
        else:
            out.append((dim.key, float(v)))
            trial.set_user_attr(dim.key, float(v))
            if '[' not in dim.key:
                values[name] = float(v)
    trial.set_user_attr('_assignments', [[k, list(v) if isinstance(v, tuple) else v] for k, v in out])
    return tuple(out)


class _Runner:
    """Runs task lists on the cluster into the store and returns their rows."""

    def __init__(self, client: Any, store: ResultStore) -> None:
        self.client = client
        self.store = store
        self.index = 0

    def __call__(self, spec: SweepSpec, extra: tuple[tuple[str, Any], ...], tags: tuple[tuple[str, Any], ...]) \
            -> list[dict[str, Any]]:
        return self.many([(spec, extra, tags)])[0]

    def many(self, jobs: Sequence[tuple[SweepSpec, tuple[tuple[str, Any], ...], tuple[tuple[str, Any], ...]]]) \
            -> list[list[dict[str, Any]]]:
        groups = []
        for spec, extra, tags in jobs:
            groups.append(expand(spec, start=self.index, extra=extra, tags=tags))
            self.index += len(groups[-1])
        rows: dict[int, dict[str, Any]] = {}

        def on_row(row: dict[str, Any]) -> None:
            self.store.add(dict(row))
            rows[row['index']] = row

        execute(self.client, [t for g in groups for t in g], on_row)
        return [[rows[t.index] for t in g] for g in groups]


def _mean_cost(objective: Objective, rows: Sequence[Mapping[str, Any]]) -> float:
    return float(sum(objective.cost(r) for r in rows) / max(len(rows), 1))


def _refusal(spec: TuneSpec, assignments: tuple[tuple[str, Any], ...]) -> str | None:
    task = expand(spec.train, extra=assignments)[0]
    try:
        build_config(task)
    except ParameterError as exc:
        return str(exc)
    return None


def run_tuning(spec_path: Path, out: Path, *, trials: int | None = None, scheduler: str | None = None,
               workers: int | None = None) -> bool:
    """Tune, write the outputs to ``out`` (doc/studies.md); True when interrupted."""
    import optuna

    spec = load_tune_spec(spec_path)
    if trials is not None:
        if trials < 1:
            raise SpecError('--trials', f'{trials}: give at least 1')
        spec = replace(spec, trials=trials)
    store = ResultStore(out, identity=None)
    base = _base_config(spec.train).controller
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=spec.seed, n_startup_trials=spec.startup_trials)
    study = optuna.create_study(direction='minimize', sampler=sampler)
    records: list[dict[str, Any]] = []
    interrupted = False
    with dask_client(scheduler=scheduler, workers=workers) as client:
        run = _Runner(client, store)
        try:
            defaults = _mean_cost(spec.objective, run(spec.train, (), (('phase', 'train'), ('trial', -1))))
            _search(spec, study, run, base, records, worker_count(client))
        except KeyboardInterrupt:
            interrupted = True
            defaults = records[0]['objective'] if records else math.nan
        best = _best(study)
        held = {}
        if best is not None and not interrupted:
            held = {name: run(spec.held_out, extra, (('phase', 'held_out'), ('trial', label)))
                    for name, extra, label in (('defaults', (), -1), ('best', best[1], best[0].number))}
    table = store.consolidate()
    from pjm_sim.sweep.tune_report import write_tuning

    write_tuning(out, spec=spec, records=records, defaults=defaults, best=best, held=held, table=table,
                 base_config=_base_config(spec.train), interrupted=interrupted)
    return interrupted


def _search(spec: TuneSpec, study: Any, run: _Runner, base: ControllerParams, records: list[dict[str, Any]],
            batch: int) -> None:
    import optuna

    while len(records) < spec.trials:
        asked = [study.ask() for _ in range(min(batch, spec.trials - len(records)))]
        jobs, pending = [], []
        for trial in asked:
            assignments = suggest(trial, spec.dims, base)
            refusal = 'a cut-down range is empty' if assignments is None else _refusal(spec, assignments)
            if assignments is None or refusal is not None:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
                records.append({'trial': trial.number, 'state': 'refused', 'objective': math.nan,
                                'refusal': refusal, **_attrs(trial)})
                continue
            jobs.append((spec.train, assignments, (('phase', 'train'), ('trial', trial.number))))
            pending.append(trial)
        for trial, rows in zip(pending, run.many(jobs)):
            value = _mean_cost(spec.objective, rows)
            study.tell(trial, value)
            records.append({'trial': trial.number, 'state': 'complete', 'objective': value, 'refusal': None,
                            'runs': len(rows), 'settled': sum(bool(r.get('success')) for r in rows),
                            **_attrs(trial)})
        records.sort(key=lambda r: r['trial'])
        values = [r['objective'] for r in records if r['state'] == 'complete']
        print(f'tune: {len(records)}/{spec.trials} trials, best {min(values) if values else math.nan:.6g}',
              file=sys.stderr, flush=True)


def _best(study: Any) -> tuple[Any, tuple[tuple[str, Any], ...]] | None:
    try:
        trial = study.best_trial
    except ValueError:
        return None
    return trial, assignments_of(trial)


def assignments_of(trial: Any) -> tuple[tuple[str, Any], ...]:
    """The values a trial ran with (as applied to the base parameters)."""
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in trial.user_attrs['_assignments'])


def _attrs(trial: Any) -> dict[str, Any]:
    return {k: v for k, v in trial.user_attrs.items() if not k.startswith('_')}
