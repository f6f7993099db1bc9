"""Tests for :mod:`pjm_sim.recording`: the bag guarantees, and rosbags CDR == rclpy CDR.

The module under test is ROS-free; these tests import rclpy and the message packages on purpose,
to check that the bytes the core engine writes are the bytes an rclpy node would produce.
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
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion, Vector3, Vector3Stamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from rclpy.context import Context
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout

from pjm_control.interface import QOS_PUBLISH, TOPICS, matrix_layout, vector_layout
from pjm_sim.recording import (
    BagExistsError,
    BagWriter,
    ClockSerializer,
    JointStateSerializer,
    MatrixSerializer,
    MessageFactory,
    PointStampedSerializer,
    PoseStampedSerializer,
    RecordingError,
    Vector3StampedSerializer,
    VectorSerializer,
    offered_qos,
    read_bag,
    serialize,
)

NAMES = [t.name for t in TOPICS]
STORAGES = ('mcap', 'sqlite3')
JOINTS = ('arm_joint_1', 'arm_joint_2', 'arm_joint_3', 'arm_joint_4', 'arm_joint_5')
N = 8  # columns of the Jacobians, length of the commands
T0 = 1_000_000_000  # 1 s of sim time
DT = 20_000_000  # 50 Hz
F = MessageFactory()
STORE = get_typestore(Stores.ROS2_JAZZY)


def _serialize(msg: Any) -> bytes:
    return bytes(STORE.serialize_cdr(msg, msg.__msgtype__))


def _files(path: Path) -> dict[str, tuple[int, int]]:
    """Snapshot of a directory: relative path -> (size, mtime_ns)."""
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(path.rglob('*'))}


def _metadata(path: Path) -> dict[str, Any]:
    return yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def _build_all(k: int, stamp: int) -> dict[str, tuple[Any, dict[str, np.ndarray]]]:
    """One message for every interface topic, and the arrays read_bag should give for it."""
    rng = np.random.default_rng(k)
    pos, vel, ee = rng.normal(size=len(JOINTS)), rng.normal(size=len(JOINTS)), rng.normal(size=3)
    quat = rng.normal(size=4)
    jac_true, jac, cmd = rng.normal(size=(3, N)), rng.normal(size=(3, N)), rng.normal(size=N)
    exc = rng.normal(size=N)
    v = {name: rng.normal(size=3) for name in ('error', 'gains', 'fren', 'ref', 'refvel')}
    return {
        '/clock': (F.clock(stamp), {}),
        '/joint_states': (F.joint_state(stamp, JOINTS, pos, vel), {'position': pos, 'velocity': vel}),
        '/ee_pose': (F.pose_stamped(stamp, 'odom', ee, quat), {'xyz': ee, 'xyzw': quat}),
        '/pjm/true_jacobian': (F.matrix_msg(jac_true), {'data': jac_true}),
        '/velocity_controller/commands': (F.vector_msg(cmd), {'data': cmd}),
        '/pjm/jacobian': (F.matrix_msg(jac), {'data': jac}),
        '/pjm/error': (F.vector3_stamped(stamp, 'odom', v['error']), {'xyz': v['error']}),
        '/pjm/gains': (F.vector3_stamped(stamp, '', v['gains']), {'xyz': v['gains']}),
        '/pjm/fren_input': (F.vector3_stamped(stamp, 'base_link', v['fren']), {'xyz': v['fren']}),
        '/pjm/excitation': (F.vector_msg(exc), {'data': exc}),
        '/pjm/reference': (F.point_stamped(stamp, 'odom', v['ref']), {'xyz': v['ref']}),
        '/pjm/reference_velocity': (F.vector3_stamped(stamp, 'odom', v['refvel']), {'xyz': v['refvel']}),
    }


def _write_all(path: Path, *, storage: str = 'mcap', n: int = 4,
               custom_metadata: dict[str, str] | None = None) -> dict[str, list[dict[str, np.ndarray]]]:
    """Write ``n`` messages to every interface topic, received 1 us after their stamp."""
    written: dict[str, list[dict[str, np.ndarray]]] = {t: [] for t in NAMES}
    with BagWriter(path, storage=storage, custom_metadata=custom_metadata) as bag:
        for k in range(n):
            for topic, (msg, expected) in _build_all(k, T0 + k * DT).items():
                bag.write(topic, T0 + k * DT + 1000, msg)
                written[topic].append(expected)
        assert bag.message_count == dict.fromkeys(NAMES, n)  # the ros engine polls this
    return written


def test_module_is_ros_free() -> None:
    code = ('import sys, pjm_sim.recording\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in {"rclpy", "rosidl_runtime_py", '
            '"std_msgs", "sensor_msgs", "geometry_msgs", "rosgraph_msgs", "builtin_interfaces", "rosbag2_py"})\n'
            'assert not bad, bad\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


# --------------------------------------------------------------------------- round trips

@pytest.mark.parametrize('storage', STORAGES)
def test_round_trip_every_interface_topic(tmp_path: Path, storage: str) -> None:
    written = _write_all(tmp_path / 'bag', storage=storage, custom_metadata={'run': 'r1'})
    meta = _metadata(tmp_path / 'bag')
    assert meta['version'] == 9 and meta['storage_identifier'] == storage
    contents = read_bag(tmp_path / 'bag')
    assert contents.custom_metadata == {'run': 'r1'}
    assert contents.message_count == dict.fromkeys(NAMES, 4)
    assert contents.joint_names == JOINTS
    stamps = T0 + DT * np.arange(4)
    for t in TOPICS:
        series = contents[t.name]
        assert series.stamps_ns.dtype == np.int64
        # Stamped topics by header stamp, the others by bag (receive) time.
        np.testing.assert_array_equal(series.stamps_ns, stamps if t.stamped else stamps + 1000)
        assert set(series.arrays) == set(written[t.name][0])
        for name, got in series.arrays.items():
            expected = np.stack([w[name] for w in written[t.name]])
            assert got.shape == expected.shape and got.dtype == np.float64, (t.name, name)
            np.testing.assert_array_equal(got, expected)
    assert contents['/pjm/jacobian']['data'].shape == (4, 3, N)
    assert contents['/velocity_controller/commands']['data'].shape == (4, N)


@pytest.mark.parametrize('storage', STORAGES)
def test_bag_carries_definitions_hashes_and_qos(tmp_path: Path, storage: str) -> None:
    """What ``ros2 bag info/play`` need: msgdefs, RIHS01 hashes, offered QoS, every topic."""
    _write_all(tmp_path / 'bag', storage=storage, n=1)
    with Reader(tmp_path / 'bag') as reader:
        conns = {c.topic: c for c in reader.connections}
    assert list(conns) == NAMES
    for t in TOPICS:
        conn = conns[t.name]
        assert conn.msgtype == t.msgtype
        assert conn.digest == STORE.hash_rihs01(t.msgtype) and conn.digest.startswith('RIHS01_')
        assert conn.msgdef.data == STORE.generate_msgdef(t.msgtype, ros_version=2)[0]
        assert conn.ext.serialization_format == 'cdr'
        assert conn.ext.offered_qos_profiles == [offered_qos(QOS_PUBLISH)]
    qos = _metadata(tmp_path / 'bag')['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert qos[0]['reliability'] == 'reliable' and qos[0]['durability'] == 'volatile'
    assert qos[0]['depth'] == QOS_PUBLISH.depth


def test_every_topic_is_listed_also_without_messages(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'bag') as bag:
        bag.write('/clock', T0, F.clock(T0))
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in _metadata(tmp_path / 'bag')['topics_with_message_count']}
    assert counts == {name: int(name == '/clock') for name in NAMES}
    contents = read_bag(tmp_path / 'bag')
    assert contents.message_count == counts
    assert contents.joint_names == ()
    assert contents['/pjm/error']['xyz'].shape[0] == 0


def test_a_topic_subset(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'bag', topics=['/pjm/error', '/clock']) as bag:
        assert set(bag.message_count) == {'/pjm/error', '/clock'}
        with pytest.raises(RecordingError, match="'/joint_states' is not registered"):
            bag.write('/joint_states', T0, F.joint_state(T0, [], [], []))
    assert set(read_bag(tmp_path / 'bag').topics) == {'/pjm/error', '/clock'}
    with pytest.raises(RecordingError, match='no topic'):
        read_bag(tmp_path / 'bag')['/joint_states']


@pytest.mark.parametrize('storage', STORAGES)
def test_custom_metadata_can_be_set_up_to_close(tmp_path: Path, storage: str) -> None:
    tricky = {'config': '{"gains": [1.5, 2.0]}', 'yes': 'yes', 'zero': '007', 'empty': '',
              'multi': 'line one\nline: two', 'unicode': 'Δt = 0.02 s'}
    bag = BagWriter(tmp_path / 'bag', storage=storage, custom_metadata={'seed': '1'})
    with bag:
        bag.write('/clock', T0, F.clock(T0))
        for key, value in tricky.items():
            bag.set_custom_metadata(key, value)
        bag.set_custom_metadata('result', 'pending')
        bag.set_custom_metadata('result', 'converged')  # last write wins
    assert read_bag(tmp_path / 'bag').custom_metadata == {'seed': '1', 'result': 'converged', **tricky}
    with pytest.raises(RecordingError, match="'late'.*closed"):
        bag.set_custom_metadata('late', 'no')


def test_custom_metadata_must_be_strings(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="'seed'.*string"):
        BagWriter(tmp_path / 'a', custom_metadata={'seed': 3})  # type: ignore[dict-item]
    assert not (tmp_path / 'a').exists()
    with BagWriter(tmp_path / 'bag') as bag, pytest.raises(RecordingError, match="'seed'.*string"):
        bag.set_custom_metadata('seed', 3)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- refusing, closing

def test_refuses_an_existing_path_without_touching_it(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    path.mkdir()
    (path / 'metadata.yaml').write_text('precious')
    before = _files(path)
    with pytest.raises(BagExistsError) as info:
        BagWriter(path)
    assert isinstance(info.value, FileExistsError) and isinstance(info.value, RecordingError)
    text = str(info.value)
    assert '\n' not in text and str(path) in text and 'new path' in text and 'delete' in text
    assert _files(path) == before
    a_file = tmp_path / 'file_bag'
    a_file.write_bytes(b'data')
    with pytest.raises(BagExistsError, match='file_bag'):
        BagWriter(a_file, storage='sqlite3')
    assert a_file.read_bytes() == b'data'


def test_bad_arguments_create_nothing(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="storage 'rosbag1'"):
        BagWriter(tmp_path / 'x', storage='rosbag1')
    with pytest.raises(RecordingError, match="topics: '/pjm/typo' is not an interface topic"):
        BagWriter(tmp_path / 'x', topics=['/pjm/typo'])
    assert not (tmp_path / 'x').exists()
    with pytest.raises(RecordingError, match='no bag at'):
        read_bag(tmp_path / 'missing')


@pytest.mark.parametrize('storage', STORAGES)
def test_an_exception_inside_with_still_leaves_a_readable_bag(tmp_path: Path, storage: str) -> None:
    class Boom(RuntimeError):
        pass

    with pytest.raises(Boom), BagWriter(tmp_path / 'bag', storage=storage) as bag:
        for k in range(7):
            bag.write('/pjm/error', T0 + k * DT, F.vector3_stamped(T0 + k * DT, 'odom', [k, 0, 0]))
        bag.set_custom_metadata('status', 'crashed')
        raise Boom
    contents = read_bag(tmp_path / 'bag')
    assert contents.custom_metadata == {'status': 'crashed'}
    np.testing.assert_array_equal(contents['/pjm/error']['xyz'][:, 0], np.arange(7))


def test_close_is_idempotent_and_final(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / 'bag')
    bag.write('/clock', T0, F.clock(T0))
    bag.close()
    snapshot = _files(tmp_path / 'bag')
    bag.close()
    assert _files(tmp_path / 'bag') == snapshot
    with pytest.raises(RecordingError, match='closed'):
        bag.write('/clock', T0, F.clock(T0))
    assert read_bag(tmp_path / 'bag').message_count['/clock'] == 1


def test_a_layout_that_is_not_the_interface_s_is_named(tmp_path: Path) -> None:
    msg = F.vector_msg(np.zeros(3))
    msg.layout.dim[0].label = 'x'
    with BagWriter(tmp_path / 'bag') as bag:
        bag.write('/velocity_controller/commands', T0, msg)
    with pytest.raises(RecordingError, match='/velocity_controller/commands: layout'):
        read_bag(tmp_path / 'bag')


# --------------------------------------------------------------------------- raw bytes

@pytest.mark.parametrize('storage', STORAGES)
def test_write_raw_equals_write(tmp_path: Path, storage: str) -> None:
    msgs = [(topic, T0 + k * DT, msg) for k in range(3) for topic, (msg, _) in _build_all(k, T0 + k * DT).items()]
    with BagWriter(tmp_path / 'a', storage=storage) as a, BagWriter(tmp_path / 'b', storage=storage) as b:
        for topic, stamp, msg in msgs:
            a.write(topic, stamp, msg)
            b.write_raw(topic, stamp, _serialize(msg))

    def raw_of(path: Path) -> list[tuple[str, int, bytes]]:
        with Reader(path) as reader:
            return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]

    assert raw_of(tmp_path / 'a') == raw_of(tmp_path / 'b')


def _rclpy_header(stamp_ns: int, frame_id: str) -> Header:
    sec, nanosec = divmod(stamp_ns, 10**9)
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def _rclpy_f64_array(arr: np.ndarray) -> Float64MultiArray:
    dims = vector_layout(arr.shape[0]) if arr.ndim == 1 else matrix_layout(*arr.shape)
    return Float64MultiArray(
        layout=MultiArrayLayout(dim=[MultiArrayDimension(label=d.label, size=d.size, stride=d.stride)
                                     for d in dims], data_offset=0),
        data=[float(x) for x in arr.reshape(-1)])


def _padding_mask(msg: Any) -> np.ndarray:
    """Mask of the CDR body bytes rosbags' serializer leaves untouched (alignment padding).

    Serializing into a zero-filled and a 0xFF-filled buffer: bytes that differ were never written.
    """
    msgdef = STORE.get_msgdef(msg.__msgtype__)
    size = msgdef.getsize_cdr(0, msg, STORE)
    zeros, ones = bytearray(size), bytearray(b'\xff' * size)
    msgdef.serialize_cdr_le(memoryview(zeros), 0, msg, STORE)
    msgdef.serialize_cdr_le(memoryview(ones), 0, msg, STORE)
    return np.frombuffer(bytes(zeros), np.uint8) != np.frombuffer(bytes(ones), np.uint8)


def _assert_same_cdr(msg: Any, theirs: bytes) -> None:
    """Our CDR equals rclpy's in every value byte.

    Fast-DDS leaves alignment padding uninitialized, and ``rmw_serialize`` sizes its buffer by
    Fast-DDS' estimated size, a few bytes more than the message (8 for empty arrays); rosbags
    writes zero padding and no tail.
    """
    ours = _serialize(msg)
    assert ours[:4] == theirs[:4] == b'\x00\x01\x00\x00'  # CDR little-endian header
    pad = _padding_mask(msg)
    body, other = np.frombuffer(ours[4:], np.uint8), np.frombuffer(theirs[4:], np.uint8)
    assert body.shape == pad.shape and 0 <= other.shape[0] - body.shape[0] <= 16
    mismatch = np.flatnonzero((body != other[: body.shape[0]]) & ~pad)
    assert mismatch.size == 0, f'value bytes differ at body offsets {mismatch.tolist()}'
    assert not body[pad].any(), 'rosbags padding must be zero (deterministic bags)'


def _check_against_rclpy(ours: Any, theirs: Any) -> None:
    _assert_same_cdr(ours, serialize_message(theirs))
    assert deserialize_message(_serialize(ours), type(theirs)) == theirs  # rclpy reads our bytes


def test_cdr_matches_rclpy() -> None:
    """Every interface message type: rosbags CDR == rclpy CDR in value bytes."""
    stamp = 12 * 10**9 + 345_678_901
    rng = np.random.default_rng(7)
    pos, vel = rng.normal(size=5), rng.normal(size=5)
    _check_against_rclpy(F.joint_state(stamp, JOINTS, pos, vel),
                         JointState(header=_rclpy_header(stamp, ''), name=list(JOINTS), position=pos.tolist(),
                                    velocity=vel.tolist(), effort=[]))
    jac, cmd = rng.normal(size=(3, N)), rng.normal(size=N)
    _check_against_rclpy(F.matrix_msg(jac), _rclpy_f64_array(jac))
    _check_against_rclpy(F.vector_msg(cmd), _rclpy_f64_array(cmd))
    v, q = rng.normal(size=3), rng.normal(size=4)
    _check_against_rclpy(F.vector3_stamped(stamp, 'odom', v),
                         Vector3Stamped(header=_rclpy_header(stamp, 'odom'), vector=Vector3(x=v[0], y=v[1], z=v[2])))
    _check_against_rclpy(F.point_stamped(stamp, 'base_link', v),
                         PointStamped(header=_rclpy_header(stamp, 'base_link'), point=Point(x=v[0], y=v[1], z=v[2])))
    _check_against_rclpy(F.pose_stamped(stamp, 'odom', v, q), PoseStamped(
        header=_rclpy_header(stamp, 'odom'),
        pose=Pose(position=Point(x=v[0], y=v[1], z=v[2]), orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))))
    clock = Clock(clock=Time(sec=12, nanosec=345_678_901))
    assert _serialize(F.clock(stamp)) == serialize_message(clock)  # no padding: identical bytes


_SETTINGS = settings(max_examples=30, deadline=None, database=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])


@_SETTINGS
@given(names=st.lists(st.text(alphabet='abcdefghijklmnopqrstuvwxyz', max_size=11), max_size=6),
       stamp=st.integers(min_value=0, max_value=2**31 * 10**9 - 1), data=st.data())
def test_joint_state_cdr_matches_rclpy_property(names: list[str], stamp: int, data: st.DataObject) -> None:
    pos, vel = (np.array(data.draw(st.lists(st.floats(allow_nan=False), min_size=s, max_size=s)))
                for s in (data.draw(st.sampled_from([0, len(names)])) for _ in range(2)))
    theirs = JointState(header=_rclpy_header(stamp, ''), name=names, position=pos.tolist(), velocity=vel.tolist())
    _assert_same_cdr(F.joint_state(stamp, names, pos, vel), serialize_message(theirs))


@_SETTINGS
@given(rows=st.integers(0, 4), cols=st.integers(0, 9), seed=st.integers(0, 2**16))
def test_matrix_cdr_matches_rclpy_property(rows: int, cols: int, seed: int) -> None:
    m = np.random.default_rng(seed).normal(size=(rows, cols))
    _assert_same_cdr(F.matrix_msg(m), serialize_message(_rclpy_f64_array(m)))


def test_rclpy_bytes_with_trailing_slack_read_back(tmp_path: Path) -> None:
    """What the recorder node writes: rclpy bytes, untouched, with Fast-DDS' trailing slack."""
    rng = np.random.default_rng(3)
    pos, jac = rng.normal(size=(5, len(JOINTS))), rng.normal(size=(5, 3, N))
    with BagWriter(tmp_path / 'bag', storage='sqlite3') as bag:
        for k in range(5):
            js = JointState(header=_rclpy_header(T0 + k * DT, ''), name=list(JOINTS), position=pos[k].tolist(),
                            velocity=[0.0] * len(JOINTS))
            bag.write_raw('/joint_states', T0 + k * DT, serialize_message(js))
            bag.write_raw('/pjm/jacobian', T0 + k * DT, serialize_message(_rclpy_f64_array(jac[k])))
    contents = read_bag(tmp_path / 'bag')
    np.testing.assert_array_equal(contents['/joint_states'].stamps_ns, T0 + DT * np.arange(5))
    np.testing.assert_array_equal(contents['/joint_states']['position'], pos)
    np.testing.assert_array_equal(contents['/pjm/jacobian']['data'], jac)

    empty = serialize_message(JointState(name=['a']))
    assert len(empty) - len(_serialize(F.joint_state(0, ['a'], [], []))) > 3  # more than rosbags accepts
    with BagWriter(tmp_path / 'empty') as bag:
        bag.write_raw('/joint_states', T0, empty)
    with Reader(tmp_path / 'empty') as reader:
        assert bytes(next(iter(reader.messages()))[2]) == empty  # written untouched
    contents = read_bag(tmp_path / 'empty')
    assert contents.joint_names == ('a',) and contents['/joint_states']['position'].shape == (1, 0)

    with BagWriter(tmp_path / 'bad') as bag:
        bag.write_raw('/joint_states', T0, empty[:10])
    with pytest.raises(RecordingError, match=r'/joint_states at 1000000000 ns in .*JointState'):
        read_bag(tmp_path / 'bad')


