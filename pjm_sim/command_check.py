"""What the simulator does with one velocity command (ROS-free): apply it, clip it or refuse it.

A command carries one value per commanded joint, in ``command_joints`` order. The wrong length or a
NaN/inf is refused: zero velocity is applied instead (in lockstep the plant still steps). Values
beyond a joint's velocity limit are kept here and clipped by the plant; the verdict says which. In
realtime the last command is held for ``command_timeout`` s, then zero velocity applies
(:class:`CommandHold`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ['CommandHold', 'CommandVerdict', 'check_command']


@dataclass(frozen=True)
class CommandVerdict:
    """The velocities to apply and what to log about them.

    Attributes:
        omega: Joint velocities to apply, rad/s or m/s (zero when refused).
        error: Why the command was refused (None: accepted).
        warning: Which entries the plant clips (None: none).
    """

    omega: np.ndarray
    error: str | None = None
    warning: str | None = None


def check_command(data: object, *, limits: np.ndarray, names: Sequence[str]) -> CommandVerdict:
    """The verdict on one command against the commanded joints' velocity ``limits``."""
    omega = np.asarray(data, dtype=np.float64)
    zero = np.zeros(len(names))
    if omega.shape != zero.shape:
        return CommandVerdict(zero, f'command has {omega.size} values, expected {zero.size} (command_joints '
                                    f'{list(names)}): applying zero velocity')
    if not np.isfinite(omega).all():
        return CommandVerdict(zero, f'command {omega.tolist()} is not finite: applying zero velocity')
    over = np.flatnonzero(np.abs(omega) > limits)
    if not over.size:
        return CommandVerdict(omega)
    return CommandVerdict(omega, warning='command beyond the velocity limit, clipped: ' + ', '.join(
        f'{names[i]} {omega[i]:.6g} -> +-{limits[i]:g}' for i in over[:3])
        + (f' (+{over.size - 3} more)' if over.size > 3 else ''))


class CommandHold:
    """Realtime: the velocities to apply at each tick, the last command while it is fresh, else zero.

    Args:
        timeout: ``command_timeout``, s: a command older than this is stale.
        zero: The zero velocity vector (one entry per commanded joint).
    """

    def __init__(self, *, timeout: float, zero: np.ndarray) -> None:
        self._timeout, self._zero = timeout, zero
        self.restart()

    def restart(self) -> None:
        """No command yet (stale)."""
        self._omega, self._time, self._stale = self._zero, -math.inf, True

    def put(self, omega: np.ndarray, *, now: float) -> None:
        """A command ``omega`` arrived at wall time ``now``, s."""
        self._omega, self._time = omega, now

    def current(self, *, now: float) -> tuple[np.ndarray, bool | None]:
        """The velocities to apply at wall time ``now``, s, and whether they just turned fresh (True) or
        stale (False; None: no change)."""
        fresh = now - self._time <= self._timeout
        change = None
        if fresh == self._stale:
            self._stale, change = not fresh, fresh
        return (self._omega if fresh else self._zero), change
