"""Corollary 1's criteria and the P_0 condition as predictors of convergence (``pjm init-study``).

Outcomes (per run, from its results row):

* **control convergence**: every axis settles within the sweep's tolerance and stays there to the
  end of the run, for at least the last :data:`HOLD_S` = 5 s (a run too short for that counts as
  not converged; the summary states the run length);
* **estimation convergence, absolute**: final ||epsilon|| = ||J* - J_hat||_F <= 0.16, the level the
  paper says its initialization guarantees (text after eq. 10, Fig. 1);
* **estimation convergence, relative**: final ||epsilon|| <= half of ||epsilon(0)|| =
  ||J*(q0) - J_hat(0)||_F (the package's choice of "clearly reduced").

Predictors (per J_hat(0), computed here without a run): criteria (i)-(iv) of Corollary 1 one by
one as :func:`pjm_control.initialization.validate_initial_jacobian` states them, with the study's
D_i box (the paper gives no number for D_i: the box is the package's choice, a parameter of the
study), their conjunction, and the paper's P_0 = J*(q0) J_hat(0)^+ (eq. 11 / A6): positive
definite, and ||I - P_0|| <= P_k^max = 1.85.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from pjm_control.initialization import P0_MAX, initial_jacobian, p0_condition, validate_initial_jacobian
from pjm_sim.engines.common import true_jacobian
from pjm_sim.sweep.runner import build_config
from pjm_sim.sweep.spec import RunTask
from pjm_sim.sweep.summary import settle_max

__all__ = ['EPS_ABSOLUTE', 'EPS_RELATIVE', 'HOLD_S', 'OUTCOMES', 'PREDICTORS', 'Confusion', 'confusion',
           'criteria_frame', 'criteria_lines', 'merge', 'outcomes', 'p0_lines']

EPS_ABSOLUTE = 0.16
HOLD_S = 5.0
EPS_RELATIVE = 0.5
OUTCOMES = {'control': f'control converged (every axis within tolerance for at least the last {HOLD_S:g} s)',
            'eps_abs': f'final ‖ε‖ <= {EPS_ABSOLUTE:g}',
            'eps_rel': f'final ‖ε‖ <= {EPS_RELATIVE:g} ‖ε(0)‖'}
PREDICTORS = {'cor1.i': '(i) kinematic constraints', 'cor1.ii': '(ii) full rank',
              'cor1.iii': '(iii) J_hat(0) in D_i', 'cor1.iv': '(iv) D_i and J_hat(0) in D',
              'cor1.all': '(i)-(iv) all', 'cor1.ii-iv': '(ii)-(iv)',
              'p0.pd': '(A6) P_0 positive definite', 'p0.eq11': f'(11) ‖I - P_0‖ <= {P0_MAX:g}'}


@dataclass(frozen=True)
class Confusion:
    """A predictor against an outcome: n and true/false positives/negatives."""

    n: int
    tp: int
    fp: int
    tn: int
    fn: int

    @property
    def accuracy(self) -> float:
        """Share of correct predictions (NaN for n = 0)."""
        return (self.tp + self.tn) / self.n if self.n else float('nan')


def confusion(predicted: Sequence[bool] | pd.Series, actual: Sequence[bool] | pd.Series) -> Confusion:
    """Count the four cells (positive = predicted / actually converged)."""
    p, a = np.asarray(predicted, dtype=bool), np.asarray(actual, dtype=bool)
    return Confusion(int(p.size), int((p & a).sum()), int((p & ~a).sum()), int((~p & ~a).sum()),
                     int((~p & a).sum()))


def criteria_frame(tasks: Sequence[RunTask], *, domain: tuple[float, float]) -> pd.DataFrame:
    """Per task id: criteria (i)-(iv) with ``domain`` as D_i, ||epsilon(0)||, and the P_0 numbers."""
    rows = []
    truth: dict[tuple[str, str], np.ndarray] = {}
    for task in tasks:
        config, _ = build_config(task)
        c = config.controller
        spec = replace(c.init_spec(), domain=domain)
        J0, _ = initial_jacobian(c.init_method, spec, seed=c.init_seed, matrix=c.init_matrix_array())
        report = validate_initial_jacobian(J0, spec)
        key = (task.scenario, repr(config.sim))
        if key not in truth:
            truth[key] = np.asarray(true_jacobian(config)).reshape(J0.shape)
        p0 = p0_condition(truth[key], J0, xi=c.xi)
        row = {'id': task.id, **{f'cor1.{k.name}': k.holds for k in report.criteria}}
        row['cor1.all'] = report.all_hold
        row['cor1.ii-iv'] = all(k.holds for k in report.criteria[1:])
        row.update({'p0.pd': p0.positive_definite, 'p0.eq11': p0.within_eq11,
                    'p0.min_sym_eig': p0.min_symmetric_eigenvalue, 'p0.min_real_eig': p0.min_real_eigenvalue,
                    'p0.deviation': p0.deviation, 'eps0': float(np.linalg.norm(truth[key] - J0))})
        rows.append(row)
    return pd.DataFrame(rows)


def outcomes(table: pd.DataFrame, eps0: pd.Series) -> pd.DataFrame:
    """The three outcomes of :data:`OUTCOMES` per row of a results table (``eps0`` aligned to it)."""
    settle = settle_max(table)
    duration = pd.to_numeric(table.get('duration_s'), errors='coerce')
    eps = pd.to_numeric(table.get('estimation_error_final'), errors='coerce')
    return pd.DataFrame({'control': (settle <= duration - HOLD_S).fillna(False).astype(bool),
                         'eps_abs': (eps <= EPS_ABSOLUTE).fillna(False).astype(bool),
                         'eps_rel': (eps <= EPS_RELATIVE * eps0).fillna(False).astype(bool)}, index=table.index)


def criteria_lines(merged: pd.DataFrame, *, domain: tuple[float, float]) -> list[str]:
    """Markdown: one confusion table per outcome, one row per predictor, with n."""
    outs = outcomes(merged, merged['eps0'])
    lines = [f'D_i = [{domain[0]:g}, {domain[1]:g}] for every free entry of J_hat(0) (criterion iii): the paper '
             'gives no number for D_i, this box is the package\'s choice (`--d-i LOW HIGH`). D = {|J_ij| <= 2}.', '']
    for key, text in OUTCOMES.items():
        actual = outs[key]
        lines += [f'Outcome: {text} -- {int(actual.sum())} of {len(actual)} runs.', '',
                  '| predictor (positive = holds) | n | holds | TP | FP | TN | FN | accuracy |',
                  '|---|---|---|---|---|---|---|---|']
        for pred, name in PREDICTORS.items():
            c = confusion(merged[pred].astype(bool), actual)
            lines.append(f'| {name} | {c.n} | {c.tp + c.fp} | {c.tp} | {c.fp} | {c.tn} | {c.fn} | '
                         f'{c.accuracy:.0%} |')
        lines.append('')
    return lines


def p0_lines(merged: pd.DataFrame) -> list[str]:
    """Markdown: the P_0 numbers of converged and unconverged runs side by side."""
    outs = outcomes(merged, merged['eps0'])
    lines = ['| P_0 quantity | control converged: min / median / max | not converged: min / median / max |',
             '|---|---|---|']
    for col, name in (('p0.min_sym_eig', 'min eigenvalue of (P_0 + P_0^T)/2'),
                      ('p0.min_real_eig', 'min real part of eig(P_0)'), ('p0.deviation', '‖I - P_0‖₂')):
        cells = []
        for mask in (outs['control'], ~outs['control']):
            v = merged.loc[mask, col].astype(float)
            cells.append(f'{v.min():.3g} / {v.median():.3g} / {v.max():.3g} (n = {len(v)})' if len(v) else '- (n = 0)')
        lines.append(f'| {name} | {cells[0]} | {cells[1]} |')
    return lines + ['']


def merge(table: pd.DataFrame, frame: pd.DataFrame) -> pd.DataFrame:
    """The results table with the predictors of :func:`criteria_frame` joined on ``id``."""
    drop = [c for c in frame.columns if c != 'id' and c in table.columns]
    return table.drop(columns=drop).merge(frame, on='id', how='left')