def test_arrays_that_change_shape_are_named(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'bag') as bag:
        bag.write('/velocity_controller/commands', T0, F.vector_msg(np.zeros(3)))
        bag.write('/velocity_controller/commands', T0 + DT, F.vector_msg(np.zeros(4)))
    with pytest.raises(RecordingError, match='/velocity_controller/commands: data changes shape'):
        read_bag(tmp_path / 'bag')


def test_type_hashes_match_rclpy() -> None:
    """The RIHS01 hashes in the bag are the ones Jazzy's rclpy advertises."""
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0))
    try:
        node = rclpy.create_node('pjm_recording_hash_check', context=context)
        try:
            for i, msgtype in enumerate(sorted({t.msgtype for t in TOPICS})):
                pkg, _, name = msgtype.split('/')
                topic = f'/pjm_recording_hash_check/t{i}'
                node.create_publisher(getattr(importlib.import_module(f'{pkg}.msg'), name), topic, 1)
                (info,) = node.get_publishers_info_by_topic(topic)
                assert str(info.topic_type_hash) == STORE.hash_rihs01(msgtype), msgtype
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


# --------------------------------------------------------------------------- fast serializers

_EDGE = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 5e-324, -1.7e308]))
_NAME = st.text(alphabet=st.characters(codec='utf-8', exclude_characters='\0'), max_size=40)
_STAMP = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)


