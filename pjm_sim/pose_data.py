"""The orientation side of a task-pose run, read from its bag (:class:`PoseSeries`, :func:`attach_pose`).

A run with ``pjm_controller.task: pose`` records /pjm/jacobian and /pjm/true_jacobian as 6 x n and the
:data:`~pjm_control.interface.POSE_TOPICS`. :func:`attach_pose` keeps the position analysis as it is
(``RunData.J_hat`` and ``J_true`` become their position rows, 3 x n) and puts the 6-row matrices and
the orientation series in ``RunData.pose``; :mod:`pjm_sim.pose_metrics` computes the report's
orientation metrics from them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf
from pjm_sim.recording import BagContents

if TYPE_CHECKING:
    from pjm_sim.run_data import RunData

__all__ = ['PoseSeries', 'attach_pose']

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PoseSeries:
    """A task-pose run's orientation data, one row per controller step (the steps of ``RunData.t``).

    Attributes:
        orientation: (K, 4) measured end-effector quaternion (x, y, z, w), /ee_pose.
        goal: (K, 4) goal quaternion, /pjm/reference_pose, or None if not recorded.
        error: (K, 3) the controller's orientation error Log(R R_goal^T), /pjm/orientation_error, or None.
        gains: (K, 3) K_srx, K_sry, K_srz, /pjm/orientation_gains, or None.
        J_hat: (K, 6, n) the 6-row estimate, or None. J_true: (K, 6, n) the plant's, or None.
    """

    orientation: FloatArray
    goal: FloatArray | None
    error: FloatArray | None
    gains: FloatArray | None
    J_hat: FloatArray | None
    J_true: FloatArray | None


def _at(contents: BagContents, name: str, field: str, stamps: list[int]) -> FloatArray | None:
    """The ``field`` array of topic ``name`` at every stamp, or None when the bag lacks a step."""
    if name not in contents or len(contents[name]) == 0:
        return None
    series = contents[name]
    keyed = dict(zip(series.stamps_ns.tolist(), series[field]))
    if not all(s in keyed for s in stamps):
        return None
    return np.array([keyed[s] for s in stamps], dtype=np.float64)


def attach_pose(data: RunData, contents: BagContents, stamps: list[int]) -> RunData:
    """``data`` with :class:`PoseSeries` when the run is a task-pose run (6-row /pjm/jacobian or the
    parameters' task), else ``data`` itself, unchanged."""
    six = data.J_hat is not None and data.J_hat.ndim == 3 and data.J_hat.shape[1] == 6
    if not six and not (data.has_params and data.config.controller.task == 'pose'):
        return data
    orientation = _at(contents, itf.EE_POSE, 'xyzw', stamps)
    if orientation is None:
        return data
    J_true = data.J_true if data.J_true is not None and data.J_true.shape[1] == 6 else None
    pose = PoseSeries(orientation=orientation, goal=_at(contents, itf.REFERENCE_POSE, 'xyzw', stamps),
                      error=_at(contents, itf.ORIENTATION_ERROR, 'xyz', stamps),
                      gains=_at(contents, itf.ORIENTATION_GAINS, 'xyz', stamps),
                      J_hat=data.J_hat if six else None, J_true=J_true)
    return dataclasses.replace(data, pose=pose,
                               J_hat=data.J_hat[:, :3, :] if six and data.J_hat is not None else data.J_hat,
                               J_true=J_true[:, :3, :] if J_true is not None else data.J_true)
