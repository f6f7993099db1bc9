"""The study reports follow their numbers: Corollary 1 as predictors, tuning summaries, the parameters file.

No runs: the rows are written by hand, so every expected count is computed here.
"""

from __future__ import annotations

import inspect
import math
from types import SimpleNamespace

import pytest
import yaml

from pjm_sim.extras import sweep_extra_hint

if (_MISSING := sweep_extra_hint('test_studies.py')) is not None:
    pytest.skip(_MISSING, allow_module_level=True)
import pandas as pd  # only once the sweep extra is known to be there

from pjm_sim.sweep import tune
from pjm_sim.sweep.study_criteria import confusion, criteria_lines, outcomes
from pjm_sim.sweep.tune import load_tune_spec
from pjm_sim.sweep.tune_report import LOSING_FILE, WINNING_FILE, trial_counts, write_tuning

SPEC = {'duration': 15.0, 'scenarios': ['regulation'],
        'sample': {'method': 'lhs', 'n': 1, 'seed': 1, 'axes': {'goal_offset[0]': [-0.2, 0.2]}},
        'held_out': {'method': 'lhs', 'n': 2, 'seed': 9, 'axes': {'goal_offset[0]': [-0.2, 0.2]}},
        'search': {'mu': {'low': 0.5, 'high': 2.0, 'log': True}, 'c1': [0.5, 1.0], 'c2': [0.1, 1.0]}}


def _row(*, iae: float, settle: float | None = 5.0, eps: float = 0.5, scenario: str = 'regulation',
         duration: float = 15.0) -> dict:
    row = {'error': None, 'iae_m_s': iae, 'saturated_fraction': 0.0, 'estimation_error_final': eps,
           'scenario': scenario, 'duration_s': duration, 'success': settle is not None}
    row.update({f'settling_time_s.{a}': settle for a in 'xyz'})
    return row


def test_confusion_counts_each_cell():
    c = confusion([True, True, False, False, True], [True, False, False, True, True])
    assert (c.n, c.tp, c.fp, c.tn, c.fn) == (5, 2, 1, 1, 1) and c.accuracy == pytest.approx(3 / 5)


def test_outcomes_separate_control_from_estimation():
    # settles at 9 s of 15 (held 6 s >= 5 s): converged; at 11 s (held 4 s): not; never: not
    table = pd.DataFrame([_row(iae=1.0, settle=9.0, eps=0.1), _row(iae=1.0, settle=11.0, eps=0.3),
                          _row(iae=1.0, settle=None, eps=0.5)])
    out = outcomes(table, pd.Series([1.0, 0.5, 2.0]))
    assert out['control'].tolist() == [True, False, False]
    assert out['eps_abs'].tolist() == [True, False, False]  # <= 0.16
    assert out['eps_rel'].tolist() == [True, False, True]  # <= half of ||epsilon(0)||: 0.5 <= 1.0


def test_criteria_tables_carry_n_and_the_four_cells():
    table = pd.DataFrame([_row(iae=1.0, settle=9.0), _row(iae=1.0, settle=None), _row(iae=1.0, settle=2.0)])
    preds = {'cor1.i': [False] * 3, 'cor1.ii': [True] * 3, 'cor1.iii': [True, True, False], 'cor1.iv': [True] * 3,
             'cor1.all': [False] * 3, 'cor1.ii-iv': [True, True, False], 'p0.pd': [True, False, True],
             'p0.eq11': [True] * 3, 'eps0': [1.0] * 3}
    merged = table.assign(**preds)
    text = '\n'.join(criteria_lines(merged, domain=(-0.1, 0.1)))
    assert 'D_i = [-0.1, 0.1]' in text and "package's choice" in text
    assert 'converged (every axis within tolerance for at least the last 5 s) -- 2 of 3 runs' in text
    # (iii) holds for rows 0, 1; converged rows 0, 2: TP 1, FP 1, TN 0, FN 1
    assert '| (iii) J_hat(0) in D_i | 3 | 2 | 1 | 1 | 0 | 1 | 33% |' in text
    # P_0 positive definite holds for rows 0, 2 = the converged ones
    assert '| (A6) P_0 positive definite | 3 | 2 | 2 | 0 | 1 | 0 | 100% |' in text


def test_tune_keeps_no_copy_of_the_bounds():
    source = inspect.getsource(tune)
    assert 'upper_bound' in source and 'beta_bound' not in source and 'eta_bound' not in source


def test_default_budget_scales_with_the_dimension(tmp_path):
    path = tmp_path / 'tune.yaml'
    path.write_text(yaml.safe_dump(SPEC))
    spec = load_tune_spec(path)
    assert (spec.trials, spec.startup_trials, spec.enough_trials) == (30, 6, 30)  # 3 values: 10 and 2 per value


def _tuning(tmp_path, *, held_best_iae: float, states=('complete', 'complete')):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / 'tune.yaml'
    path.write_text(yaml.safe_dump(SPEC))
    spec = load_tune_spec(path)
    records = [{'trial': i, 'state': s, 'objective': 1.0 + i if s == 'complete' else math.nan}
               for i, s in enumerate(states)]
    best = (SimpleNamespace(number=0, value=1.0), (('mu', 1.5), ('c1', 0.9), ('c2', 0.8)))
    held = {'defaults': [_row(iae=1.0), _row(iae=1.0)], 'best': [_row(iae=held_best_iae), _row(iae=held_best_iae)]}
    table = pd.DataFrame({'phase': ['train'] * 3, 'error': [None, None, 'RunError: boom']})
    out = tmp_path / 'out'
    out.mkdir()
    write_tuning(out, spec=spec, records=records, defaults=1.2, best=best, held=held, table=table,
                 base_config=None, interrupted=False)
    return out, (out / 'summary.md').read_text()


def test_two_trials_cannot_conclude(tmp_path):
    _, text = _tuning(tmp_path, held_best_iae=0.5)
    assert 'Not enough trials to conclude: 2 completed' in text and 'budget for 3 searched values is 30' in text
    assert '2 trials: 2 ran; 3 training runs in all' in text and '1 of them failed' in text
    assert 'refused' not in text and 'already at the optimum' not in text


def test_best_params_written_only_when_it_wins_on_held_out_goals(tmp_path):
    out, text = _tuning(tmp_path / 'lose', held_best_iae=1.34)
    assert not (out / WINNING_FILE).exists() and (out / LOSING_FILE).exists()
    assert 'does not beat the paper defaults' in text and '+34.0 %' in text
    out, text = _tuning(tmp_path / 'win', held_best_iae=0.5)
    assert (out / WINNING_FILE).exists() and not (out / LOSING_FILE).exists()
    assert 'has the lower mean objective' in text and '-50.0 %' in text


def test_refused_counts_are_the_refused_trials():
    frame = pd.DataFrame({'state': ['complete', 'refused', 'complete']})
    counts = trial_counts(frame, pd.DataFrame({'phase': ['train'], 'error': [None]}))
    assert (counts['trials'], counts['complete'], counts['refused'], counts['train_failed']) == (3, 2, 1, 0)
