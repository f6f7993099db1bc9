"""The task-pose /tf order (pjm_sim.goal_frames): by stamp, the robot's before the goal frame's, whatever
order the two streams arrive in; bounded waiting; a reader keeps the order (bag times never decrease)."""

from __future__ import annotations

import pytest

from pjm_sim.goal_frames import TfMerge, tf_stamp_and_kind
from pjm_sim.recording import TfSerializer
from pjm_sim.visualization import GOAL_FRAME, Transform, goal_transform

MS = 1_000_000


def _merge(**kwargs: int) -> tuple[TfMerge, list[tuple[int, bytes]]]:
    out: list[tuple[int, bytes]] = []
    return TfMerge(lambda t, d: out.append((t, d)), **{'max_wait_ns': 500 * MS, **kwargs}), out


def _robot(k: int) -> bytes:
    return f'robot {k}'.encode()


def _goal(k: int) -> bytes:
    return f'goal {k}'.encode()


def _core_order(n: int) -> list[bytes]:
    return [m for k in range(n) for m in (_robot(k), _goal(k))]


@pytest.mark.parametrize('lag', [-3, -1, 0, 1, 3])
def test_the_order_is_the_core_engines_whatever_stream_runs_ahead(lag: int) -> None:
    """Goals ``lag`` states behind the robots (negative: ahead), each stream in its own order."""
    merge, out = _merge()
    n = 8
    events = sorted([(k, 0, 'r') for k in range(n)] + [(k + lag, 1, 'g') for k in range(n)])
    for i, (_, _, kind) in enumerate(events):
        k = sum(1 for e in events[:i] if e[2] == kind)
        (merge.robot if kind == 'r' else merge.goal)(k * 10 * MS, i * MS, (_robot if kind == 'r' else _goal)(k))
    merge.flush()
    assert [d for _, d in out] == _core_order(n)
    times = [t for t, _ in out]
    assert times == sorted(times)  # a reader, which sorts by bag time, keeps the order


def test_a_late_robot_description_holds_the_goal_frames_until_the_robot_frames_come() -> None:
    """The flaky test's cause: the robot's /tf of the first states is derived late, at their old bag times."""
    merge, out = _merge()
    for k in range(5):
        merge.goal(k * 10 * MS, k * 10 * MS, _goal(k))
    assert out == [] and merge.held == 5
    for k in range(5):  # the held joint states, derived with the bag time they came at
        merge.robot(k * 10 * MS, k * 10 * MS, _robot(k))
    assert [d for _, d in out] == _core_order(5) and merge.held == 0
    assert [t for t, _ in out] == sorted(t for t, _ in out)


def test_repeated_states_pair_up() -> None:
    """A re-published state (the same stamp again) gives its robot frame and goal frame again, paired."""
    merge, out = _merge()
    for k, count in ((0, 0), (1, 0), (1, 1)):
        merge.robot(k * 10 * MS, k * 10 * MS + count, _robot(k))
        merge.goal(k * 10 * MS, k * 10 * MS + count, _goal(k))
    assert [d for _, d in out] == [_robot(0), _goal(0), _robot(1), _goal(1), _robot(1), _goal(1)]


def test_a_message_waits_at_most_max_wait_or_max_held() -> None:
    merge, out = _merge(max_wait_ns=50 * MS)
    merge.goal(0, 0, _goal(0))
    merge.robot(0, 0, _robot(0))
    merge.robot(10 * MS, 10 * MS, _robot(1))  # its goal pose never comes (the reference stopped)
    assert len(out) == 2 and merge.held == 1
    merge.release_stale(40 * MS)
    assert merge.held == 1
    merge.release_stale(61 * MS)
    assert merge.held == 0 and out[-1] == (10 * MS, _robot(1))
    merge, out = _merge(max_held=3)
    for k in range(5):
        merge.goal(k * 10 * MS, 0, _goal(k))  # no robot frame ever comes
    assert [d for _, d in out] == [_goal(0), _goal(1)] and merge.held == 3
    merge.flush()
    assert [d for _, d in out] == [_goal(k) for k in range(5)]


def test_a_tf_message_says_its_stamp_and_whether_it_is_the_goal_frame_alone() -> None:
    tf = TfSerializer()
    goal = goal_transform('odom', (0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0))
    assert goal.child == GOAL_FRAME
    assert tf_stamp_and_kind(bytes(tf(1_500_000_000, [goal]))) == (1_500_000_000, True)
    link = Transform(parent='odom', child='base_link', translation=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0, 1.0))
    assert tf_stamp_and_kind(bytes(tf(20 * MS, [link, goal]))) == (20 * MS, False)
    assert tf_stamp_and_kind(bytes(tf(0, []))) == (-1, False)
