"""``pjm init-study``: the paper's initialization question as three ready sweeps.

* ``methods/``: the paper's J_hat(0) against zero, seeded random and the true Jacobian at q0, over
  Latin-hypercube goals in the reachable workspace and every scenario;
* ``d0_map/``: a 2-D slice of the d0 domain (arm_joint_2 and arm_joint_3 entries): control and
  estimation convergence, with each criterion of Corollary 1 and the P_0 condition of eq. (11) /
  (A6) as a predictor (:mod:`pjm_sim.sweep.study_criteria`);
* ``bounds/``: eta across eq. (24), C2 across (A12) and beta across (A10) and the discrete (A14),
  all with ``allow_unsafe_tuning`` so the closed loop shows where it really breaks.

Each part is a resumable sweep folder; ``summary.md`` and ``figures/`` at the top hold the
headline table and maps. Sizes: see :data:`SIZES`; measured results: doc/studies.md.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pjm_control.controller_params import ControllerParams
from pjm_sim.run_config import PAPER_SCENARIOS
from pjm_sim.sweep.driver import run_tasks
from pjm_sim.sweep.executor import dask_client
from pjm_sim.sweep.results import ResultStore
from pjm_sim.sweep.spec import RunTask, Sample, SweepSpec, expand
from pjm_sim.sweep.study_report import write_study
from pjm_sim.sweep.summary import write_summary

__all__ = ['DEFAULT_D_I', 'PARTS', 'SIZES', 'StudySize', 'run_study', 'study_tasks', 'write_study']


@dataclass(frozen=True)
class StudySize:
    """How big the study is: goals per scenario, random seeds, d0 grid side, points per bound, run lengths."""

    goals: int
    seeds: int
    d0_side: int
    bound_points: int
    duration: float | None
    map_duration: float


SIZES = {
    'full': StudySize(goals=16, seeds=5, d0_side=21, bound_points=12, duration=None, map_duration=30.0),
    'small': StudySize(goals=3, seeds=3, d0_side=20, bound_points=8, duration=None, map_duration=15.0),
    'quick': StudySize(goals=2, seeds=1, d0_side=9, bound_points=6, duration=None, map_duration=15.0),
    'smoke': StudySize(goals=1, seeds=1, d0_side=3, bound_points=2, duration=0.5, map_duration=0.5),
}
"""``full``: d0 map 21 x 21 = 441 points of 30 s; ``small`` keeps a 400-point map (20 x 20) on 15 s runs
and fewer goals; ``quick``: an 81-point map (9 x 9) of 15 s runs, what fits a loaded 2-core machine
in half an hour (doc/studies.md gives what was measured); ``smoke`` (0.5 s runs) only checks the
machinery and proves nothing."""
D0_KEYS = ('init_d0[4]', 'init_d0[5]')
"""The d0 map's two axes: the z-row entries of arm_joint_2 and arm_joint_3 in J_hat(0)."""
D0_RANGE = (-0.2, 0.2)
GOAL_AXES = (('goal_offset[0]', -0.5, 0.5), ('goal_offset[1]', -0.5, 0.5), ('goal_offset[2]', -0.15, 0.05),
             ('circle_center_offset[0]', -0.2, 0.2), ('circle_center_offset[1]', -0.2, 0.2))
ETA_VALUES = (0.05, 0.5, 1.0, 2.0, 2.69, 3.5, 5.0, 8.0, 12.0, 20.0, 30.0, 50.0)
C2_VALUES = (0.05, 0.2, 0.4, 0.6, 0.69, 0.8, 1.0, 1.4, 2.0, 3.0, 5.0, 10.0)
BETA_SCALES = (0.1, 0.5, 1.0, 1.3, 2.0, 5.0, 10.0, 20.0, 24.0, 30.0, 50.0, 100.0)


def _subset(values: Sequence[float], n: int) -> tuple[float, ...]:
    return tuple(values[int(i)] for i in np.unique(np.linspace(0, len(values) - 1, n).round()))


