"""Exceptions of the plant (:mod:`pjm_sim.plant`)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ['InvalidCommandError', 'InvalidConfigError', 'ModelError', 'SimulatorClosedError', 'SimulatorError']


class SimulatorError(Exception):
    """Base class of every error raised by :mod:`pjm_sim.plant`."""


class InvalidConfigError(SimulatorError, ValueError):
    """A ``pjm_sim`` parameter does not fit the loaded robot (a joint it does not have, a ``q0``
    outside the limits), or the URDF file is not found.

    The values themselves are checked by :class:`pjm_sim.run_config.SimParams`
    (:class:`~pjm_control.errors.ParameterError`); this error is about the robot.

    Attributes:
        field: Name of the offending parameter or joint.
    """

    def __init__(self, field_name: str, message: str) -> None:
        self.field = field_name
        super().__init__(f'{field_name}: {message}')


class InvalidCommandError(SimulatorError, ValueError):
    """A joint velocity command has the wrong length or a non-finite entry.

    Attributes:
        joints: ``(index, name, value)`` of every offending joint (empty for a length error).
    """

    def __init__(self, message: str, joints: Sequence[tuple[int, str, float]] = ()) -> None:
        self.joints = tuple(joints)
        super().__init__(message)


class ModelError(SimulatorError):
    """The URDF cannot be loaded or does not fit the simulator (no movable joint, no ee link)."""


class SimulatorClosedError(SimulatorError, RuntimeError):
    """The simulator was used after :meth:`~pjm_sim.plant.Simulator.close`."""
