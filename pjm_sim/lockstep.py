"""When the simulator node steps (ROS-free): the lockstep start, the late-duplicate guard, the end.

In lockstep the plant steps once per command. Until the first command arrives the node re-publishes
the t = 0 state every ``republish_period`` wall seconds (a controller that started late still gets
it). A controller answers every copy; when its first answer was only late, the answers to the copies
arrive after the first step and would leave the loop one command behind, so at k = 1 one
bit-identical copy of the first command is dropped per re-publication. Neither mode steps past
``duration`` (> 0): the steps that keep t <= duration, :func:`max_steps`.

:class:`StepGate` keeps this bookkeeping and answers each command (lockstep) or timer tick (realtime)
with a :class:`Decision`; the node (:mod:`pjm_sim.nodes.sim`) acts on it and logs.
"""

from __future__ import annotations

import enum
import math

import numpy as np

__all__ = ['Decision', 'StepGate', 'max_steps']


def max_steps(duration: float, sample_time: float) -> int | None:
    """Steps that keep t <= ``duration`` s at ``sample_time`` s (None: ``duration`` <= 0, unlimited)."""
    return None if duration <= 0.0 else int(math.floor(duration / sample_time + 1e-9))


class Decision(enum.Enum):
    """What the node does with one command or tick."""

    STEP = 'step'
    """Step the plant (already counted in :attr:`StepGate.k`) and publish the new state."""
    DUPLICATE = 'duplicate'
    """A late answer to a re-published t = 0: drop it (log it)."""
    END = 'end'
    """The duration is reached, first time this run: ignore it and log that the run ended."""
    IGNORE = 'ignore'
    """The duration is reached (already logged): ignore it."""


class StepGate:
    """Step count, t = 0 re-publication and duration end of one run (reset by :meth:`restart`).

    Args:
        duration: Run length, s (<= 0: unlimited).
        sample_time: Ts, s.
        republish_period: Wall seconds between re-publications of t = 0 while no command has come
            (lockstep); None never re-publishes.
    """

    def __init__(self, *, duration: float, sample_time: float, republish_period: float | None) -> None:
        self.max_steps = max_steps(duration, sample_time)
        self._period = republish_period
        self.restart()

    def restart(self) -> None:
        """t = 0: no step, no command, nothing published yet."""
        self.k = 0
        """Plant steps since the last restart."""
        self.republished = 0
        """Re-publications of t = 0 whose late answer has not come."""
        self._first: np.ndarray | None = None
        self._last_publish = -math.inf
        self._end_told = False

    @property
    def done(self) -> bool:
        """The duration is reached: no more steps this run."""
        return self.max_steps is not None and self.k >= self.max_steps

    def command(self, omega: np.ndarray) -> Decision:
        """The decision on one lockstep command ``omega`` (the checked velocities)."""
        if self._first is None:
            self._first = omega
        elif self.k == 1 and self.republished > 0 and np.array_equal(omega, self._first):
            self.republished -= 1
            return Decision.DUPLICATE
        return self.tick()

    def tick(self) -> Decision:
        """The decision on one step request (a realtime timer tick, or an admitted lockstep command)."""
        if not self.done:
            self.k += 1
            return Decision.STEP
        if self._end_told:
            return Decision.IGNORE
        self._end_told = True
        return Decision.END

    def published(self, *, now: float) -> None:
        """The node published the current state at wall time ``now``, s."""
        self._last_publish = now

    def republish_due(self, *, now: float) -> bool:
        """Lockstep, before the first command: t = 0 is due again at wall time ``now``, s (counted)."""
        if self._first is not None or self._period is None or now - self._last_publish < self._period:
            return False
        self.republished += 1
        return True
