"""Tests for :mod:`pjm_sim.recording` (rosbag2 writing/reading with rosbags).

The module under test is ROS-free; these tests import rclpy and the message
packages on purpose, to check that the bytes the core engine writes are the
bytes an rclpy node would produce.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseStamped,
    Quaternion,
    Vector3,
    Vector3Stamped,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.context import Context
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosbags.serde import SerdeError
from rosbags.typesys import Stores
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout

from pjm_sim.recording import (
    DEFAULT_OFFERED_QOS,
    INTERFACE_TOPICS,
    STORAGE_MCAP,
    STORAGE_SQLITE3,
    TYPESTORE_ID,
    BagExistsError,
    BagNotFoundError,
    BagWriter,
    MessageFactory,
    RecordingError,
    array_layout,
    default_typestore,
    read_bag,
    series_array,
)

STORAGES = (STORAGE_MCAP, STORAGE_SQLITE3)
JOINTS = ('arm_joint_1', 'arm_joint_2', 'arm_joint_3', 'arm_joint_4', 'arm_joint_5')
N_JOINTS = 8  # 3 base DOF + 5 arm joints for the Jacobians/commands
T0 = 1_000_000_000  # 1 s of sim time
DT = 20_000_000  # 50 Hz


# --------------------------------------------------------------------------
# Fixtures and helpers
# --------------------------------------------------------------------------


@pytest.fixture(scope='module')
def factory() -> MessageFactory:
    """One factory (and typestore) for the module: compiled serializers are cached."""
    return MessageFactory()


def _files(path: Path) -> dict[str, tuple[int, int]]:
    """Snapshot of a directory: relative path -> (size, mtime_ns)."""
    return {
        str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(path.rglob('*'))
    }


def _build_all(
    factory: MessageFactory, k: int, stamp: int
) -> dict[str, tuple[object, dict[str, np.ndarray]]]:
    """One message for every interface topic, plus the arrays it should read back as."""
    rng = np.random.default_rng(k)
    pos = rng.normal(size=len(JOINTS))
    vel = rng.normal(size=len(JOINTS))
    eff = rng.normal(size=len(JOINTS))
    ee = rng.normal(size=3)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    jac_true = rng.normal(size=(3, N_JOINTS))
    jac_est = rng.normal(size=(3, N_JOINTS))
    cmd = rng.normal(size=N_JOINTS)
    vecs = {name: rng.normal(size=3) for name in ('error', 'gains', 'fren', 'ref', 'refvel')}
    return {
        '/clock': (factory.clock(stamp), {'clock': np.array(stamp)}),
        '/joint_states': (
            factory.joint_state(stamp, JOINTS, pos, vel, eff),
            {'position': pos, 'velocity': vel, 'effort': eff},
        ),
        '/ee_pose': (
            factory.pose_stamped(stamp, 'odom', ee, quat),
            {'pose.position': ee, 'pose.orientation': quat},
        ),
        '/pjm/true_jacobian': (factory.matrix_msg(jac_true), {'data': jac_true}),
        '/velocity_controller/commands': (factory.vector_msg(cmd), {'data': cmd}),
        '/pjm/jacobian': (factory.matrix_msg(jac_est), {'data': jac_est}),
        '/pjm/error': (
            factory.vector3_stamped(stamp, 'odom', vecs['error']),
            {'vector': vecs['error']},
        ),
        '/pjm/gains': (
            factory.vector3_stamped(stamp, '', vecs['gains']),
            {'vector': vecs['gains']},
        ),
        '/pjm/fren_input': (
            factory.vector3_stamped(stamp, 'base_link', vecs['fren']),
            {'vector': vecs['fren']},
        ),
        '/pjm/reference': (
            factory.point_stamped(stamp, 'odom', vecs['ref']),
            {'point': vecs['ref']},
        ),
        '/pjm/reference_velocity': (
            factory.vector3_stamped(stamp, 'odom', vecs['refvel']),
            {'vector': vecs['refvel']},
        ),
    }


def _padding_mask(factory: MessageFactory, msg: Any) -> np.ndarray:
    """Mask of the CDR body bytes that rosbags' serializer leaves untouched (padding).

    Serializing into a zero-filled and a 0xFF-filled buffer: bytes that differ
    were never written, i.e. they are alignment padding.
    """
    store = factory.typestore
    msgdef = store.get_msgdef(msg.__msgtype__)
    size = msgdef.getsize_cdr(0, msg, store)
    zeros, ones = bytearray(size), bytearray(b'\xff' * size)
    msgdef.serialize_cdr_le(memoryview(zeros), 0, msg, store)
    msgdef.serialize_cdr_le(memoryview(ones), 0, msg, store)
    return np.frombuffer(bytes(zeros), np.uint8) != np.frombuffer(bytes(ones), np.uint8)


def _assert_same_cdr(factory: MessageFactory, msg: Any, ours: bytes, theirs: bytes) -> None:
    """Our CDR equals rclpy's in every value byte.

    Fast-DDS leaves alignment padding uninitialized, and ``rmw_serialize``
    sizes its buffer by Fast-DDS' estimated size, which can exceed the real
    size by a few bytes (8 seen for empty arrays); rosbags writes zero padding
    and no tail.
    """
    assert ours[:4] == theirs[:4] == b'\x00\x01\x00\x00'  # CDR little-endian header
    pad = _padding_mask(factory, msg)
    body, other = np.frombuffer(ours[4:], np.uint8), np.frombuffer(theirs[4:], np.uint8)
    assert body.shape == pad.shape
    assert 0 <= other.shape[0] - body.shape[0] <= 16
    other = other[: body.shape[0]]
    mismatch = np.flatnonzero((body != other) & ~pad)
    assert mismatch.size == 0, f'value bytes differ at body offsets {mismatch.tolist()}'
    assert not body[pad].any(), 'rosbags padding must be zero (deterministic bags)'
    if not pad.any() and len(theirs) == len(ours):
        assert ours == theirs


def _write_all(
    path: Path, factory: MessageFactory, *, storage: str, n: int = 4, **kwargs: Any
) -> dict[str, list[tuple[int, dict[str, np.ndarray]]]]:
    """Write ``n`` messages to every interface topic; return what was written."""
    written: dict[str, list[tuple[int, dict[str, np.ndarray]]]] = {t: [] for t in INTERFACE_TOPICS}
    with BagWriter(path, storage=storage, **kwargs) as bag:
        for k in range(n):
            stamp = T0 + k * DT
            for topic, (msg, expected) in _build_all(factory, k, stamp).items():
                bag.write(topic, stamp + 1000, msg)  # receive time 1 us after the stamp
                written[topic].append((stamp, expected))
        assert bag.message_count == dict.fromkeys(INTERFACE_TOPICS, n)
    return written


# --------------------------------------------------------------------------
# Constants and module hygiene
# --------------------------------------------------------------------------


def test_interface_topics_table() -> None:
    assert INTERFACE_TOPICS == {
        '/clock': 'rosgraph_msgs/msg/Clock',
        '/joint_states': 'sensor_msgs/msg/JointState',
        '/ee_pose': 'geometry_msgs/msg/PoseStamped',
        '/pjm/true_jacobian': 'std_msgs/msg/Float64MultiArray',
        '/velocity_controller/commands': 'std_msgs/msg/Float64MultiArray',
        '/pjm/jacobian': 'std_msgs/msg/Float64MultiArray',
        '/pjm/error': 'geometry_msgs/msg/Vector3Stamped',
        '/pjm/gains': 'geometry_msgs/msg/Vector3Stamped',
        '/pjm/fren_input': 'geometry_msgs/msg/Vector3Stamped',
        '/pjm/reference': 'geometry_msgs/msg/PointStamped',
        '/pjm/reference_velocity': 'geometry_msgs/msg/Vector3Stamped',
    }
    assert TYPESTORE_ID is Stores.ROS2_JAZZY


def test_module_is_ros_free() -> None:
    code = (
        'import sys, pjm_sim.recording\n'
        'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
        '{"rclpy", "rosidl_runtime_py", "std_msgs", "sensor_msgs", "geometry_msgs", '
        '"rosgraph_msgs", "builtin_interfaces", "rosbag2_py"})\n'
        'assert not bad, bad\n'
    )
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_array_layout() -> None:
    assert array_layout(8) == (('joints', 8, 8),)
    assert array_layout((3, 8)) == (('rows', 3, 24), ('cols', 8, 8))
    with pytest.raises(RecordingError):
        array_layout((2, 3, 4))


# --------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------


@pytest.mark.parametrize('storage', STORAGES)
def test_round_trip_every_interface_topic(
    tmp_path: Path, factory: MessageFactory, storage: str
) -> None:
    path = tmp_path / 'bag'
    written = _write_all(path, factory, storage=storage, custom_metadata={'run': 'r1'})

    contents = read_bag(path)
    assert contents.storage == storage
    assert contents.version == 9
    assert contents.custom_metadata == {'run': 'r1'}
    assert set(contents.topics) == set(INTERFACE_TOPICS)
    assert contents.message_count == 4 * len(INTERFACE_TOPICS)
    assert contents.start_ns == T0 + 1000
    assert contents.duration_ns == 3 * DT

    for topic, entries in written.items():
        series = contents[topic]
        assert series.msgtype == INTERFACE_TOPICS[topic]
        stamps = np.array([s for s, _ in entries], dtype=np.int64)
        np.testing.assert_array_equal(series.stamps_ns, stamps + 1000)
        assert series.stamps_ns.dtype == np.int64
        if topic.startswith(('/pjm/true_jacobian', '/pjm/jacobian', '/velocity_controller')):
            np.testing.assert_array_equal(series.header_stamps_ns, stamps + 1000)
        else:  # header stamp (or Clock value) = the build stamp
            np.testing.assert_array_equal(series.header_stamps_ns, stamps)
        for fld in entries[0][1]:
            expected = np.stack([e[fld] for _, e in entries])
            got = series_array(series, fld)
            assert got.shape == expected.shape, (topic, fld)
            np.testing.assert_array_equal(got, expected)

    js = contents['/joint_states']
    assert [m.name for m in js.messages] == [list(JOINTS)] * 4
    assert js.messages[0].header.frame_id == ''
    assert contents['/ee_pose'].messages[0].header.frame_id == 'odom'
    assert series_array(contents['/pjm/jacobian'], 'data').shape == (4, 3, N_JOINTS)
    assert series_array(contents['/velocity_controller/commands'], 'data').shape == (4, N_JOINTS)
    np.testing.assert_array_equal(
        series_array(contents['/clock'], 'clock'), contents['/clock'].header_stamps_ns
    )
    layout = contents['/pjm/jacobian'].messages[0].layout
    assert [(d.label, d.size, d.stride) for d in layout.dim] == [
        ('rows', 3, 3 * N_JOINTS),
        ('cols', N_JOINTS, N_JOINTS),
    ]
    assert layout.data_offset == 0


@pytest.mark.parametrize('storage', STORAGES)
def test_bag_carries_definitions_hashes_and_qos(
    tmp_path: Path, factory: MessageFactory, storage: str
) -> None:
    """What ``ros2 bag info/play`` need: msgdefs, RIHS01 hashes, QoS, complete metadata."""
    path = tmp_path / 'bag'
    _write_all(path, factory, storage=storage, n=1)
    store = factory.typestore
    with Reader(path) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == set(INTERFACE_TOPICS)
        for topic, conn in conns.items():
            assert conn.msgtype == INTERFACE_TOPICS[topic]
            assert conn.digest == store.hash_rihs01(conn.msgtype)
            assert conn.digest.startswith('RIHS01_')
            assert conn.msgdef.data == store.generate_msgdef(conn.msgtype, ros_version=2)[0]
            assert conn.ext.serialization_format == 'cdr'
            assert list(conn.ext.offered_qos_profiles) == list(DEFAULT_OFFERED_QOS)
            assert conn.msgcount == 1
    meta = (path / 'metadata.yaml').read_text()
    assert 'version: 9' in meta
    assert f'storage_identifier: {storage}' in meta
    assert 'reliability: reliable' in meta
    assert 'durability: volatile' in meta


def test_version_8_sqlite_is_readable(tmp_path: Path, factory: MessageFactory) -> None:
    path = tmp_path / 'bag'
    _write_all(path, factory, storage=STORAGE_SQLITE3, n=2, version=8)
    contents = read_bag(path)
    assert contents.version == 8
    assert contents.storage == STORAGE_SQLITE3
    assert len(contents['/joint_states']) == 2


def test_read_subset_of_topics(tmp_path: Path, factory: MessageFactory) -> None:
    path = tmp_path / 'bag'
    _write_all(path, factory, storage=STORAGE_MCAP, n=2)
    contents = read_bag(path, topics=['/clock', '/pjm/error'])
    assert set(contents.topics) == {'/clock', '/pjm/error'}
    with pytest.raises(RecordingError, match='/nope'):
        read_bag(path, topics=['/nope'])
    with pytest.raises(RecordingError, match='/joint_states'):
        contents['/joint_states']


@pytest.mark.parametrize('storage', STORAGES)
def test_custom_metadata_round_trip(tmp_path: Path, factory: MessageFactory, storage: str) -> None:
    path = tmp_path / 'bag'
    tricky = {
        'config': '{"gains": [1.5, 2.0], "name": "fren"}',
        'yes_string': 'yes',
        'leading_zero': '007',
        'empty': '',
        'multi': 'line one\nline: two',
        'unicode': 'Δt = 0.02 s',
    }
    bag = BagWriter(path, storage=storage, custom_metadata={'seed': '1', 'early': 'x'})
    bag.set_custom_metadata('seed', '3')  # before open: overrides the constructor's
    with bag:
        bag.write('/clock', T0, factory.clock(T0))
        for key, value in tricky.items():
            bag.set_custom_metadata(key, value)
        bag.set_custom_metadata('result', 'pending')
        bag.set_custom_metadata('result', 'converged')  # last write wins
    expected = {'seed': '3', 'early': 'x', 'result': 'converged', **tricky}
    assert read_bag(path).custom_metadata == expected
    assert bag.custom_metadata == expected
    with pytest.raises(RecordingError, match='closed'):
        bag.set_custom_metadata('late', 'no')


def test_custom_metadata_must_be_strings(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match='string'):
        BagWriter(tmp_path / 'a', custom_metadata={'seed': 3})  # type: ignore[dict-item]
    bag = BagWriter(tmp_path / 'b')
    with pytest.raises(RecordingError, match='string'):
        bag.set_custom_metadata('seed', 3)  # type: ignore[arg-type]
    with pytest.raises(RecordingError):
        bag.set_custom_metadata('', 'x')
    assert not (tmp_path / 'a').exists()
    assert not (tmp_path / 'b').exists()


def test_empty_bag_and_empty_series(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    with BagWriter(path):
        pass
    contents = read_bag(path)
    assert contents.message_count == 0
    assert contents.duration_ns == 0
    assert set(contents.topics) == set(INTERFACE_TOPICS)
    assert series_array(contents['/joint_states'], 'position').shape == (0, 0)
    assert series_array(contents['/pjm/error'], 'vector').shape == (0, 3)
    assert series_array(contents['/ee_pose'], 'pose.orientation').shape == (0, 4)
    stamps = series_array(contents['/ee_pose'], 'header.stamp')
    assert stamps.shape == (0,)
    assert stamps.dtype == np.int64
    with pytest.raises(RecordingError, match='nope'):
        series_array(contents['/pjm/error'], 'vector.nope')


# --------------------------------------------------------------------------
# Refusing, closing, errors
# --------------------------------------------------------------------------


def test_refuses_existing_path_without_touching_it(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    path.mkdir()
    (path / 'metadata.yaml').write_text('precious')
    before = _files(path)
    with pytest.raises(BagExistsError) as info:
        BagWriter(path)
    assert isinstance(info.value, FileExistsError)
    assert isinstance(info.value, RecordingError)
    text = str(info.value)
    assert str(path) in text
    assert 'new path' in text  # names the fix
    assert 'delete' in text
    assert _files(path) == before
    assert (path / 'metadata.yaml').read_text() == 'precious'

    a_file = tmp_path / 'file_bag'
    a_file.write_bytes(b'data')
    with pytest.raises(BagExistsError, match='file_bag'):
        BagWriter(a_file, storage=STORAGE_SQLITE3)
    assert a_file.read_bytes() == b'data'


def test_refuses_path_that_appears_before_open(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    bag = BagWriter(path)
    assert not path.exists()  # constructing creates nothing
    path.mkdir()
    with pytest.raises(BagExistsError, match='bag'):
        bag.open()
    assert list(path.iterdir()) == []


@pytest.mark.parametrize('storage', STORAGES)
def test_exception_inside_with_still_leaves_readable_bag(
    tmp_path: Path, factory: MessageFactory, storage: str
) -> None:
    path = tmp_path / 'bag'
    n_before = 7

    class Boom(RuntimeError):
        pass

    with pytest.raises(Boom), BagWriter(path, storage=storage) as bag:
        for k in range(n_before):
            stamp = T0 + k * DT
            bag.write('/clock', stamp, factory.clock(stamp))
            bag.write('/pjm/error', stamp, factory.vector3_stamped(stamp, 'odom', [k, 0, 0]))
        bag.set_custom_metadata('status', 'crashed')
        raise Boom
    assert bag.closed
    assert (path / 'metadata.yaml').exists()
    contents = read_bag(path)
    assert contents.custom_metadata == {'status': 'crashed'}
    assert len(contents['/clock']) == n_before
    np.testing.assert_array_equal(
        series_array(contents['/pjm/error'], 'vector')[:, 0], np.arange(n_before)
    )


def test_close_is_idempotent(tmp_path: Path, factory: MessageFactory) -> None:
    never = BagWriter(tmp_path / 'never')
    never.close()  # never opened: nothing to do, nothing created
    never.close()
    assert not (tmp_path / 'never').exists()

    path = tmp_path / 'bag'
    bag = BagWriter(path).open()
    assert bag.is_open
    bag.write('/clock', T0, factory.clock(T0))
    bag.close()
    snapshot = _files(path)
    bag.close()
    bag.close()
    assert _files(path) == snapshot
    assert bag.closed
    assert 'message_count: 1' in (path / 'metadata.yaml').read_text()
    with pytest.raises(RecordingError, match='closed'):
        bag.write('/clock', T0, factory.clock(T0))
    with pytest.raises(RecordingError):
        bag.open()
    assert len(read_bag(path)['/clock']) == 1


def test_unknown_topic_is_named(tmp_path: Path, factory: MessageFactory) -> None:
    with BagWriter(tmp_path / 'bag') as bag:
        with pytest.raises(RecordingError, match=r"'/pjm/typo'"):
            bag.write('/pjm/typo', T0, factory.clock(T0))
        with pytest.raises(RecordingError, match=r"'/pjm/typo'"):
            bag.write_raw('/pjm/typo', T0, factory.serialize(factory.clock(T0)))
        with pytest.raises(RecordingError, match='Float64MultiArray'):
            bag.write('/pjm/jacobian', T0, factory.clock(T0))  # wrong message type
        with pytest.raises(RecordingError, match='CDR'):
            bag.write_raw('/clock', T0, b'\x07')
        with pytest.raises(RecordingError, match='timestamp'):
            bag.write('/clock', -1, factory.clock(T0))
        with pytest.raises(RecordingError, match='timestamp'):
            bag.write('/clock', 1.5, factory.clock(T0))  # type: ignore[arg-type]
        bag.write('/clock', np.int64(T0), factory.clock(T0))  # numpy ints are fine
    assert bag.message_count['/clock'] == 1


def test_write_before_open_and_bad_arguments(tmp_path: Path, factory: MessageFactory) -> None:
    bag = BagWriter(tmp_path / 'bag')
    with pytest.raises(RecordingError, match='not open'):
        bag.write('/clock', T0, factory.clock(T0))
    with pytest.raises(RecordingError, match='storage'):
        BagWriter(tmp_path / 'x', storage='rosbag1')
    with pytest.raises(RecordingError, match='version'):
        BagWriter(tmp_path / 'x', version=5)
    with pytest.raises(RecordingError, match='not in the typestore'):
        BagWriter(tmp_path / 'x', topics={'/a': 'pkg/msg/Nope'})
    with pytest.raises(BagNotFoundError):
        read_bag(tmp_path / 'missing')
    assert not (tmp_path / 'x').exists()


def test_factory_validates_inputs(factory: MessageFactory) -> None:
    with pytest.raises(RecordingError, match='position'):
        factory.joint_state(0, ['a', 'b'], [1.0], [])
    with pytest.raises(RecordingError):
        factory.point_stamped(0, 'odom', [1.0, 2.0])
    with pytest.raises(RecordingError):
        factory.matrix_msg(np.zeros(3))
    with pytest.raises(RecordingError):
        factory.vector_msg(np.zeros((2, 2)))
    with pytest.raises(RecordingError, match='int32'):
        factory.clock(2**31 * 10**9)
    msg = factory.joint_state(0, ['a'], [1], [], [])
    assert msg.position.dtype == np.float64
    assert msg.velocity.shape == (0,)
    # Negative stamps follow rclpy's Time.to_msg: nanosec stays in [0, 1e9).
    t = factory.time(-1)
    assert (t.sec, t.nanosec) == (-1, 999_999_999)


def test_ragged_series_is_an_error(tmp_path: Path, factory: MessageFactory) -> None:
    path = tmp_path / 'bag'
    with BagWriter(path) as bag:
        bag.write('/velocity_controller/commands', T0, factory.vector_msg(np.zeros(3)))
        bag.write('/velocity_controller/commands', T0 + DT, factory.vector_msg(np.zeros(4)))
    series = read_bag(path)['/velocity_controller/commands']
    with pytest.raises(RecordingError, match='shape'):
        series_array(series, 'data')
    with pytest.raises(RecordingError, match='layout'):
        series_array(series, 'layout')


# --------------------------------------------------------------------------
# Raw bytes: write_raw == write, and rosbags CDR == rclpy CDR
# --------------------------------------------------------------------------


@pytest.mark.parametrize('storage', STORAGES)
def test_write_raw_equals_write(tmp_path: Path, factory: MessageFactory, storage: str) -> None:
    via_write, via_raw = tmp_path / 'write', tmp_path / 'raw'
    msgs = [
        (topic, T0 + k * DT, msg)
        for k in range(3)
        for topic, (msg, _) in _build_all(factory, k, T0 + k * DT).items()
    ]
    with BagWriter(via_write, storage=storage) as a, BagWriter(via_raw, storage=storage) as b:
        for topic, stamp, msg in msgs:
            a.write(topic, stamp, msg)
            raw = factory.serialize(msg)
            b.write_raw(topic, stamp, memoryview(raw) if stamp % 2 else raw)

    def raw_of(path: Path) -> list[tuple[str, int, bytes]]:
        with Reader(path) as reader:
            return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]

    assert raw_of(via_write) == raw_of(via_raw)
    one, two = read_bag(via_write), read_bag(via_raw)
    for topic in INTERFACE_TOPICS:
        np.testing.assert_array_equal(one[topic].stamps_ns, two[topic].stamps_ns)
        np.testing.assert_array_equal(one[topic].header_stamps_ns, two[topic].header_stamps_ns)
        assert [factory.serialize(m) for m in one[topic].messages] == [
            factory.serialize(m) for m in two[topic].messages
        ]


def _rclpy_time(stamp_ns: int) -> Any:
    sec, nanosec = divmod(stamp_ns, 10**9)
    return Time(sec=sec, nanosec=nanosec)


def _rclpy_header(stamp_ns: int, frame_id: str) -> Any:
    return Header(stamp=_rclpy_time(stamp_ns), frame_id=frame_id)


def _rclpy_f64_array(arr: np.ndarray) -> Any:
    dims = [
        MultiArrayDimension(label=label, size=size, stride=stride)
        for label, size, stride in array_layout(arr.shape)
    ]
    return Float64MultiArray(
        layout=MultiArrayLayout(dim=dims, data_offset=0),
        data=[float(x) for x in arr.reshape(-1)],
    )


def _check_against_rclpy(factory: MessageFactory, ours_msg: Any, theirs: Any) -> None:
    ours = factory.serialize(ours_msg)
    _assert_same_cdr(factory, ours_msg, ours, serialize_message(theirs))
    # rclpy reads our bytes back as the same message, and rosbags reads rclpy's.
    assert deserialize_message(ours, type(theirs)) == theirs
    back = factory.deserialize(serialize_message(theirs), ours_msg.__msgtype__)
    assert factory.serialize(back) == ours


def test_cdr_matches_rclpy(factory: MessageFactory) -> None:
    """Byte-compare rosbags CDR with rclpy's for every interface message type."""
    stamp = 12 * 10**9 + 345_678_901
    rng = np.random.default_rng(7)

    # JointState: odd-length names force padding; effort left empty.
    pos, vel = rng.normal(size=5), rng.normal(size=5)
    theirs = JointState(
        header=_rclpy_header(stamp, 'x'),
        name=list(JOINTS),
        position=pos.tolist(),
        velocity=vel.tolist(),
        effort=[],
    )
    ours = factory.joint_state(stamp, JOINTS, pos, vel, frame_id='x')
    _check_against_rclpy(factory, ours, theirs)

    # Float64MultiArray with the 3x8 Jacobian layout, and the command vector.
    jac = rng.normal(size=(3, 8))
    _check_against_rclpy(factory, factory.matrix_msg(jac), _rclpy_f64_array(jac))
    cmd = rng.normal(size=8)
    _check_against_rclpy(factory, factory.vector_msg(cmd), _rclpy_f64_array(cmd))

    # Vector3Stamped / PointStamped / PoseStamped.
    v = rng.normal(size=3)
    theirs_v = Vector3Stamped(
        header=_rclpy_header(stamp, 'odom'), vector=Vector3(x=v[0], y=v[1], z=v[2])
    )
    _check_against_rclpy(factory, factory.vector3_stamped(stamp, 'odom', v), theirs_v)
    theirs_p = PointStamped(
        header=_rclpy_header(stamp, 'base_link'), point=Point(x=v[2], y=v[1], z=v[0])
    )
    _check_against_rclpy(factory, factory.point_stamped(stamp, 'base_link', v[::-1]), theirs_p)
    q = rng.normal(size=4)
    theirs_pose = PoseStamped(
        header=_rclpy_header(stamp, 'odom'),
        pose=Pose(
            position=Point(x=v[0], y=v[1], z=v[2]),
            orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )
    _check_against_rclpy(factory, factory.pose_stamped(stamp, 'odom', v, q), theirs_pose)

    # Clock has no padding at all: the bytes are identical, full stop.
    ours_clock = factory.clock(stamp)
    theirs_clock = Clock(clock=_rclpy_time(stamp))
    assert factory.serialize(ours_clock) == serialize_message(theirs_clock)
    _check_against_rclpy(factory, ours_clock, theirs_clock)


_names = st.lists(
    st.text(alphabet=st.characters(min_codepoint=97, max_codepoint=122), max_size=11),
    max_size=6,
)
_floats = st.floats(allow_nan=False, width=64)


@settings(
    max_examples=40,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    names=_names,
    frame=st.text(alphabet='abcxyz_/', max_size=9),
    stamp=st.integers(min_value=0, max_value=2**31 * 10**9 - 1),
    data=st.data(),
)
def test_joint_state_cdr_matches_rclpy_property(
    factory: MessageFactory,
    names: list[str],
    frame: str,
    stamp: int,
    data: st.DataObject,
) -> None:
    n = len(names)
    sizes = [data.draw(st.sampled_from([0, n]), label=f) for f in ('pos', 'vel', 'eff')]
    pos, vel, eff = (
        np.array(data.draw(st.lists(_floats, min_size=s, max_size=s)), dtype=np.float64)
        for s in sizes
    )
    theirs = JointState(
        header=_rclpy_header(stamp, frame),
        name=names,
        position=pos.tolist(),
        velocity=vel.tolist(),
        effort=eff.tolist(),
    )
    ours = factory.joint_state(stamp, names, pos, vel, eff, frame_id=frame)
    _assert_same_cdr(factory, ours, factory.serialize(ours), serialize_message(theirs))


@settings(
    max_examples=30,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(rows=st.integers(0, 4), cols=st.integers(0, 9), seed=st.integers(0, 2**16))
def test_matrix_cdr_matches_rclpy_property(
    factory: MessageFactory, rows: int, cols: int, seed: int
) -> None:
    m = np.random.default_rng(seed).normal(size=(rows, cols))
    ours = factory.matrix_msg(m)
    _assert_same_cdr(factory, ours, factory.serialize(ours), serialize_message(_rclpy_f64_array(m)))


def test_fastdds_trailing_slack_is_tolerated(factory: MessageFactory) -> None:
    """rmw_serialize sizes buffers by Fast-DDS' estimate: 8 slack bytes here.

    Plain ``typestore.deserialize_cdr`` refuses more than 3; ROS (and we) ignore them.
    """
    raw = serialize_message(JointState())
    ours = factory.serialize(factory.joint_state(0, [], [], []))
    assert len(raw) - len(ours) == 8
    with pytest.raises(SerdeError, match='size mismatch'):
        factory.typestore.deserialize_cdr(raw, 'sensor_msgs/msg/JointState')
    back = factory.deserialize(raw, 'sensor_msgs/msg/JointState')
    assert factory.serialize(back) == ours
    with pytest.raises(RecordingError, match='JointState'):
        factory.deserialize(raw[:10], 'sensor_msgs/msg/JointState')
    with pytest.raises(RecordingError, match='JointState'):
        factory.deserialize(b'\x07\x07\x00\x00', 'sensor_msgs/msg/JointState')


def test_rclpy_raw_bytes_round_trip_through_bag(tmp_path: Path, factory: MessageFactory) -> None:
    """What the rclpy recorder does: raw Fast-DDS bytes in, same values out."""
    path = tmp_path / 'bag'
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(5, len(JOINTS)))
    jac = rng.normal(size=(5, 3, N_JOINTS))
    with BagWriter(path, storage=STORAGE_SQLITE3) as bag:
        for k in range(5):
            stamp = T0 + k * DT
            js = JointState(
                header=_rclpy_header(stamp, ''),
                name=list(JOINTS),
                position=pos[k].tolist(),
                velocity=[0.0] * len(JOINTS),
                effort=[],
            )
            bag.write_raw('/joint_states', stamp, serialize_message(js))
            bag.write_raw('/pjm/jacobian', stamp, serialize_message(_rclpy_f64_array(jac[k])))
    contents = read_bag(path)
    np.testing.assert_array_equal(series_array(contents['/joint_states'], 'position'), pos)
    np.testing.assert_array_equal(series_array(contents['/pjm/jacobian'], 'data'), jac)
    np.testing.assert_array_equal(
        contents['/joint_states'].header_stamps_ns, T0 + DT * np.arange(5)
    )


def test_type_hashes_match_rclpy() -> None:
    """The RIHS01 hashes in the bag are the ones Jazzy's rclpy advertises."""
    store = default_typestore()
    context = Context()
    domain = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    rclpy.init(context=context, domain_id=domain)
    try:
        node = rclpy.create_node('pjm_recording_hash_check', context=context)
        try:
            for i, msgtype in enumerate(sorted(set(INTERFACE_TOPICS.values()))):
                pkg, _, name = msgtype.split('/')
                cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
                topic = f'/pjm_recording_hash_check/t{i}'
                node.create_publisher(cls, topic, 1)
                (info,) = node.get_publishers_info_by_topic(topic)
                assert str(info.topic_type_hash) == store.hash_rihs01(msgtype), msgtype
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
