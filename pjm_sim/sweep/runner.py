"""One run of a sweep: a :class:`~pjm_sim.sweep.spec.RunTask` to one results row.

The run is ``pjm run --engine core`` without the CLI: the RunConfig is the base parameters with the
task's values applied (:func:`build_config`), the core engine keeps the run's series in memory
(:class:`~pjm_sim.engines.steps.StepSeries`: no bag, no temporary file, unless the spec keeps bags)
and :func:`pjm_sim.analysis.metrics` computes from them the same metrics as ``pjm report`` from the
bag (the same code path, tested equal to the last digit).
:func:`run_task` never raises: a refused configuration (a tuning bound of the stability analysis,
unless the spec sets ``allow_unsafe_tuning``) is a row with ``refused_by`` set, any other failure a
row with ``error`` set. Columns: see README, "Sweeps".
"""

from __future__ import annotations

import io
import os
import socket
import tarfile
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ControlError, ParameterError, TuningError
from pjm_control.initialization import initial_jacobian
from pjm_sim.analysis import load_run, metrics
from pjm_sim.engines.common import RunError, apply_init, check_sample_times, check_topics, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import META_ENGINE, META_INIT, RunConfig
from pjm_sim.sweep.spec import INIT_KEY, RunTask, SpecError, describe, resolve_key

__all__ = ['BAG_FIELD', 'NONDETERMINISTIC', 'build_config', 'check_tasks', 'flatten', 'run_task']

BAG_FIELD = '_bag_tar'
"""Row field carrying the bag (a tar archive) back to the driver when the spec keeps bags."""
NONDETERMINISTIC = ('wall_time_s', 'real_time_factor', 'run_wall_time_s', 'worker')
"""Columns that differ between two executions of the same run; every other column is bit-identical."""


NODES = ('sim', 'controller', 'scenario', 'recorder')
"""The RunConfig attributes, one per node."""


def _base_config(task: RunTask) -> tuple[RunConfig, bool]:
    """The base parameters with the task's duration, tuning bounds unchecked, and whether the spec
    or the base allows a violated tuning bound."""
    sections = {k: dict(v) for k, v in task.base.items()}
    ctrl = sections.setdefault(ControllerParams.node_name, {})
    allowed = bool(ctrl.get('allow_unsafe_tuning', False)) or task.allow_unsafe_tuning
    ctrl['allow_unsafe_tuning'] = True  # the bounds are checked once, on the final values
    if task.duration is not None:
        sections.setdefault('pjm_reference', {})['duration'] = task.duration
    return RunConfig.from_sections(sections, scenario=task.scenario), allowed


def _changes(task: RunTask, config: RunConfig) -> tuple[dict[str, dict[str, Any]], str | None]:
    """The task's values per node (``{attr: {name: value}}``) over ``config``, and its ``init``."""
    changes: dict[str, dict[str, Any]] = {}
    init = None
    for key, value in task.assignments:
        if key == INIT_KEY:
            init = value
            continue
        for target in resolve_key(key, config):
            part = changes.setdefault(target.attr, {})
            if target.index is None:
                part[target.name] = value
            else:
                current = list(part.get(target.name, getattr(getattr(config, target.attr), target.name)))
                current[target.index] = value
                part[target.name] = tuple(current)
    return changes, init


def build_config(task: RunTask) -> tuple[RunConfig, str]:
    """The run's configuration and its ``init`` label.

    Raises:
        TuningError: a tuning bound is violated and neither the spec nor the base allows it.
        ParameterError, ControlError: any other invalid combination, naming the key.
    """
    config, allowed = _base_config(task)
    changes, init = _changes(task, config)
    config = RunConfig(**{attr: getattr(config, attr).replace(**changes[attr]) if attr in changes
                          else getattr(config, attr) for attr in NODES})
    if init is not None:
        config = apply_init(config, init)
    controller = config.controller.replace(allow_unsafe_tuning=allowed)  # raises TuningError if refused
    config = RunConfig(config.sim, controller, config.scenario, config.recorder)
    return config, init if init is not None else controller.init_method


