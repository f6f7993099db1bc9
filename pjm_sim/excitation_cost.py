"""What exciting costs the task: the deviation of the end effector from the run's unexcited twin.

``rms_error_while_exciting_m`` is chi - chi_d while exciting: in identify (which holds chi(0)) that
is the excitation's doing, but in regulation or the circle it is mostly the approach to the goal.
The cost here is measured against the same run with ``excitation: none`` instead, which the core
engine runs beside it when ``pjm_recorder.unexcited_twin`` is set (:mod:`pjm_sim.engines.twin`)
and records on /pjm/unexcited_ee_pose, so that it is computed from the bag alone:

    delta(k) = chi(k) - chi_twin(k),  chi the true pose (/pjm/true_ee_pose where recorded, else /ee_pose)

over the exciting steps (the first to the last step with a non-zero /pjm/excitation): its RMS and
peak per axis (m), and the number of steps. Null when the bag has no twin or no excitation acted.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf

if TYPE_CHECKING:
    from pjm_sim.run_data import RunData

__all__ = ['COST_KEY', 'deviation_from_twin', 'excitation_cost_metrics']

FloatArray = NDArray[np.float64]
COST_KEY = 'excitation_deviation'
"""The report.json key of :func:`excitation_cost_metrics`."""


def deviation_from_twin(t: FloatArray, chi: FloatArray, twin: FloatArray, active: NDArray[np.bool_]) -> dict[str, Any]:
    """RMS and peak per axis of ``chi - twin`` over the steps from the first to the last ``active`` one.

    Args:
        t: Step times, s, shape (K,).
        chi: End-effector positions of the excited run, (K, 3), m.
        twin: Those of its unexcited twin at the same steps, (K, 3), m.
        active: Steps at which the excitation acted, (K,).

    Returns:
        ``{'window_s': [t_first, t_last], 'steps': n, 'rms_m': {x, y, z}, 'peak_m': {x, y, z}}``, or
        an empty dict when no step is active.
    """
    on = np.flatnonzero(active)
    if on.size == 0:
        return {}
    lo, hi = int(on[0]), int(on[-1])
    delta = (chi - twin)[lo:hi + 1]
    rms = np.sqrt(np.mean(delta ** 2, axis=0))
    peak = np.abs(delta).max(axis=0)
    return {'window_s': [float(t[lo]), float(t[hi])], 'steps': int(hi - lo + 1),
            'rms_m': dict(zip('xyz', (float(v) for v in rms))), 'peak_m': dict(zip('xyz', (float(v) for v in peak)))}


def excitation_cost_metrics(data: RunData) -> dict[str, Any]:
    """``{COST_KEY: ...}``: :func:`deviation_from_twin` of the run and its source, or None when the bag
    has no twin (/pjm/unexcited_ee_pose), no /pjm/excitation, no exciting step, or not every step."""
    if data.unexcited_ee is None or data.excitation is None or not data.coverage.whole:
        return {COST_KEY: None}
    chi, source = (data.true_ee, itf.TRUE_EE_POSE) if data.true_ee is not None else (data.ee, itf.EE_POSE)
    cost = deviation_from_twin(data.t, chi, data.unexcited_ee, np.any(data.excitation != 0.0, axis=1))
    if not cost:
        return {COST_KEY: None}
    return {COST_KEY: {'against': itf.UNEXCITED_EE_POSE, 'pose': source, **cost}}
