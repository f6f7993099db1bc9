"""pjm_control: the PJM/FREN data-driven controller (Morales-Diaz et al., 2023), ROS-free core.

The rclpy node lives in :mod:`pjm_control.nodes` and depends on this core, never the reverse.
"""

from __future__ import annotations

from pjm_control.controller import ControlOutput, PJMController
from pjm_control.controller_params import ControllerParams
from pjm_control.errors import (
    ControlError,
    InvalidInputError,
    ParameterError,
    RankDeficientError,
    TuningError,
)

__all__ = [
    'ControlError',
    'ControlOutput',
    'ControllerParams',
    'InvalidInputError',
    'PJMController',
    'ParameterError',
    'RankDeficientError',
    'TuningError',
]
