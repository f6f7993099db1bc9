"""The goal frame's place among a recording's /tf messages (task pose, doc/pose.md), by stamp.

With task pose /tf carries two messages per state: the robot's (from /joint_states, or the simulator's
live /tf) and the goal frame's (:data:`~pjm_sim.visualization.GOAL_FRAME`, from /pjm/reference_pose).
They come from different publishers, so the recorder receives them in no fixed order: the simulator's
/robot_description, for one, may reach the recorder after the first states, which then wait for it while
their goal poses do not (the flaky test of issue 24). :class:`TfMerge` writes them in the order the core
engine records them whatever the arrival order: by stamp, the robot's before the goal frame's.

Both streams arrive in stamp order (each has one publisher). A robot message of stamp s waits until a
goal pose of stamp >= s has arrived (so every goal frame stamped before s is written), a goal frame of
stamp s until a robot message of stamp >= s has been written. Nothing waits longer than ``max_wait_ns`` of
bag time or beyond ``max_held`` messages (a graph without a reference node, a reference that stopped: the
bag keeps the recorder's bound on what a kill loses), and :meth:`TfMerge.flush` writes the rest at close.
Each message keeps its bag time, raised where needed to that of the /tf message written before it, so
that a reader (which sorts by bag time, keeping the write order at equal times) keeps this order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import NamedTuple

from pjm_control import interface as itf
from pjm_sim.recording import deserialize
from pjm_sim.visualization import GOAL_FRAME

__all__ = ['TfMerge', 'tf_stamp_and_kind']

_ROBOT, _GOAL = 0, 1


class _Held(NamedTuple):
    stamp: int
    time: int
    data: bytes


def tf_stamp_and_kind(data: bytes) -> tuple[int, bool]:
    """The stamp (ns) of a /tf message's first transform (-1 when it has none) and whether it carries the
    goal frame alone (the reference node's live goal frame)."""
    transforms = deserialize(data, itf.topic(itf.TF).msgtype).transforms
    if not transforms:
        return -1, False
    stamp = transforms[0].header.stamp
    return (itf.time_to_ns(stamp.sec, stamp.nanosec),
            all(t.child_frame_id == GOAL_FRAME for t in transforms))


class TfMerge:
    """The /tf messages of task pose in stamp order, the robot's before the goal frame's.

    Args:
        write: Called with (bag time in ns, CDR bytes) of each /tf message, in bag order.
        max_wait_ns: Bag time after which a held message is written whatever still misses.
        max_held: Messages held at most (the oldest is written beyond).
    """

    def __init__(self, write: Callable[[int, bytes], None], *, max_wait_ns: int, max_held: int = 1000) -> None:
        self._write = write
        self._max_wait_ns = max_wait_ns
        self._max_held = max_held
        self._held: tuple[deque[_Held], deque[_Held]] = (deque(), deque())
        self._last_robot = self._last_goal_arrived = -1  # stamps
        self._last_time = -(2**63)  # bag time of the last /tf written

    @property
    def held(self) -> int:
        """Messages waiting."""
        return len(self._held[_ROBOT]) + len(self._held[_GOAL])

    def robot(self, stamp: int, time: int, data: bytes) -> None:
        """The robot's /tf message of state ``stamp``, received at bag time ``time``."""
        self._held[_ROBOT].append(_Held(stamp, time, bytes(data)))
        self._drain(time)

    def goal(self, stamp: int, time: int, data: bytes) -> None:
        """The goal frame's /tf message of the goal pose ``stamp``, received at bag time ``time``."""
        self._last_goal_arrived = max(self._last_goal_arrived, stamp)
        self._held[_GOAL].append(_Held(stamp, time, bytes(data)))
        self._drain(time)

    def release_stale(self, now: int) -> None:
        """Write what has waited longer than ``max_wait_ns`` at bag time ``now`` (the recorder's flush timer)."""
        self._drain(now)

    def flush(self) -> None:
        """Write everything held, in order (the bag closes)."""
        while self.held:
            self._emit(self._next())

    def _drain(self, now: int) -> None:
        while self.held:
            kind = self._ready()
            if kind is None:
                kind = self._forced(now)
                if kind is None:
                    return
            self._emit(kind)

    def _next(self) -> int:
        """The queue whose head comes first: the lower stamp, the robot's at equal stamps."""
        robots, goals = self._held
        if not goals:
            return _ROBOT
        if not robots:
            return _GOAL
        return _ROBOT if robots[0].stamp <= goals[0].stamp else _GOAL

    def _ready(self) -> int | None:
        """The head that may be written now, or None while it waits for the other stream."""
        kind = self._next()
        head = self._held[kind][0]
        if kind == _ROBOT:
            waits = not self._held[_GOAL] and self._last_goal_arrived < head.stamp
        else:
            waits = not self._held[_ROBOT] and self._last_robot < head.stamp
        return None if waits else kind

    def _forced(self, now: int) -> int | None:
        """The next head if the oldest held message has waited too long or too many are held."""
        oldest = min(q[0].time for q in self._held if q)
        if self.held > self._max_held or now - oldest > self._max_wait_ns:
            return self._next()
        return None

    def _emit(self, kind: int) -> None:
        held = self._held[kind].popleft()
        if kind == _ROBOT:
            self._last_robot = max(self._last_robot, held.stamp)
        self._last_time = max(self._last_time, held.time)
        self._write(self._last_time, held.data)