def _floats_of(data: st.DataObject, n: int) -> np.ndarray:
    values = np.array(data.draw(st.lists(_EDGE, min_size=n, max_size=n)), dtype=np.float64)
    if n and data.draw(st.booleans()):  # a nan with a payload and the sign bit: every bit must survive
        values.view(np.uint64)[0] = np.uint64(0xFFF8_0000_DEAD_BEEF)
    return values


def _fast_equals_rosbags(fast: Any, fast_args: tuple[Any, ...], message: Any) -> None:
    assert fast(*fast_args) == serialize(message, fast.MSGTYPE)
    assert all(fast.exact.values()), 'a packer fell back to rosbags'


@_SETTINGS
@given(names=st.lists(_NAME, max_size=7), stamp=_STAMP, data=st.data())
def test_fast_joint_state_is_rosbags_bytes(names: list[str], stamp: int, data: st.DataObject) -> None:
    """Any names (empty, long, non-ASCII), empty or full arrays, -0.0, inf, nan payloads."""
    fast = JointStateSerializer()
    for _ in range(2):  # the first message checks the layout, the second uses it
        pos, vel = (_floats_of(data, data.draw(st.sampled_from([0, len(names), 3]))) for _ in range(2))
        _fast_equals_rosbags(fast, (stamp, names, pos, vel), F.joint_state(stamp, names, pos, vel))


