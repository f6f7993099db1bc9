"""What an engine does differently with ``pjm_controller.task: pose`` (doc/pose.md), ROS-free.

The controller takes the 7-vector pose (position, quaternion) and the goal pose, and returns 6-row
errors, gains and FREN inputs. On the interface the position rows keep their topics (/pjm/error,
/pjm/gains, /pjm/fren_input, /pjm/reference) and the orientation rows go out on
:data:`~pjm_control.interface.POSE_TOPICS`; /pjm/jacobian and /pjm/true_jacobian carry 6 x n; /tf carries
the goal frame :data:`GOAL_FRAME`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf
from pjm_control.controller import ControlOutput
from pjm_sim.plant import SimState
from pjm_sim.recording import PoseStampedSerializer, Vector3StampedSerializer
from pjm_sim.scenarios import Reference
from pjm_sim.visualization import Transform

__all__ = ['GOAL_FRAME', 'PoseMessages', 'goal_transform', 'pose_inputs', 'position_view']

FloatArray = NDArray[np.float64]
_ZERO3 = np.zeros(3)
GOAL_FRAME = 'pjm_goal'
"""TF frame of the goal pose (task pose), child of the reference's frame, on /tf beside the robot's frames."""


def goal_transform(frame: str, goal: FloatArray) -> Transform:
    """The /tf transform ``frame -> pjm_goal`` of the goal pose (x, y, z, qx, qy, qz, qw)."""
    x, y, z, qx, qy, qz, qw = (float(v) for v in goal)
    return Transform(frame, GOAL_FRAME, (x, y, z), (qx, qy, qz, qw))


def pose_inputs(state: SimState, reference: Reference, t: float, chi_d: FloatArray,
                nu_d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pose controller's measurement (7), reference pose (7) and feed-forward (6) at time ``t``.

    The goal orientation only jumps (or holds), so its angular feed-forward is zero.
    """
    chi = np.concatenate([state.ee_position, state.ee_orientation])
    goal = np.concatenate([chi_d, np.asarray(reference.orientation(t), dtype=np.float64)])
    return chi, goal, np.concatenate([nu_d, _ZERO3])


def position_view(out: ControlOutput) -> ControlOutput:
    """``out`` with the position rows of error, gains and FREN input (what the 3-vector topics carry)."""
    return replace(out, error=out.error[:3], gains=out.gains[:3], fren_input=out.fren_input[:3])


class PoseMessages:
    """The :data:`~pjm_control.interface.POSE_TOPICS` messages of one state, for the recorded ones.

    Args:
        topics: The recorded topics.
        frame: The world frame (of /ee_pose and the controller's vectors).
        ref_frame: The reference's frame.
    """

    def __init__(self, topics: tuple[str, ...], *, frame: str, ref_frame: str) -> None:
        self._topics = topics
        self._frame, self._ref_frame = frame, ref_frame
        self._pose, self._v3 = PoseStampedSerializer(), Vector3StampedSerializer()

    def __call__(self, stamp: int, goal: FloatArray, out: ControlOutput) -> list[tuple[str, bytes]]:
        """(topic, CDR bytes) of the goal pose and the orientation rows of ``out`` (6-row)."""
        wanted = {
            itf.REFERENCE_POSE: lambda: self._pose(stamp, self._ref_frame, goal[:3], goal[3:]),
            itf.ORIENTATION_ERROR: lambda: self._v3(stamp, self._frame, out.error[3:]),
            itf.ORIENTATION_GAINS: lambda: self._v3(stamp, self._frame, out.gains[3:]),
            itf.ORIENTATION_FREN_INPUT: lambda: self._v3(stamp, self._frame, out.fren_input[3:]),
        }
        return [(name, pack()) for name, pack in wanted.items() if name in self._topics]
