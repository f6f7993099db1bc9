"""The controller's exact-stamp synchronizer, without DDS."""

from __future__ import annotations

import pytest

from pjm_control.synchronizer import Complete, StampSynchronizer, SynchronizerError


def test_a_set_completes_when_its_last_slot_arrives_in_any_order() -> None:
    sync: StampSynchronizer[str] = StampSynchronizer(slots=3)
    assert sync.put(2, 10, 'c') is None
    assert sync.put(0, 10, 'a') is None
    assert sync.put(0, 20, 'a2') is None  # another stamp does not complete this one
    assert sync.put(1, 10, 'b') == Complete(10, ('a', 'b', 'c'))
    assert list(sync.pending) == [20]


def test_a_repeated_slot_replaces_the_earlier_message() -> None:
    sync: StampSynchronizer[str] = StampSynchronizer(slots=2)
    sync.put(0, 5, 'old')
    sync.put(0, 5, 'new')
    assert sync.put(1, 5, 'x') == Complete(5, ('new', 'x'))


def test_the_oldest_incomplete_stamp_is_evicted_beyond_max_pending() -> None:
    sync: StampSynchronizer[int] = StampSynchronizer(slots=2, max_pending=3)
    for t in (30, 10, 20):
        sync.put(0, t, t)
    sync.put(0, 40, 40)
    assert list(sync.pending) == [20, 30, 40] and sync.evicted == 1
    assert sync.put(1, 10, 0) is None  # 10 was evicted: it starts again, evicting 20
    assert list(sync.pending) == [10, 30, 40] and sync.evicted == 2


def test_drop_through_and_clear_slot() -> None:
    sync: StampSynchronizer[int] = StampSynchronizer(slots=2)
    for t in (1, 2, 3):
        sync.put(0, t, t)
    sync.put(1, 4, 4)
    sync.drop_through(2)
    assert list(sync.pending) == [3, 4]
    sync.clear_slot(0)
    assert list(sync.pending) == [4]


@pytest.mark.parametrize(('slots', 'max_pending'), [(0, 1), (1, 0)])
def test_bad_bounds_are_refused(slots: int, max_pending: int) -> None:
    with pytest.raises(SynchronizerError, match='must be >= 1'):
        StampSynchronizer(slots=slots, max_pending=max_pending)


def test_a_slot_out_of_range_is_refused() -> None:
    with pytest.raises(SynchronizerError, match='slot 2 out of range 0..1'):
        StampSynchronizer(slots=2).put(2, 0, None)


def test_stamps_beyond_the_horizon_of_the_anchor_are_dropped_and_counted() -> None:
    sync: StampSynchronizer[str] = StampSynchronizer(slots=2, horizon_ns=100)
    assert sync.put(1, 10**9, 'before any anchor: taken') is None
    sync.put(0, 1000, 'state')
    assert sync.put(1, 1101, 'future') is None and sync.put(1, 899, 'stale') is None
    assert (sync.future, sync.stale, sync.dropped) == (1, 1, 2)
    assert list(sync.pending) == [1000, 10**9]
    assert sync.put(1, 1000, 'ref') == Complete(1000, ('state', 'ref'))
    assert sync.put(1, 1100, 'within') is None and 1100 in sync.pending


def test_a_flood_never_evicts_the_set_at_the_anchor() -> None:
    sync: StampSynchronizer[int] = StampSynchronizer(slots=2, max_pending=8, horizon_ns=10**9)
    done = []
    for k in range(50):
        t = k * 10_000_000
        sync.put(0, t, k)
        for j in range(1, 30):  # bogus stamps: near, far ahead and far behind
            sync.put(1, t + j * 7_919_000 * (-1) ** j, -1)
        complete = sync.put(1, t, k)
        assert complete is not None, k
        done.append(complete.stamp_ns)
        sync.drop_through(t)
    assert done == [k * 10_000_000 for k in range(50)]
    assert sync.evicted > 0 and len(sync.pending) <= 8


def test_the_stamp_of_a_serialized_message_is_read_without_deserializing() -> None:
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import serialize_message

    from pjm_control.synchronizer import header_stamp_ns

    msg = PointStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 1234, 567_890_123, 'odom'
    assert header_stamp_ns(serialize_message(msg)) == 1234_567_890_123
    big_endian = b'\x00\x00\x00\x00' + (7).to_bytes(4, 'big') + (9).to_bytes(4, 'big')
    assert header_stamp_ns(big_endian) == 7_000_000_009
    with pytest.raises(SynchronizerError, match='at least 12 bytes, not 5'):
        header_stamp_ns(b'\x00\x01\x00\x00\x01')