@_SETTINGS
@given(frame=_NAME, stamp=_STAMP, data=st.data())
def test_fast_stamped_geometry_is_rosbags_bytes(frame: str, stamp: int, data: st.DataObject) -> None:
    point, vector = PointStampedSerializer(), Vector3StampedSerializer()
    pose, clock = PoseStampedSerializer(), ClockSerializer()
    for _ in range(2):
        xyz, quat = _floats_of(data, 3), _floats_of(data, 4)
        as_given = data.draw(st.sampled_from([np.asarray, tuple, list]))
        _fast_equals_rosbags(point, (stamp, frame, as_given(xyz)), F.point_stamped(stamp, frame, xyz))
        _fast_equals_rosbags(vector, (stamp, frame, as_given(xyz)), F.vector3_stamped(stamp, frame, xyz))
        _fast_equals_rosbags(pose, (stamp, frame, as_given(xyz), as_given(quat)),
                             F.pose_stamped(stamp, frame, xyz, quat))
        _fast_equals_rosbags(clock, (stamp,), F.clock(stamp))


@_SETTINGS
@given(rows=st.integers(0, 4), cols=st.integers(0, 9), data=st.data())
def test_fast_multiarrays_are_rosbags_bytes(rows: int, cols: int, data: st.DataObject) -> None:
    """Vectors (any length, from arrays, tuples or 2-D arrays: flattened) and matrices (also
    transposed, i.e. not C-contiguous, and from nested lists)."""
    vector, matrix = VectorSerializer(), MatrixSerializer()
    for _ in range(2):
        m = _floats_of(data, rows * cols).reshape(rows, cols)
        _fast_equals_rosbags(vector, (m,), F.vector_msg(m))
        _fast_equals_rosbags(vector, (tuple(m[0]) if rows else (),), F.vector_msg(tuple(m[0]) if rows else ()))
        _fast_equals_rosbags(matrix, (m,), F.matrix_msg(m))
        _fast_equals_rosbags(matrix, (m.T,), F.matrix_msg(m.T))
        if rows:
            _fast_equals_rosbags(matrix, (m.tolist(),), F.matrix_msg(m))


def test_fast_matrix_refuses_what_the_factory_refuses() -> None:
    with pytest.raises(RecordingError, match=r'give a 2-D array, got shape \(3,\)'):
        MatrixSerializer()(np.zeros(3))


def test_a_packer_refuses_values_of_another_length_than_its_layout() -> None:
    point = PointStampedSerializer()
    point(0, 'odom', np.zeros(3))
    with pytest.raises(RecordingError, match='wrong length'):
        point(0, 'odom', np.zeros(4))


def test_a_packer_that_disagrees_with_rosbags_falls_back_for_its_layout() -> None:
    """The one mechanism: a layout whose first message differs is served by rosbags from then on."""

    class Broken(VectorSerializer):
        def _compile(self, key: Any, lengths: tuple[int, ...]) -> Any:
            good = super()._compile(key, lengths)
            return (lambda stamp, runs: good(stamp, runs) + b'\0') if key == 2 else good  # one byte too many

    fast = Broken()
    for k in range(3):
        for n in (1, 2):
            values = np.arange(n, dtype=float) + k
            assert fast(values) == serialize(F.vector_msg(values), fast.MSGTYPE)
    assert fast.exact == {1: True, 2: False}


def _write_steps(path: Path, steps: list[list[tuple[str, bytes]]]) -> None:
    with BagWriter(path, custom_metadata={'pjm/test': 'yes'}) as bag:
        for k, messages in enumerate(steps):
            if k % 7 == 3:  # write_raw and write_step interleaved, as the recorder node and the core engine
                for name, data in messages:
                    bag.write_raw(name, T0 + k * DT, memoryview(data))
            else:
                bag.write_step(T0 + k * DT, messages)
        bag.write_step(T0 + len(steps) * DT, [])


