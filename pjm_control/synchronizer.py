"""Exact-stamp synchronizer: one set of messages per stamp, the controller's input (ROS-free).

The controller steps once per state stamp t, when every input stamped t is in: /joint_states,
/ee_pose, /pjm/reference and /pjm/reference_velocity (``message_filters``' exact-time policy,
written here so that it can be tested without DDS and bounded as the node needs). Messages are
filed by stamp (integer nanoseconds) into one slot each; :meth:`StampSynchronizer.put` returns the
set once its last slot arrives.

Bounded in count and in time, so that a flood of messages with bogus stamps can neither grow it
nor push out the sets the controller is waiting for. The *anchor* is the stamp last seen on
``anchor_slot`` (/joint_states: the plant's clock). A stamp more than ``horizon_ns`` ahead of or
behind the anchor is dropped on arrival (counted in :attr:`~StampSynchronizer.future` and
:attr:`~StampSynchronizer.stale`); before the first anchor message every stamp is taken. At most
``max_pending`` incomplete stamps are kept: beyond that the one farthest from the anchor is dropped
(:attr:`~StampSynchronizer.evicted`), which is never the set the plant is at.

:func:`header_stamp_ns` reads the stamp of a serialized stamped message without deserializing it,
so that a node can file the raw bytes and deserialize only the sets that complete (a flood of bogus
stamps then costs a few microseconds a message).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ['Complete', 'StampSynchronizer', 'SynchronizerError', 'header_stamp_ns']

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
        horizon_ns: Stamps farther than this from the anchor are dropped (None: no time bound).
        anchor_slot: The slot whose stamps are the anchor.

    Raises:
        SynchronizerError: ``slots``, ``max_pending`` or ``horizon_ns`` below 1, ``anchor_slot``
            out of range.
    """

    def __init__(self, *, slots: int, max_pending: int = 256, horizon_ns: int | None = None,
                 anchor_slot: int = 0) -> None:
        if slots < 1 or max_pending < 1 or (horizon_ns is not None and horizon_ns < 1):
            raise SynchronizerError(f'slots {slots}, max_pending {max_pending} and horizon_ns {horizon_ns} '
                                    f'must be >= 1')
        if not 0 <= anchor_slot < slots:
            raise SynchronizerError(f'anchor_slot {anchor_slot} out of range 0..{slots - 1}')
        self._slots = slots
        self._max_pending = max_pending
        self._horizon = horizon_ns
        self._anchor_slot = anchor_slot
        self._anchor: int | None = None
        self._pending: dict[int, list[T | None]] = {}
        self.evicted = 0
        """Incomplete stamps dropped to keep at most ``max_pending``."""
        self.stale = 0
        """Messages dropped on arrival: stamped more than ``horizon_ns`` behind the anchor."""
        self.future = 0
        """Messages dropped on arrival: stamped more than ``horizon_ns`` ahead of the anchor."""

    @property
    def dropped(self) -> int:
        """Everything dropped so far: :attr:`evicted` + :attr:`stale` + :attr:`future`."""
        return self.evicted + self.stale + self.future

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
        if slot == self._anchor_slot:
            self._anchor = stamp_ns
        elif self._anchor is not None and self._horizon is not None \
                and abs(stamp_ns - self._anchor) > self._horizon:
            if stamp_ns > self._anchor:
                self.future += 1
            else:
                self.stale += 1
            return None
        entry = self._pending.get(stamp_ns)
        if entry is None:
            if len(self._pending) >= self._max_pending:
                anchor = stamp_ns if self._anchor is None else self._anchor
                del self._pending[max(self._pending, key=lambda s: (abs(s - anchor), -s))]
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


def header_stamp_ns(data: bytes) -> int:
    """The ``header.stamp`` [ns] of a CDR-serialized message that starts with a ``std_msgs/Header``.

    The 4-byte encapsulation (its second byte: 1 little endian, 0 big endian) is followed by
    ``stamp.sec`` (int32) and ``stamp.nanosec`` (uint32).

    Raises:
        SynchronizerError: ``data`` is shorter than an encapsulation and a stamp.
    """
    if len(data) < 12:
        raise SynchronizerError(f'a stamped message has at least 12 bytes, not {len(data)}')
    sec, nanosec = struct.unpack_from('<iI' if data[1] else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec
