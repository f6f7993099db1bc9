"""What an engine does differently with ``pjm_controller.task: pose`` (doc/pose.md), ROS-free.

The controller takes the 7-vector pose (position, quaternion) and the goal pose, and returns 6-row
errors, gains and FREN inputs. On the interface the position rows keep their topics (/pjm/error,
/pjm/gains, /pjm/fren_input, /pjm/reference) and the orientation rows go out on
:data:`~pjm_control.interface.POSE_TOPICS`; /pjm/jacobian and /pjm/true_jacobian carry 6 x n; /tf carries
the goal frame :data:`GOAL_FRAME`. The core engine's rows carry them
(:class:`~pjm_sim.engines.steps.StepLayout`, :mod:`pjm_sim.engines.step_messages`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pjm_sim.plant import SimState
from pjm_sim.scenarios import Reference
from pjm_sim.visualization import GOAL_FRAME, goal_transform

__all__ = ['GOAL_FRAME', 'goal_transform', 'pose_inputs']

FloatArray = NDArray[np.float64]
_ZERO3 = np.zeros(3)


def pose_inputs(state: SimState, reference: Reference, t: float, chi_d: FloatArray,
                nu_d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pose controller's measurement (7), reference pose (7) and feed-forward (6) at time ``t``.

    The goal orientation only jumps (or holds), so its angular feed-forward is zero.
    """
    chi = np.concatenate([state.ee_position, state.ee_orientation])
    goal = np.concatenate([chi_d, np.asarray(reference.orientation(t), dtype=np.float64)])
    return chi, goal, np.concatenate([nu_d, _ZERO3])