def check_tasks(tasks: Sequence[RunTask]) -> list[RunTask]:
    """Check every run against the bounds ``pjm run`` enforces, before the first one runs: every
    parameter within its bound (a ``duration`` of 1e6 s, a sample time), the rules between the
    parameters of a node, the controller at the plant's sample time, the recorded topics; returns
    the runs a tuning bound refuses (they become rows with ``refused_by`` set, unless
    ``allow_unsafe_tuning``). Each distinct set of one node's values is checked once.

    Raises:
        SpecError: naming the first run ``pjm run`` would refuse, and why.
    """
    bases: dict[tuple[Any, ...], tuple[RunConfig, bool]] = {}
    nodes: dict[tuple[Any, ...], Any] = {}
    refusals: dict[tuple[Any, ...], bool] = {}
    refused = []
    for task in tasks:
        try:
            key = (task.scenario, task.duration, task.allow_unsafe_tuning, id(task.base))
            if key not in bases:
                bases[key] = _base_config(task)
            config, allowed = bases[key]
            changes, init = _changes(task, config)
            if init not in (None, 'true'):  # true: the plant's Jacobian, no bound depends on it
                changes.setdefault('controller', {})['init_method'] = init
            parts = {}
            for attr in NODES:
                part = tuple(sorted(changes.get(attr, {}).items()))
                if (key, attr, part) not in nodes:
                    nodes[key, attr, part] = getattr(config, attr).replace(**dict(part))
                parts[attr] = nodes[key, attr, part]
            final = (key, 'controller', tuple(sorted(changes.get('controller', {}).items())))
            if final not in refusals:
                refusals[final] = parts['controller'].tuning_violations() != [] and not allowed
            if refusals[final]:
                refused.append(task)
            check_sample_times(RunConfig(**parts))
            check_topics(RunConfig(**parts))
        except (ParameterError, ControlError, RunError) as exc:
            raise SpecError(None, f'{describe(task)}: {exc}') from None
    return refused


def flatten(report: Mapping[str, Any]) -> dict[str, Any]:
    """report.json as one flat row: ``settling_time_s.x``, ``max_abs_joint_velocity.base_x``..."""
    row: dict[str, Any] = {}
    for key, value in report.items():
        if isinstance(value, Mapping):
            row.update({f'{key}.{sub}': v for sub, v in value.items()})
        elif isinstance(value, list):
            row[key] = '; '.join(map(str, value))
        else:
            row[key] = value
    return row


def _violations(controller: ControllerParams) -> str | None:
    found = controller.tuning_violations()
    return '; '.join(dict.fromkeys(f'eq. {v.equation}' for v in found)) or None


def _corollary1(controller: ControllerParams) -> dict[str, Any]:
    """Which criteria of Corollary 1 J_hat(0) meets (the validator's verdict, per run)."""
    _, report = initial_jacobian(controller.init_method, controller.init_spec(), seed=controller.init_seed,
                                 matrix=controller.init_matrix_array())
    row: dict[str, Any] = {f'cor1.{c.name}': c.holds for c in report.criteria}
    row['cor1.all'] = report.all_hold
    return row


def _tar(path: Path) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode='w:gz') as tar:
        tar.add(path, arcname='bag')
    return buffer.getvalue()


def _run(task: RunTask, row: dict[str, Any]) -> None:
    config, init = build_config(task)
    row['tuning_violations'] = _violations(config.controller)
    row.update(_corollary1(config.controller))
    if task.keep_bag:
        with tempfile.TemporaryDirectory(prefix='pjm-sweep-') as tmp:
            bag = Path(tmp) / 'bag'
            result = run_core(config, bag, metadata=metadata_for(config, engine='core', init=init), keep_series=True)
            row[BAG_FIELD] = _tar(bag)
    else:  # no bag: the analysis reads the run's series from memory, and its parameters as they are (no
        # YAML dump and parse of them: a sixth of a 10 s run's time)
        result = run_core(config, None, metadata={META_ENGINE: 'core', META_INIT: init}, keep_series=True)
    assert result.series is not None
    data = load_run(result.series, config=config)
    report = metrics(data, tolerance=task.tolerance)
    row.update(flatten(report))
    row['iae_m_s'] = float(np.sum(np.abs(data.error[1:]) * np.diff(data.t)[:, None])) if data.t.size > 1 else 0.0
    settled = [row.get(f'settling_time_s.{a}') for a in 'xyz']
    row['success'] = all(v is not None for v in settled) and not row['interrupted']


def run_task(task: RunTask) -> dict[str, Any]:
    """Run one task and return its row; never raises (see the module docstring)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {'id': task.id, 'index': task.index, 'scenario': task.scenario, 'case': task.case,
                           **dict(task.tags), **dict(task.assignments),
                           'success': False, 'error': None, 'refused_by': None}
    try:
        _run(task, row)
    except TuningError as exc:
        row.update(refused_by=f'eq. {exc.equation}', error=str(exc))
    except Exception as exc:  # a failing or diverging run is a row, never a crashed sweep
        row['error'] = ' '.join(f'{type(exc).__name__}: {exc}'.split())
    row['run_wall_time_s'] = time.perf_counter() - t0
    row['worker'] = f'{socket.gethostname()}:{os.getpid()}'
    return row
