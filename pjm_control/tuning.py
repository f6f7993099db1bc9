"""Tuning bounds of the stability analysis as checks.

Each check names the parameter, its value, the bound and the equation:

* eq. (24): ``0 < eta_i <= 2 (mu + ||omega_sat||^2) / ||omega_sat||^2`` with ``||omega_sat||`` the
  norm of the saturated joint-velocity vector, ``sqrt(n) * omega_sat`` (the worst case of (23)).
* (A12): ``C1 > C2 > 0``, so that s = 0 implies ``|e(k+1)| = (C2/C1)|e(k)|`` shrinks.
* (A10): ``0 < beta_ij <= beta_bound_i``.
* (A14), made discrete: the appendix writes ``K_s < 2I`` after dropping Ts. With K_s in 1/s (it
  multiplies a position error to give a velocity in eq. 33), eq. (30) with P_k = I gives
  ``e(k+1) = (I - Ts K_s) e(k)``, which contracts iff ``0 < Ts K_si < 2``. Since the FREN output
  never exceeds max_j beta_ij, the check is ``Ts * max_j beta_ij < 2`` per axis. (Read literally,
  K_s < 2I would forbid Table 1's own beta_z up to 8.16.)
* xi in (0, 1) and mu > 0 are field bounds (eq. 12, eq. 4).
* ``|omega_0| <= omega_sat``: the first command obeys the saturation too.
* task pose: the same bounds for the orientation rows (``eta_orientation``, ``beta_rx/ry/rz`` against
  ``beta_bound_orientation``), :func:`_orientation_rows`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pjm_control.errors import TuningError

if TYPE_CHECKING:
    from pjm_control.controller_params import ControllerParams

__all__ = ['MARGIN', 'check', 'eta_bound', 'upper_bound']

MARGIN = 1.0 - 1e-9
"""Factor on an open upper bound (``C2 < C1``, ``Ts * beta < 2``) so a value drawn at it is admissible."""


def eta_bound(mu: float, omega_sat: float, n_joints: int) -> float:
    """Upper bound of eta from eq. (24)."""
    sat_sq = n_joints * omega_sat ** 2
    return 2.0 * (mu + sat_sq) / sat_sq


def upper_bound(name: str, p: ControllerParams, *, index: int | None = None) -> float:
    """The largest admissible value of parameter ``name`` (entry ``index`` of a list) given the rest of ``p``.

    This is the one home of the tuning bounds as numbers (``pjm tune`` draws inside them):
    ``eta`` by eq. (24) with ``p.mu``; ``c2`` below ``p.c1`` (A12); each ``beta_x/y/z`` entry by
    (A10) ``beta_bound`` and the discrete (A14) ``Ts * beta < 2``. Any other name: ``inf`` (no
    tuning bound above; field bounds such as ``xi < 1`` are the parameter's own).

    Args:
        name: A :class:`~pjm_control.controller_params.ControllerParams` field.
        p: The other values (e.g. the ``mu`` and ``c1`` already drawn).
        index: List entry (unused: every entry of a list shares its bound).
    """
    del index  # every entry of eta and of a beta list has the same bound
    if name in ('eta', 'eta_orientation'):
        return eta_bound(p.mu, p.omega_sat, p.n_joints)
    if name == 'c2':
        return p.c1 * MARGIN
    if name in ('beta_x', 'beta_y', 'beta_z'):
        axis = 'xyz'.index(name[-1])
        return min(p.beta_bound[axis], 2.0 / p.sample_time * MARGIN)
    if name in ('beta_rx', 'beta_ry', 'beta_rz'):
        axis = 'xyz'.index(name[-1])
        return min(p.beta_bound_orientation[axis], 2.0 / p.sample_time * MARGIN)
    return math.inf


def check(p: ControllerParams) -> list[TuningError]:
    """All violated tuning bounds of ``p`` (empty when the tuning is admissible)."""
    out: list[TuningError] = []
    bound = eta_bound(p.mu, p.omega_sat, p.n_joints)
    for i, eta in enumerate(p.eta):
        if not 0.0 < eta <= bound:
            out.append(TuningError(f'eta[{i}]', eta,
                                   f'0 < eta <= 2(mu + ||omega_sat||^2)/||omega_sat||^2 = {bound:.4g}',
                                   '24', 'the PJM Lyapunov function could grow'))
    if not p.c1 > p.c2 > 0.0:
        out.append(TuningError('c2', p.c2, f'0 < C2 < C1 = {p.c1:g}', 'A12', 'e(k+1) = -(C2/C1) e(k) must contract'))
    for axis, betas, limit in zip('xyz', p.betas(), p.beta_bound):
        for j, b in enumerate(betas):
            if not 0.0 < b <= limit:
                out.append(TuningError(f'beta_{axis}[{j}]', b, f'0 < beta <= {limit:g}', 'A10'))
        kmax = max(betas)
        if not p.sample_time * kmax < 2.0:
            out.append(TuningError(f'beta_{axis}', kmax, f'Ts * max(beta) < 2 with Ts = {p.sample_time:g} s',
                                   'A14 (discrete form)', 'the per-step error map 1 - Ts K_s would not contract'))
    if p.task == 'pose':
        out += _orientation_rows(p, bound)
    if not math.fabs(p.omega_0) <= p.omega_sat:
        out.append(TuningError('omega_0', p.omega_0, f'|omega_0| <= omega_sat = {p.omega_sat:g}', 'Sec. 2.2, 4',
                               'the first command must respect the saturation'))
    return out


def _orientation_rows(p: ControllerParams, bound: float) -> list[TuningError]:
    """Task pose: the same bounds for the three orientation rows (doc/pose.md says why they carry over).

    Eq. (24) is per row (every row of eq. 4 shares omega), so eta_orientation has the position rows'
    bound; (A10) uses ``beta_bound_orientation``; the discrete (A14) is per axis of the diagonal K_s.
    """
    out: list[TuningError] = []
    for i, eta in enumerate(p.eta_orientation):
        if not 0.0 < eta <= bound:
            out.append(TuningError(f'eta_orientation[{i}]', eta,
                                   f'0 < eta <= 2(mu + ||omega_sat||^2)/||omega_sat||^2 = {bound:.4g}',
                                   '24', 'the PJM Lyapunov function could grow'))
    for axis, betas, limit in zip('xyz', p.orientation_betas(), p.beta_bound_orientation):
        for j, b in enumerate(betas):
            if not 0.0 < b <= limit:
                out.append(TuningError(f'beta_r{axis}[{j}]', b, f'0 < beta <= beta_bound_orientation = {limit:g}',
                                       'A10'))
        kmax = max(betas)
        if not p.sample_time * kmax < 2.0:
            out.append(TuningError(f'beta_r{axis}', kmax, f'Ts * max(beta) < 2 with Ts = {p.sample_time:g} s',
                                   'A14 (discrete form)', 'the per-step error map 1 - Ts K_s would not contract'))
    return out