def test_write_step_gives_the_file_write_raw_gives(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One state's messages in one write_step call make the same file, byte for byte, as write_raw
    of each (records, chunk cuts by size and by flush, indexes, statistics, metadata.yaml)."""
    rng = np.random.default_rng(11)
    steps = [[(topic, _serialize(msg)) for topic, (msg, _) in _build_all(k, T0 + k * DT).items()] for k in range(60)]
    big = F.vector_msg(rng.normal(size=70_000))  # 560 kB: chunks are cut by size too
    for k in (5, 6, 40):
        steps[k] += [('/pjm/excitation', _serialize(big)), ('/velocity_controller/commands', _serialize(big))]
    fast, slow = tmp_path / 'step' / 'bag', tmp_path / 'raw' / 'bag'  # the name is in the file
    _write_steps(fast, steps)
    monkeypatch.setattr(BagWriter, 'write_step',
                        lambda self, t, messages: [self.write_raw(n, t, d) for n, d in messages])
    _write_steps(slow, steps)
    for name in ('bag.mcap', 'metadata.yaml'):
        assert (fast / name).read_bytes() == (slow / name).read_bytes(), name
    with (fast / 'bag.mcap').open('rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 5  # cut by flushes
    assert any(c.uncompressed_size > 2**20 for c in summary.chunk_indexes)  # and by size, mid-step
    doubled = {'/pjm/excitation', '/velocity_controller/commands'}
    with Reader(fast) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {t: 60 + 3 * (t in doubled) for t in NAMES}
