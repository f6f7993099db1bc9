"""Exact-stamp synchronizer: one set of messages per stamp, the controller's input (ROS-free).

The controller steps once per state stamp t, when every input stamped t is in: /joint_states,
/ee_pose, /pjm/reference and /pjm/reference_velocity (``message_filters``' exact-time policy,
written here so that it can be tested without DDS and bounded as the node needs). Messages are
filed by stamp (integer nanoseconds) into one slot each; :meth:`StampSynchronizer.put` returns the
set once its last slot arrives. At most ``max_pending`` incomplete stamps are kept: a new stamp
beyond that drops the oldest (counted in :attr:`StampSynchronizer.evicted`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ['Complete', 'StampSynchronizer', 'SynchronizerError']

T = TypeVar('T')


class SynchronizerError(ValueError):
    """A slot or a bound out of range."""


@dataclass(frozen=True)
class Complete(Generic[T]):
    """One complete set: the stamp and one message per slot, in slot order."""

    stamp_ns: int
    messages: tuple[T, ...]


class StampSynchronizer(Generic[T]):
    """Files messages by stamp and hands out complete sets.

    Args:
        slots: Number of inputs (messages per set).
        max_pending: Incomplete stamps kept at most.

    Raises:
        SynchronizerError: ``slots`` or ``max_pending`` below 1.
    """

    def __init__(self, *, slots: int, max_pending: int = 256) -> None:
        if slots < 1 or max_pending < 1:
            raise SynchronizerError(f'slots {slots} and max_pending {max_pending} must be >= 1')
        self._slots = slots
        self._max_pending = max_pending
        self._pending: dict[int, list[T | None]] = {}
        self.evicted = 0
        """Incomplete stamps dropped to keep at most ``max_pending``."""

    @property
    def max_pending(self) -> int:
        """Incomplete stamps kept at most."""
        return self._max_pending

    @property
    def pending(self) -> Sequence[int]:
        """The stamps waiting for a slot, oldest first."""
        return sorted(self._pending)

    def put(self, slot: int, stamp_ns: int, msg: T) -> Complete[T] | None:
        """File ``msg`` under its stamp; the complete set if it was the last one missing.

        A second message for a filled slot replaces the first.

        Raises:
            SynchronizerError: ``slot`` out of range.
        """
        if not 0 <= slot < self._slots:
            raise SynchronizerError(f'slot {slot} out of range 0..{self._slots - 1}')
        entry = self._pending.get(stamp_ns)
        if entry is None:
            if len(self._pending) >= self._max_pending:
                del self._pending[min(self._pending)]
                self.evicted += 1
            entry = self._pending[stamp_ns] = [None] * self._slots
        entry[slot] = msg
        if any(m is None for m in entry):
            return None
        del self._pending[stamp_ns]
        return Complete(stamp_ns, tuple(m for m in entry if m is not None))

    def drop_through(self, stamp_ns: int) -> None:
        """Forget every incomplete stamp at or before ``stamp_ns`` (a newer set has completed)."""
        for old in [s for s in self._pending if s <= stamp_ns]:
            del self._pending[old]

    def clear_slot(self, slot: int) -> None:
        """Forget every incomplete stamp that already holds ``slot`` (its source restarted)."""
        self._pending = {s: e for s, e in self._pending.items() if e[slot] is None}