def _base(size: StudySize) -> dict[str, dict[str, Any]]:
    if size.duration is not None and size.duration <= 15.0:  # the goal must move before the run ends
        return {'pjm_reference': {'disturbance_time': size.duration / 2}}
    return {}


def study_tasks(size: StudySize) -> dict[str, list[RunTask]]:
    """The runs of each part of the study."""
    base = _base(size)
    cases: list[tuple[tuple[str, Any], ...]] = [
        (('label', 'paper'), ('init', 'paper')), (('label', 'zero'), ('init', 'zero')),
        (('label', 'true J(q0)'), ('init', 'true'))]
    cases += [(('label', f'random seed {s}'), ('init', 'random'), ('init_seed', s)) for s in range(1, size.seeds + 1)]
    methods = SweepSpec('init-methods', base=base, scenarios=PAPER_SCENARIOS, duration=size.duration,
                        cases=tuple(cases), sample=Sample('lhs', size.goals, 0, GOAL_AXES))
    side = tuple(float(v) for v in np.linspace(*D0_RANGE, size.d0_side))
    d0_map = SweepSpec('d0-map', base=base, duration=size.map_duration, grid=tuple((k, side) for k in D0_KEYS))
    bounds: list[RunTask] = []
    defaults = ControllerParams()
    Bound = tuple[str, list[tuple[tuple[str, Any], ...]], Sequence[float]]
    per_bound: list[Bound] = [('eq. 24: eta', [(('eta', (v, v, v)),) for v in _subset(ETA_VALUES, size.bound_points)],
                  _subset(ETA_VALUES, size.bound_points)),
                 ('A12: C2 (C1 = 0.7)', [(('c2', v),) for v in _subset(C2_VALUES, size.bound_points)],
                  _subset(C2_VALUES, size.bound_points)),
                 ('A10/A14: beta scale', [tuple((f'beta_{a}', tuple(b * s for b in bs))
                                                for a, bs in zip('xyz', defaults.betas()))
                                          for s in _subset(BETA_SCALES, size.bound_points)],
                  _subset(BETA_SCALES, size.bound_points))]
    for name, assignment_sets, values in per_bound:
        for extra, value in zip(assignment_sets, values):
            spec = SweepSpec('bounds', base=base, duration=size.map_duration, allow_unsafe_tuning=True)
            bounds += expand(spec, start=len(bounds), extra=extra, tags=(('bound', name), ('value', value)))
    return {'methods': expand(methods), 'd0_map': expand(d0_map), 'bounds': bounds}


PARTS = ('methods', 'd0_map', 'bounds')
DEFAULT_D_I = (-0.1, 0.1)
"""The package's D_i box of criterion (iii) (``init_domain``'s default): the paper gives no number."""


def run_study(out: Path, *, size: str, scheduler: str | None, workers: int | None,
              parts: Sequence[str] = PARTS, domain: tuple[float, float] = DEFAULT_D_I) -> bool:
    """Run (or resume) the chosen parts into ``out``, then write the summary and figures; True if interrupted.

    Args:
        out: Study folder (one sub-folder per part).
        size: A key of :data:`SIZES`.
        scheduler: Dask scheduler address, or None for a local cluster of ``workers``.
        workers: Local workers.
        parts: Which of :data:`PARTS` to run and report.
        domain: The D_i box of criterion (iii) the d0 map is judged with (the package's choice).
    """
    every = study_tasks(SIZES[size])
    chosen = {name: every[name] for name in PARTS if name in parts}
    tables: dict[str, pd.DataFrame] = {}
    t0 = time.perf_counter()
    with dask_client(scheduler=scheduler, workers=workers) as client:
        for name, tasks in chosen.items():
            store = ResultStore(out / name, identity=[t.id for t in tasks])
            outcome = run_tasks(client, tasks, store, label=f'init-study {name}')
            tables[name] = outcome.table
            keys = D0_KEYS if name == 'd0_map' else ()
            write_summary(outcome.table, out / name, name=f'init-study {name}', keys=keys)
            if outcome.interrupted:
                return True
    wall = time.perf_counter() - t0
    write_study(out, tables, size=size, tasks=chosen, domain=domain, wall=wall)
    return False
