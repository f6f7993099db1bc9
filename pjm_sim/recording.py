"""Recording and read-back of the interface topics, ROS-free: a thin layer over rosbags.

:class:`BagWriter` is a :class:`rosbags.rosbag2.Writer` (version 9, MCAP or sqlite3) with every
interface topic registered up front from the Jazzy typestore. The recorder node writes the bytes
of its raw subscriptions (:meth:`~BagWriter.write_raw`), the core engine each state's messages at
once (:meth:`~BagWriter.write_step`); for the same content both give the same value bytes.
:func:`read_bag` returns the arrays the analysis needs. Topics, layouts, QoS and the stamp rule are
:mod:`pjm_control.interface`'s; what a run's bag holds is in the README (`pjm run`).

Speed without a second source of bytes: :class:`MessageFactory` builds the typestore messages whose
rosbags CDR *is* the bag's content; the ``*Serializer`` classes (one mechanism,
:class:`_CheckedSerializer`) pack the same bytes straight from the numbers, one compiled layout per
set of strings and lengths, each layout checked against rosbags on its first message and served by
rosbags if it differs. Every message goes through rosbags'
``Writer.write`` (no writer internals are touched).

Durability (README, "How a run can fail"): the writer puts complete MCAP chunks (sqlite3: committed
transactions) on disk, fsynced, at least every :data:`FLUSH_PERIOD_NS` of bag time, and keeps the
custom metadata known so far in :data:`OPEN_METADATA_FILE` beside the storage file until it closes.
A bag left unclosed by a kill, crash or power loss is rewritten by :func:`recover_bag`.
"""

from __future__ import annotations

import functools
import os
import shutil
import sqlite3
import struct
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader
from numpy.typing import NDArray
from rosbags.interfaces import Connection as BagConnection
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Duration as Duration
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Point as Point
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__PointStamped as PointStamped
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Pose as Pose
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__PoseStamped as PoseStamped
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Quaternion as Quaternion
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Transform as GeoTransform
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__TransformStamped as TransformStamped
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Vector3 as Vector3
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Vector3Stamped as Vector3Stamped
from rosbags.typesys.stores.ros2_jazzy import rosgraph_msgs__msg__Clock as Clock
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__CompressedImage as CompressedImage
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__ColorRGBA as ColorRGBA
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as Float64MultiArray
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayDimension as MultiArrayDimension
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as MultiArrayLayout
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String
from rosbags.typesys.stores.ros2_jazzy import tf2_msgs__msg__TFMessage as TFMessage
from rosbags.typesys.stores.ros2_jazzy import visualization_msgs__msg__Marker as RosMarker
from rosbags.typesys.stores.ros2_jazzy import visualization_msgs__msg__MarkerArray as MarkerArray
from rosbags.typesys.stores.ros2_jazzy import visualization_msgs__msg__MeshFile as MeshFile

from pjm_control.interface import (
    JOINT_STATES,
    ROBOT_DESCRIPTION,
    TOPICS,
    VIEW_TOPICS,
    ArrayDim,
    QosSpec,
    layout_shape,
    matrix_layout,
    ns_to_time,
    time_to_ns,
    topic,
    vector_layout,
)
from pjm_sim.run_config import META_INTERRUPTED
from pjm_sim.visualization import MARKER_PATH, Marker, Transform

__all__ = [
    'FLUSH_PERIOD_NS',
    'META_RECOVERED_FROM',
    'OPEN_METADATA_FILE',
    'BagContents',
    'BagExistsError',
    'BagWriter',
    'ClockSerializer',
    'JointStateSerializer',
    'MarkerSerializer',
    'MatrixSerializer',
    'MessageFactory',
    'PointStampedSerializer',
    'PoseStampedSerializer',
    'RecordingError',
    'Recovery',
    'TfSerializer',
    'TopicSeries',
    'Vector3StampedSerializer',
    'VectorSerializer',
    'deserialize',
    'offered_qos',
    'read_bag',
    'read_robot_description',
    'recover_bag',
    'recovered_path',
    'serialize',
    'unclosed_storage',
]

FloatArray = NDArray[np.float64]
_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration as Jazzy writes it
FLUSH_PERIOD_NS = 500_000_000
"""Bag time after which the pending chunk is put on disk: a kill loses less than this plus one step."""
OPEN_METADATA_FILE = 'custom_data.open.yaml'
"""In an open bag: the custom metadata set so far, for :func:`recover_bag`; removed at close."""
META_RECOVERED_FROM = 'pjm/recovered_from'
"""Custom metadata of a recovered bag: the unclosed storage file it was rewritten from."""
_STORAGE_SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}


class RecordingError(Exception):
    """A bag cannot be written or read as asked."""


class BagExistsError(RecordingError, FileExistsError):
    """The bag path exists already: bags are never overwritten."""


@functools.cache
def _typestore() -> Typestore:
    """The Jazzy typestore (built once: it takes ~7 ms; nothing here registers types into it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def serialize(msg: object, msgtype: str) -> bytes:
    """Little-endian CDR of a typestore message, as :meth:`BagWriter.write` stores it (a node publishes
    these bytes as they are: the bag then holds the same bytes whichever engine recorded it)."""
    return bytes(_typestore().serialize_cdr(msg, msgtype, little_endian=True))


def offered_qos(spec: QosSpec) -> Qos:
    """The rosbag2 offered-QoS entry of a publisher with ``spec`` (keep-last, no deadline)."""
    reliability = QosReliability.RELIABLE if spec.reliable else QosReliability.BEST_EFFORT
    durability = QosDurability.TRANSIENT_LOCAL if spec.transient_local else QosDurability.VOLATILE
    return Qos(history=QosHistory.KEEP_LAST, depth=spec.depth, reliability=reliability,
               durability=durability, deadline=_INFINITE, lifespan=_INFINITE,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INFINITE,
               avoid_ros_namespace_conventions=False)


# --------------------------------------------------------------------------- messages

def _header(stamp_ns: int, frame_id: str) -> Header:
    sec, nanosec = ns_to_time(stamp_ns)
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=str(frame_id))


def _floats(values: object) -> FloatArray:
    """A C-contiguous 1-D float64 array: what rosbags serializes a ``float64[]`` from."""
    return np.ascontiguousarray(values, dtype=np.float64).reshape(-1)


def _multiarray(values: FloatArray, dims: tuple[ArrayDim, ...]) -> Float64MultiArray:
    layout = [MultiArrayDimension(label=d.label, size=d.size, stride=d.stride) for d in dims]
    return Float64MultiArray(layout=MultiArrayLayout(dim=layout, data_offset=0), data=_floats(values))


_MARKER_TYPES = {'sphere': RosMarker.SPHERE, 'line_strip': RosMarker.LINE_STRIP}


def _marker(header: Header, m: Marker) -> RosMarker:
    """One Marker (action ADD, id 0 in its namespace, lifetime 0 = until replaced)."""
    points = [Point(x=p[0], y=p[1], z=p[2]) for p in m.points]
    sphere = m.kind == 'sphere'
    position = points[0] if sphere else Point(x=0.0, y=0.0, z=0.0)
    return RosMarker(
        header=header, ns=m.ns, id=0, type=_MARKER_TYPES[m.kind], action=RosMarker.ADD,
        pose=Pose(position=position, orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=Vector3(x=m.scale, y=m.scale if sphere else 0.0, z=m.scale if sphere else 0.0),
        color=ColorRGBA(r=m.color[0], g=m.color[1], b=m.color[2], a=m.color[3]),
        lifetime=Duration(sec=0, nanosec=0), frame_locked=False, points=[] if sphere else points, colors=[],
        texture_resource='', texture=CompressedImage(header=_header(0, ''), format='', data=np.zeros(0, np.uint8)),
        uv_coordinates=[], text='', mesh_resource='', mesh_file=MeshFile(filename='', data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False)


class MessageFactory:
    """The interface messages as Jazzy typestore objects, for :meth:`BagWriter.write`.

    Stamps are nanoseconds (the stamp rule is :func:`pjm_control.interface.step_stamp_ns`).
    """

    @staticmethod
    def clock(stamp_ns: int) -> Clock:
        """``rosgraph_msgs/Clock`` at ``stamp_ns``."""
        sec, nanosec = ns_to_time(stamp_ns)
        return Clock(clock=Time(sec=sec, nanosec=nanosec))

    @staticmethod
    def joint_state(stamp_ns: int, names: Iterable[str], position: object, velocity: object) -> JointState:
        """``sensor_msgs/JointState`` with positions and velocities, no efforts."""
        return JointState(header=_header(stamp_ns, ''), name=[str(n) for n in names],
                          position=_floats(position), velocity=_floats(velocity), effort=_floats(()))

    @staticmethod
    def pose_stamped(stamp_ns: int, frame_id: str, position: object, orientation_xyzw: object) -> PoseStamped:
        """``geometry_msgs/PoseStamped`` from ``(x, y, z)`` and a quaternion ``(x, y, z, w)``."""
        p, q = _floats(position), _floats(orientation_xyzw)
        pose = Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
        return PoseStamped(header=_header(stamp_ns, frame_id), pose=pose)

    @staticmethod
    def point_stamped(stamp_ns: int, frame_id: str, xyz: object) -> PointStamped:
        """``geometry_msgs/PointStamped`` at ``(x, y, z)``."""
        p = _floats(xyz)
        return PointStamped(header=_header(stamp_ns, frame_id), point=Point(x=float(p[0]), y=float(p[1]),
                                                                            z=float(p[2])))

    @staticmethod
    def vector3_stamped(stamp_ns: int, frame_id: str, xyz: object) -> Vector3Stamped:
        """``geometry_msgs/Vector3Stamped`` of ``(x, y, z)``."""
        v = _floats(xyz)
        return Vector3Stamped(header=_header(stamp_ns, frame_id),
                              vector=Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])))

    @staticmethod
    def vector_msg(values: object) -> Float64MultiArray:
        """``std_msgs/Float64MultiArray`` of a vector, :func:`~pjm_control.interface.vector_layout`."""
        data = _floats(values)
        return _multiarray(data, vector_layout(data.shape[0]))

    @staticmethod
    def matrix_msg(matrix: object) -> Float64MultiArray:
        """``std_msgs/Float64MultiArray`` of a matrix, row-major, :func:`~pjm_control.interface.matrix_layout`."""
        m = np.asarray(matrix, dtype=np.float64)
        if m.ndim != 2:
            raise RecordingError(f'matrix_msg: give a 2-D array, got shape {m.shape}')
        return _multiarray(m, matrix_layout(*m.shape))

    @staticmethod
    def string(text: str) -> String:
        """``std_msgs/String`` (/robot_description)."""
        return String(data=str(text))

    @staticmethod
    def description_bytes(text: str) -> bytes:
        """The CDR bytes of /robot_description carrying ``text`` (published and recorded alike)."""
        return serialize(MessageFactory.string(text), topic(ROBOT_DESCRIPTION).msgtype)

    @staticmethod
    def tf_message(stamp_ns: int, transforms: Iterable[Transform]) -> TFMessage:
        """``tf2_msgs/TFMessage`` of :class:`~pjm_sim.visualization.Transform` s, all stamped ``stamp_ns``."""
        sec, nanosec = ns_to_time(stamp_ns)
        return TFMessage(transforms=[TransformStamped(
            header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=t.parent), child_frame_id=t.child,
            transform=GeoTransform(translation=Vector3(x=t.translation[0], y=t.translation[1], z=t.translation[2]),
                                   rotation=Quaternion(x=t.rotation[0], y=t.rotation[1], z=t.rotation[2],
                                                       w=t.rotation[3])))
            for t in transforms])

    @staticmethod
    def marker_array(stamp_ns: int, frame_id: str, markers: Iterable[Marker]) -> MarkerArray:
        """``visualization_msgs/MarkerArray`` of :class:`~pjm_sim.visualization.Marker` s (id 0 in each ns)."""
        header = _header(stamp_ns, frame_id)
        items: list[Any] = [_marker(header, m) for m in markers]
        return MarkerArray(markers=items)


# --------------------------------------------------------------------------- fast CDR

_NS_PER_S = 1_000_000_000
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: sec, nanosec
_XYZ = struct.Struct('<3d')
_POSE = struct.Struct('<7d')


def _f64(values: FloatArray) -> bytes:
    """The float64 bytes of an array as CDR (little-endian) holds them, every bit kept (-0.0, nan)."""
    return values.astype('<f8', copy=False).tobytes()


class _Cdr:
    """A little-endian CDR (XCDR1, as ROS 2 writes it) byte builder: align, primitives, strings.

    Alignment counts from the end of the 4-byte encapsulation header. A :meth:`slot` leaves room
    for bytes that change from message to message; :meth:`pieces` gives the constant bytes around
    the slots (a template of a fixed layout).
    """

    def __init__(self) -> None:
        self.parts: list[bytes] = [b'\x00\x01\x00\x00']
        self.offset = 0  # bytes after the encapsulation header
        self._slots: list[int] = []  # indices into parts of the slots

    def _put(self, size: int, data: bytes) -> None:
        pad = -self.offset % size
        self.parts.append(b'\x00' * pad + data)
        self.offset += pad + len(data)

    def pack(self, fmt: str, *values: Any) -> None:
        """Values of one struct format whose items share one alignment (that of its last letter)."""
        self._put(struct.calcsize('<' + fmt[-1]), struct.pack('<' + fmt, *values))

    def string(self, text: str) -> None:
        data = text.encode() + b'\0'
        self.pack('I', len(data))
        self._put(1, data)

    def points(self, points: tuple[tuple[float, float, float], ...], data: bytes | None = None) -> None:
        """A ``geometry_msgs/Point[]``; ``data``: its float64 bytes if known already."""
        self.pack('I', len(points))
        if points:
            self._put(8, data if data is not None else np.asarray(points, dtype='<f8').tobytes())

    def slot(self, align: int, size: int) -> None:
        """Room for ``size`` bytes aligned to ``align``, filled per message (not aligned if ``size``
        is 0: rosbags does not align an empty sequence; the slot then takes ``b''``)."""
        if size:
            self._put(align, b'')
        self._slots.append(len(self.parts))
        self.parts.append(b'')
        self.offset += size

    def floats(self, n: int) -> None:
        """A ``float64[]`` of ``n`` values: its length, then a slot for the values."""
        self.pack('I', n)
        self.slot(8, 8 * n)

    def join(self) -> bytes:
        """The message's bytes."""
        return b''.join(self.parts)

    def pieces(self) -> tuple[bytes, ...]:
        """The constant bytes before, between and after the slots (one more than there are slots)."""
        bounds = [-1, *self._slots, len(self.parts)]
        return tuple(b''.join(self.parts[a + 1:b]) for a, b in zip(bounds, bounds[1:]))


class _CheckedSerializer:
    """Base of the hand-written CDR serializers, the one mechanism behind all of them.

    A subclass compiles one packer per message layout (a key: the strings and lengths that fix
    where every byte goes) and names the :class:`MessageFactory` method of the same message. The
    first message of each layout is encoded both ways and compared: equal, the packer serves that
    layout from then on; different, rosbags' serializer does (so the bytes are always those of
    :func:`serialize` of the factory's message). The tests compare them on every message too.
    """

    MSGTYPE = ''

    def __init__(self) -> None:
        self._packers: dict[object, Callable[..., bytes]] = {}

    def _packer(self, key: object, *args: Any) -> Callable[..., bytes]:
        """The packer of ``key``'s layout, checked on ``args`` (the message about to be packed) when new."""
        pack = self._packers.get(key)
        if pack is None:
            fast = self._compile(key)
            if fast(*args) == serialize(self._message(*args), self.MSGTYPE):
                pack = fast
            else:
                pack = self._fallback
            self._packers[key] = pack
        return pack

    def _fallback(self, *args: Any) -> bytes:
        return serialize(self._message(*args), self.MSGTYPE)

    def _compile(self, key: Any) -> Callable[..., bytes]:
        raise NotImplementedError

    def _message(self, *args: Any) -> object:
        raise NotImplementedError

    @property
    def exact(self) -> dict[object, bool]:
        """Layout key -> whether its packer is the fast one (False: it fell back to rosbags)."""
        return {key: pack != self._fallback for key, pack in self._packers.items()}


def _stamped(frame_id: str) -> _Cdr:
    """A message that starts with a ``std_msgs/Header``: a slot for the stamp, then ``frame_id``."""
    out = _Cdr()
    out.slot(4, 8)
    out.string(frame_id)
    return out


class ClockSerializer(_CheckedSerializer):
    """``rosgraph_msgs/Clock`` (:meth:`MessageFactory.clock`) as CDR bytes."""

    MSGTYPE = 'rosgraph_msgs/msg/Clock'

    def __call__(self, stamp_ns: int) -> bytes:
        """The CDR of the clock at ``stamp_ns``."""
        return self._packer(None, stamp_ns)(stamp_ns)

    def _compile(self, key: None) -> Callable[[int], bytes]:
        out = _Cdr()
        out.slot(4, 8)
        head, tail = out.pieces()

        def pack(stamp_ns: int) -> bytes:
            return head + _STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)) + tail
        return pack

    def _message(self, stamp_ns: int) -> object:
        return MessageFactory.clock(stamp_ns)


class JointStateSerializer(_CheckedSerializer):
    """``sensor_msgs/JointState`` (:meth:`MessageFactory.joint_state`) as CDR bytes."""

    MSGTYPE = 'sensor_msgs/msg/JointState'

    def __call__(self, stamp_ns: int, names: Iterable[str], position: object, velocity: object) -> bytes:
        """The CDR of a joint state with positions and velocities, no efforts."""
        args = (stamp_ns, tuple(names), _floats(position), _floats(velocity))
        return self._packer((args[1], args[2].shape[0], args[3].shape[0]), *args)(*args)

    def _compile(self, key: tuple[tuple[str, ...], int, int]) -> Callable[..., bytes]:
        names, n_pos, n_vel = key
        out = _stamped('')
        out.pack('I', len(names))
        for name in names:
            out.string(name)
        out.floats(n_pos)
        out.floats(n_vel)
        out.pack('I', 0)  # effort
        head, c1, c2, tail = out.pieces()
        join = b''.join

        def pack(stamp_ns: int, names: object, pos: FloatArray, vel: FloatArray) -> bytes:
            return join((head, _STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)), c1, _f64(pos), c2, _f64(vel), tail))
        return pack

    def _message(self, stamp_ns: int, names: tuple[str, ...], pos: FloatArray, vel: FloatArray) -> object:
        return MessageFactory.joint_state(stamp_ns, names, pos, vel)


class PoseStampedSerializer(_CheckedSerializer):
    """``geometry_msgs/PoseStamped`` (:meth:`MessageFactory.pose_stamped`) as CDR bytes."""

    MSGTYPE = 'geometry_msgs/msg/PoseStamped'

    def __call__(self, stamp_ns: int, frame_id: str, position: object, orientation_xyzw: object) -> bytes:
        """The CDR of the pose ``(x, y, z)``, ``(x, y, z, w)`` (exactly three and four values)."""
        return self._packer(frame_id, stamp_ns, frame_id, position, orientation_xyzw)(
            stamp_ns, frame_id, position, orientation_xyzw)

    def _compile(self, key: str) -> Callable[..., bytes]:
        out = _stamped(key)
        out.slot(8, _POSE.size)
        head, c1, tail = out.pieces()

        def pack(stamp_ns: int, frame_id: str, position: Any, orientation: Any) -> bytes:
            return b''.join((head, _STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)), c1,
                             _POSE.pack(*position, *orientation), tail))
        return pack

    def _message(self, stamp_ns: int, frame_id: str, position: object, orientation: object) -> object:
        return MessageFactory.pose_stamped(stamp_ns, frame_id, position, orientation)


class _XyzStampedSerializer(_CheckedSerializer):
    """A header and three float64 (``PointStamped``, ``Vector3Stamped``): one layout per frame."""

    def __call__(self, stamp_ns: int, frame_id: str, xyz: object) -> bytes:
        """The CDR of the message of ``(x, y, z)`` (exactly three values) in ``frame_id`` at ``stamp_ns``."""
        return self._packer(frame_id, stamp_ns, frame_id, xyz)(stamp_ns, frame_id, xyz)

    def _compile(self, key: str) -> Callable[..., bytes]:
        out = _stamped(key)
        out.slot(8, _XYZ.size)
        head, c1, tail = out.pieces()

        def pack(stamp_ns: int, frame_id: str, xyz: Any) -> bytes:
            return b''.join((head, _STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)), c1, _XYZ.pack(*xyz), tail))
        return pack


class PointStampedSerializer(_XyzStampedSerializer):
    """``geometry_msgs/PointStamped`` (:meth:`MessageFactory.point_stamped`) as CDR bytes."""

    MSGTYPE = 'geometry_msgs/msg/PointStamped'

    def _message(self, stamp_ns: int, frame_id: str, xyz: object) -> object:
        return MessageFactory.point_stamped(stamp_ns, frame_id, xyz)


class Vector3StampedSerializer(_XyzStampedSerializer):
    """``geometry_msgs/Vector3Stamped`` (:meth:`MessageFactory.vector3_stamped`) as CDR bytes."""

    MSGTYPE = 'geometry_msgs/msg/Vector3Stamped'

    def _message(self, stamp_ns: int, frame_id: str, xyz: object) -> object:
        return MessageFactory.vector3_stamped(stamp_ns, frame_id, xyz)


def _multiarray_head(dims: tuple[ArrayDim, ...], n: int) -> bytes:
    """The constant bytes of a ``std_msgs/Float64MultiArray`` of ``n`` values: all but the values."""
    out = _Cdr()
    out.pack('I', len(dims))
    for d in dims:
        out.string(d.label)
        out.pack('II', d.size, d.stride)
    out.pack('I', 0)  # data_offset
    out.floats(n)
    head, _ = out.pieces()  # the values end the message
    return head


class VectorSerializer(_CheckedSerializer):
    """``std_msgs/Float64MultiArray`` of a vector (:meth:`MessageFactory.vector_msg`) as CDR bytes."""

    MSGTYPE = 'std_msgs/msg/Float64MultiArray'

    def __call__(self, values: object) -> bytes:
        """The CDR of the vector of ``values`` (flattened)."""
        data = _floats(values)
        return self._packer(data.shape[0], data)(data)

    def _compile(self, key: int) -> Callable[[FloatArray], bytes]:
        head = _multiarray_head(vector_layout(key), key)
        return lambda data: head + _f64(data)

    def _message(self, data: FloatArray) -> object:
        return MessageFactory.vector_msg(data)


class MatrixSerializer(_CheckedSerializer):
    """``std_msgs/Float64MultiArray`` of a matrix, row-major (:meth:`MessageFactory.matrix_msg`), as CDR bytes."""

    MSGTYPE = 'std_msgs/msg/Float64MultiArray'

    def __call__(self, matrix: object) -> bytes:
        """The CDR of the 2-D ``matrix``.

        Raises:
            RecordingError: ``matrix`` is not 2-D.
        """
        m = np.asarray(matrix, dtype=np.float64)
        return self._packer(m.shape, m)(m)

    def _compile(self, key: tuple[int, ...]) -> Callable[[FloatArray], bytes]:
        if len(key) != 2:
            raise RecordingError(f'matrix_msg: give a 2-D array, got shape {key}')
        head = _multiarray_head(matrix_layout(*key), key[0] * key[1])
        return lambda m: head + _f64(m)  # tobytes() is row-major

    def _message(self, m: FloatArray) -> object:
        return MessageFactory.matrix_msg(m)


class TfSerializer(_CheckedSerializer):
    """CDR bytes of /tf messages (:meth:`MessageFactory.tf_message`), fast: one ``struct.pack`` per message.

    The frames (parent, child) of every message are fixed by the robot, so the CDR layout is too
    (one layout per sequence of frames). It costs ~5 us per message against ~60 us through the
    typestore, at every state of a run.
    """

    MSGTYPE = 'tf2_msgs/msg/TFMessage'

    def __call__(self, stamp_ns: int, transforms: Iterable[Transform]) -> bytes:
        """The CDR of ``tf2_msgs/TFMessage`` of ``transforms``, all stamped ``stamp_ns``."""
        transforms = list(transforms)
        return self._packer(tuple((t.parent, t.child) for t in transforms), stamp_ns, transforms)(
            stamp_ns, transforms)

    def _compile(self, key: tuple[tuple[str, str], ...]) -> Callable[..., bytes]:
        fmt, offset = ['<4sI'], 4  # encapsulation header; the sequence length

        def align(n: int) -> None:
            nonlocal offset
            pad = -offset % n
            if pad:
                fmt.append(f'{pad}x')
            offset += pad

        strings: list[bytes] = []
        for parent, child in key:
            align(4)
            fmt.append('iI')
            offset += 8
            for name in (parent, child):
                data = name.encode() + b'\0'
                align(4)
                fmt.append(f'I{len(data)}s')
                offset += 4 + len(data)
                strings.append(data)
            align(8)
            fmt.append('7d')
            offset += 56
        packer = struct.Struct(''.join(fmt))
        pairs = [(len(p), p, len(c), c) for p, c in zip(strings[::2], strings[1::2])]

        def pack(stamp_ns: int, transforms: list[Transform]) -> bytes:
            sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
            values: list[object] = [b'\x00\x01\x00\x00', len(transforms)]
            for t, pair in zip(transforms, pairs):
                values += [sec, nanosec, *pair, *t.translation, *t.rotation]
            return packer.pack(*values)
        return pack

    def _message(self, stamp_ns: int, transforms: list[Transform]) -> object:
        return MessageFactory.tf_message(stamp_ns, transforms)


class MarkerSerializer(_CheckedSerializer):
    """CDR bytes of /pjm/markers (:meth:`MessageFactory.marker_array`), ~10x faster than the typestore
    for long lines. Its packer builds any layout, so only the first message of a run is checked."""

    MSGTYPE = 'visualization_msgs/msg/MarkerArray'

    def __init__(self) -> None:
        super().__init__()
        self._line: tuple[object, bytes] = ((), b'')  # the last line seen twice (the planned path) and its bytes

    def __call__(self, stamp_ns: int, frame_id: str, markers: Iterable[Marker]) -> bytes:
        """The CDR of ``visualization_msgs/MarkerArray`` of ``markers``."""
        markers = list(markers)
        return self._packer(None, stamp_ns, frame_id, markers)(stamp_ns, frame_id, markers)

    def _compile(self, key: None) -> Callable[..., bytes]:
        return self._pack

    def _message(self, stamp_ns: int, frame_id: str, markers: list[Marker]) -> object:
        return MessageFactory.marker_array(stamp_ns, frame_id, markers)

    def _line_bytes(self, points: tuple[tuple[float, float, float], ...]) -> bytes | None:
        if self._line[0] is points:
            return self._line[1]
        if len(points) > 1:
            self._line = (points, np.asarray(points, dtype='<f8').tobytes())
            return self._line[1]
        return None

    def _pack(self, stamp_ns: int, frame_id: str, markers: list[Marker]) -> bytes:
        sec, nanosec = ns_to_time(stamp_ns)
        out = _Cdr()
        out.pack('I', len(markers))
        for m in markers:
            sphere = m.kind == 'sphere'
            out.pack('iI', sec, nanosec)
            out.string(frame_id)
            out.string(m.ns)
            out.pack('iii', 0, _MARKER_TYPES[m.kind], RosMarker.ADD)
            position = m.points[0] if sphere else (0.0, 0.0, 0.0)
            out.pack('10d', *position, 0.0, 0.0, 0.0, 1.0, m.scale, m.scale if sphere else 0.0,
                     m.scale if sphere else 0.0)
            out.pack('4f', *m.color)
            out.pack('iI', 0, 0)
            out.pack('?', False)
            path = not sphere and m.ns == MARKER_PATH
            out.points(() if sphere else m.points, self._line_bytes(m.points) if path else None)
            out.pack('I', 0)  # colors
            out.string('')  # texture_resource
            out.pack('iI', 0, 0)  # texture: CompressedImage header, format, data
            out.string('')
            out.string('')
            out.pack('I', 0)
            out.pack('I', 0)  # uv_coordinates
            out.string('')  # text
            out.string('')  # mesh_resource
            out.string('')  # mesh_file: filename, data
            out.pack('I', 0)
            out.pack('?', False)
        return out.join()


# --------------------------------------------------------------------------- writing

class BagWriter:
    """One new rosbag2 bag (version 9), open from construction until :meth:`close` or the ``with`` exit.

    Args:
        path: Bag directory to create; it must not exist (missing parents are created).
        topics: Interface topic names to register (default: all of :data:`~pjm_control.interface.TOPICS`;
            the viewer topics, :data:`~pjm_control.interface.VIEW_TOPICS`, when named).
        storage: ``'mcap'`` (Jazzy's default) or ``'sqlite3'``.
        custom_metadata: Initial rosbag2 ``custom_data``; more with :meth:`set_custom_metadata`.

    Raises:
        BagExistsError: ``path`` exists (nothing is touched).
        RecordingError: an unknown topic or storage.
    """

    def __init__(self, path: str | Path, *, topics: Iterable[str] | None = None, storage: str = 'mcap',
                 custom_metadata: Mapping[str, str] | None = None) -> None:
        self.path = Path(path)
        plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise RecordingError(f"storage {storage!r}: use 'mcap' or 'sqlite3'")
        try:
            specs = [topic(name) for name in (topics if topics is not None else [t.name for t in TOPICS])]
        except KeyError as exc:
            raise RecordingError(f'topics: {exc.args[0]}') from None
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=plugins[storage])
        except WriterError:
            raise BagExistsError(self._exists()) from None
        self._closed = False
        self._open = False
        self._pending = 0  # messages not yet on disk
        self._chunk_start: int | None = None  # bag time of the first of them
        self._flushed = False
        for key, value in (custom_metadata or {}).items():
            self.set_custom_metadata(key, value)
        try:
            self._writer.open()
        except WriterError:  # the path appeared meanwhile
            raise BagExistsError(self._exists()) from None
        self._open = True
        self._store = _typestore()
        self._connections = {t.name: self._writer.add_connection(t.name, t.msgtype, typestore=self._store,
                                                                 offered_qos_profiles=[offered_qos(t.qos)])
                             for t in specs}
        self._counts = dict.fromkeys(self._connections, 0)
        self._save_open_metadata()

    def _exists(self) -> str:
        return (f'bag path {str(self.path)!r} exists already and bags are never overwritten: '
                f'choose a new path or delete the old bag')

    @property
    def message_count(self) -> dict[str, int]:
        """Messages written so far, per registered topic (a copy)."""
        return dict(self._counts)

    def set_custom_metadata(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry; it is written when the bag closes.

        Raises:
            RecordingError: ``value`` is not a string, or the bag is closed.
        """
        if self._closed:
            raise RecordingError(f'custom metadata {key!r}: bag {str(self.path)!r} is closed; set it before')
        try:
            self._writer.set_custom_data(key, value)
        except WriterError:
            raise RecordingError(f'custom metadata {key!r}: the value must be a string, got '
                                 f'{type(value).__name__}; convert it first (e.g. json.dumps)') from None
        if self._open:
            self._save_open_metadata()

    def _save_open_metadata(self) -> None:
        """Write the custom metadata so far beside the storage file, atomically and fsynced."""
        target = self.path / OPEN_METADATA_FILE
        tmp = target.with_suffix('.tmp')
        with tmp.open('w', encoding='utf-8') as f:
            yaml.safe_dump(dict(self._writer.custom_data), f, default_flow_style=False, allow_unicode=True)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(target)
        _fsync_dir(self.path)

    def write_raw(self, topic_name: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write CDR bytes (encapsulation header included) as they are, e.g. from a raw subscription."""
        self._append(int(timestamp_ns), [(self._connection(topic_name), topic_name, data)])

    def write(self, topic_name: str, timestamp_ns: int, msg: object) -> None:
        """Serialize a typestore message (:class:`MessageFactory`) as little-endian CDR and write it."""
        connection = self._connection(topic_name)
        data = self._store.serialize_cdr(msg, connection.msgtype, little_endian=True)
        self._append(int(timestamp_ns), [(connection, topic_name, data)])

    def write_step(self, timestamp_ns: int, messages: Iterable[tuple[str, bytes | memoryview]]) -> None:
        """Write ``(topic, CDR bytes)`` pairs at one bag time, in order: the bag is the one
        :meth:`write_raw` of each would give, for less per message (one state of the core engine)."""
        connection = self._connection
        self._append(int(timestamp_ns), [(connection(name), name, data) for name, data in messages])

    def _append(self, timestamp: int, items: list[tuple[BagConnection, str, bytes | memoryview]]) -> None:
        """Write messages of one bag time; first flush the pending ones when a new bag time begins
        after the first one, or :data:`FLUSH_PERIOD_NS` after the oldest pending one (so whole steps
        stay together)."""
        if not items:
            return
        start = self._chunk_start
        if start is not None and timestamp != start and (not self._flushed or
                                                          timestamp - start >= FLUSH_PERIOD_NS):
            self.flush()
        if self._chunk_start is None:
            self._chunk_start = timestamp
        write = self._writer.write
        for connection, _, data in items:
            write(connection, timestamp, data)
        counts = self._counts
        for _, name, _ in items:
            counts[name] += 1
        self._pending += len(items)

    def flush(self) -> None:
        """Put every message written so far on disk, fsynced: MCAP closes its pending chunk, sqlite3
        commits. Called by the writer itself (see :data:`FLUSH_PERIOD_NS`); a node may also call it on
        a wall timer. A no-op when nothing is pending or the bag is closed."""
        if self._closed or not self._pending:
            return
        storage = self._writer.storage
        if isinstance(storage, McapWriter):
            storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        elif isinstance(storage, Sqlite3Writer):
            storage.conn.commit()  # sqlite's default synchronous=FULL syncs the commit
        if not self._flushed:
            _fsync_dir(self.path)  # the storage file's directory entry
        self._flushed = True
        self._pending = 0
        self._chunk_start = None

    def _connection(self, topic_name: str) -> BagConnection:
        if self._closed:
            raise RecordingError(f'{topic_name}: bag {str(self.path)!r} is closed')
        try:
            return self._connections[topic_name]
        except KeyError:
            raise RecordingError(f'{topic_name!r} is not registered in bag {str(self.path)!r}; give it in '
                                 f'topics= (registered: {", ".join(self._connections)})') from None

    def close(self) -> None:
        """Write ``metadata.yaml`` (counts, custom metadata) and close the storage; idempotent."""
        if not self._closed:
            self._closed = True
            self._writer.close()
            (self.path / OPEN_METADATA_FILE).unlink(missing_ok=True)

    def __enter__(self) -> BagWriter:
        """The open writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag, also when an exception (or Ctrl-C) is propagating."""
        self.close()


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# --------------------------------------------------------------------------- reading

@dataclass(frozen=True)
class TopicSeries:
    """One topic's messages as arrays, message axis first.

    Attributes:
        topic: The topic name.
        stamps_ns: int64 ``(N,)``: the header stamp, or the bag timestamp for unstamped topics.
        arrays: Float64 arrays by name: ``position``/``velocity`` ``(N, n)`` (JointState); ``xyz``
            ``(N, 3)`` (point, vector, pose position); ``data`` ``(N, n)`` or ``(N, rows, cols)``
            (Float64MultiArray, by its layout); none for Clock.
    """

    topic: str
    stamps_ns: NDArray[np.int64]
    arrays: dict[str, FloatArray]

    def __len__(self) -> int:
        """The number of messages."""
        return int(self.stamps_ns.shape[0])

    def __getitem__(self, name: str) -> FloatArray:
        """The array called ``name``."""
        try:
            return self.arrays[name]
        except KeyError:
            raise RecordingError(f'{self.topic} has no array {name!r}; it has: {", ".join(self.arrays) or "none"}'
                                 ) from None

    def head(self, n: int) -> TopicSeries:
        """The first ``n`` messages."""
        return TopicSeries(self.topic, self.stamps_ns[:n], {k: v[:n] for k, v in self.arrays.items()})


def _xyz(p: Any) -> tuple[float, float, float]:
    return (p.x, p.y, p.z)


def _shaped(msg: Any) -> FloatArray:
    return np.asarray(msg.data).reshape(layout_shape(list(msg.layout.dim), len(msg.data)))


_ARRAYS: dict[str, dict[str, Callable[[Any], Any]]] = {
    'rosgraph_msgs/msg/Clock': {},
    'sensor_msgs/msg/JointState': {'position': lambda m: m.position, 'velocity': lambda m: m.velocity},
    'geometry_msgs/msg/PoseStamped': {'xyz': lambda m: _xyz(m.pose.position)},
    'geometry_msgs/msg/PointStamped': {'xyz': lambda m: _xyz(m.point)},
    'geometry_msgs/msg/Vector3Stamped': {'xyz': lambda m: _xyz(m.vector)},
    'std_msgs/msg/Float64MultiArray': {'data': _shaped},
}
"""What :func:`read_bag` takes from each interface message type."""


@dataclass(frozen=True)
class BagContents:
    """The interface topics of a bag as arrays (see :func:`read_bag`).

    Attributes:
        path: The bag that was read.
        custom_metadata: rosbag2 ``custom_data``.
        topics: Interface topic -> series, for every interface topic in the bag (empty ones too).
        joint_names: The names of the first /joint_states message (empty if there is none).
    """

    path: Path
    custom_metadata: dict[str, str]
    topics: dict[str, TopicSeries]
    joint_names: tuple[str, ...]

    @property
    def message_count(self) -> dict[str, int]:
        """Messages per topic."""
        return {name: len(series) for name, series in self.topics.items()}

    def __getitem__(self, topic_name: str) -> TopicSeries:
        """The series of ``topic_name``."""
        try:
            return self.topics[topic_name]
        except KeyError:
            raise RecordingError(f'bag {str(self.path)!r} has no topic {topic_name!r}; it has: '
                                 f'{", ".join(self.topics) or "none"}') from None

    def __contains__(self, topic_name: object) -> bool:
        """Whether the bag has ``topic_name``."""
        return topic_name in self.topics


def deserialize(raw: bytes | memoryview, msgtype: str) -> Any:
    """A typestore message from CDR bytes as a subscription hands them over (see :func:`_deserialize`).

    Raises:
        RecordingError: the bytes do not decode as ``msgtype``.
    """
    return _deserialize(_typestore(), raw, msgtype)


def _deserialize(store: Typestore, raw: bytes | memoryview, msgtype: str) -> Any:
    """Decode CDR as ROS does, ignoring trailing bytes.

    rclpy/Fast-DDS buffers may end in more slack than the 3 bytes ``deserialize_cdr`` accepts. A
    buffer cut by whole 4-byte words still decodes to the same message until the cut reaches the
    message (every read is bounds-checked and fails then), so the longest cut that decodes is it.
    """
    view = memoryview(raw)
    first: SerdeError | None = None
    for end in range(len(view), 3, -4):
        try:
            return store.deserialize_cdr(view[:end], msgtype)
        except SerdeError as exc:
            first = first or exc
    raise RecordingError(f'cannot decode a {msgtype}: {first}')


def _series(msgtype: str, stamps: list[int], messages: list[Any], topic_name: str) -> TopicSeries:
    arrays = {}
    for name, get in _ARRAYS[msgtype].items():
        try:
            rows = [get(m) for m in messages]
        except ValueError as exc:  # a layout that is not the interface's
            raise RecordingError(f'{topic_name}: {exc}') from None
        if len({np.shape(r) for r in rows}) > 1:
            raise RecordingError(f'{topic_name}: {name} changes shape between messages; read it with rosbags')
        arrays[name] = np.array(rows, dtype=np.float64)
    return TopicSeries(topic_name, np.array(stamps, dtype=np.int64), arrays)


def _interface_connections(reader: Reader) -> list[BagConnection]:
    connections = [c for c in reader.connections if c.topic in {t.name for t in TOPICS}]
    for c in connections:
        if c.msgtype != topic(c.topic).msgtype:
            raise RecordingError(f'{c.topic} is a {c.msgtype} in {str(reader.path)!r}; the interface has '
                                 f'{topic(c.topic).msgtype}')
    return connections


def read_bag(path: str | Path) -> BagContents:
    """Read the interface topics of a rosbag2 bag (MCAP or sqlite3, recorded by either engine).

    Other topics are ignored.

    Raises:
        RecordingError: No bag at ``path``, an unreadable bag, an interface topic of another type,
            or a message that does not decode (or whose array layout is not the interface's).
    """
    bag_path = Path(path)
    _check_closed(bag_path)
    store = _typestore()
    try:
        with Reader(bag_path) as reader:
            connections = _interface_connections(reader)
            stamps: dict[str, list[int]] = {c.topic: [] for c in connections}
            messages: dict[str, list[Any]] = {c.topic: [] for c in connections}
            for conn, timestamp, raw in (reader.messages(connections=connections) if connections else ()):
                try:
                    msg = _deserialize(store, raw, conn.msgtype)
                except RecordingError as exc:
                    raise RecordingError(f'{conn.topic} at {timestamp} ns in {str(bag_path)!r}: {exc}') from None
                stamp = msg.header.stamp if topic(conn.topic).stamped else None
                stamps[conn.topic].append(timestamp if stamp is None else time_to_ns(stamp.sec, stamp.nanosec))
                messages[conn.topic].append(msg)
            custom = dict(reader.storage.metadata.custom or {})
    except (ReaderError, OSError) as exc:
        raise RecordingError(f'cannot read bag {str(bag_path)!r}: {exc}; its storage file is damaged or was '
                             f'changed after the bag closed: record the run again') from None
    joint_states = messages.get(JOINT_STATES) or []
    topics = {c.topic: _series(c.msgtype, stamps[c.topic], messages[c.topic], c.topic) for c in connections}
    return BagContents(bag_path, custom, topics, tuple(joint_states[0].name) if joint_states else ())


def read_robot_description(path: str | Path) -> str | None:
    """The first /robot_description of a closed bag (None if it has none).

    Raises:
        RecordingError: as :func:`read_bag`.
    """
    bag_path = Path(path)
    _check_closed(bag_path)
    store = _typestore()
    try:
        with Reader(bag_path) as reader:
            connections = [c for c in reader.connections if c.topic == ROBOT_DESCRIPTION]
            for conn, _, raw in (reader.messages(connections=connections) if connections else ()):
                return str(_deserialize(store, raw, conn.msgtype).data)
    except (ReaderError, OSError) as exc:
        raise RecordingError(f'cannot read bag {str(bag_path)!r}: {exc}') from None
    return None


def _check_closed(path: Path) -> None:
    """Name what is wrong with a path that is not a closed rosbag2 bag, and what to do.

    Raises:
        RecordingError: no such path, not a directory, or a directory without metadata.yaml.
    """
    if not path.exists():
        raise RecordingError(f'no bag at {str(path)!r}: give a run folder or a rosbag2 bag directory')
    if not path.is_dir():
        raise RecordingError(f'{str(path)!r} is a file: give the rosbag2 bag directory that holds it '
                             f'(with its metadata.yaml)')
    if (path / 'metadata.yaml').is_file():
        return
    if unclosed_storage(path) is not None:
        raise RecordingError(f'bag {str(path)!r} was never closed (no metadata.yaml: the recording was killed '
                             f'or crashed): `pjm report` recovers it into {str(recovered_path(path))!r}')
    raise RecordingError(f'{str(path)!r} is not a rosbag2 bag (no metadata.yaml and no .mcap or .db3 file): '
                         f'give a run folder or a bag directory')


# --------------------------------------------------------------------------- recovery

@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_bag` rewrote.

    Attributes:
        source: The unclosed storage file (left untouched).
        path: The recovered bag directory.
        message_count: Messages per topic in the recovered bag.
        end_ns: Bag time of its last message (None if none was recoverable).
        has_open_metadata: Whether the custom metadata known at open was found.
    """

    source: Path
    path: Path
    message_count: dict[str, int]
    end_ns: int | None
    has_open_metadata: bool


def unclosed_storage(path: str | Path) -> Path | None:
    """The storage file of a bag directory that was never closed (no metadata.yaml), else None."""
    path = Path(path)
    if not path.is_dir() or (path / 'metadata.yaml').exists():
        return None
    files = sorted(f for f in path.iterdir() if f.suffix in _STORAGE_SUFFIXES and f.is_file())
    return files[0] if len(files) == 1 else None


def recovered_path(path: str | Path) -> Path:
    """Where :func:`recover_bag` writes the bag recovered from ``path``: ``<path>-recovered`` beside it."""
    path = Path(path)
    return path.with_name(path.name + '-recovered')


def recover_bag(path: str | Path, *, out: str | Path | None = None) -> Recovery:
    """Rewrite the complete part of an unclosed bag as a new, closed bag; the original is only read.

    The messages of every complete MCAP chunk (sqlite3: every committed transaction) are written
    again, bytes and bag times unchanged, with the custom metadata the bag had at the kill
    (:data:`OPEN_METADATA_FILE`), ``pjm/interrupted: 'true'`` and :data:`META_RECOVERED_FROM`.
    Only interface topics are kept (pjm's bags have no others).

    Args:
        path: The unclosed bag directory.
        out: The bag to create (default :func:`recovered_path`); it must not exist.

    Raises:
        RecordingError: ``path`` is not an unclosed bag, or nothing in it is recoverable.
        BagExistsError: ``out`` exists.
    """
    path = Path(path)
    source = unclosed_storage(path)
    if source is None:
        raise RecordingError(f'{str(path)!r} is not an unclosed bag (a directory with one .mcap or .db3 file '
                             f'and no metadata.yaml): nothing to recover')
    target = Path(out) if out is not None else recovered_path(path)
    if target.exists():
        raise BagExistsError(f'bag path {str(target)!r} exists already and bags are never overwritten: '
                             f'delete it to recover {str(path)!r} again')
    metadata, has_meta = _open_metadata(path)
    messages = list(_mcap_messages(source) if source.suffix == '.mcap' else _sqlite_messages(source))
    interface = {t.name for t in (*TOPICS, *VIEW_TOPICS)}
    messages = [m for m in messages if m[0] in interface]
    if not messages:
        raise RecordingError(f'bag {str(path)!r} holds no complete chunk of interface messages: it was killed '
                             f'before its first flush, nothing is recoverable')
    topics = list(dict.fromkeys(m[0] for m in messages))
    metadata.update({META_INTERRUPTED: 'true', META_RECOVERED_FROM: f'{path.name}/{source.name}'})
    with BagWriter(target, topics=topics, storage=_STORAGE_SUFFIXES[source.suffix],
                   custom_metadata=metadata) as bag:
        for name, timestamp, data in messages:
            bag.write_raw(name, timestamp, data)
        counts = bag.message_count
    return Recovery(source, target, counts, max(m[1] for m in messages), has_meta)


def _open_metadata(path: Path) -> tuple[dict[str, str], bool]:
    file = path / OPEN_METADATA_FILE
    try:
        loaded = yaml.safe_load(file.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return {}, False
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RecordingError(f'{str(file)!r} cannot be read ({exc}): move it away to recover without it'
                             ) from None
    if not isinstance(loaded, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                               for k, v in loaded.items()):
        raise RecordingError(f'{str(file)!r} is not a mapping of strings: move it away to recover without it')
    return dict(loaded), True


def _mcap_messages(source: Path) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message in a complete chunk, in file order.

    A chunk counts only when all its bytes are there (a cut chunk's data is shorter than its
    uncompressed size, or does not decompress); reading stops at the first incomplete record.
    """
    with source.open('rb') as f:
        reader = StreamReader(f, emit_chunks=True)
        channels: dict[int, str] = {}
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    if record.compression or len(record.data) != record.uncompressed_size:
                        return  # cut (BagWriter never compresses)
                    yield from _chunk_messages(record, channels)
                elif isinstance(record, Channel):
                    channels[record.id] = record.topic
        except (McapError, struct.error, ValueError):
            return


def _chunk_messages(chunk: Chunk, channels: dict[int, str]) -> Iterator[tuple[str, int, bytes]]:
    inner = StreamReader(BytesIO(chunk.data), skip_magic=True)
    out = []
    try:
        for record in inner.records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                out.append((channels[record.channel_id], record.log_time, record.data))
    except McapError:  # the end of the chunk's records
        pass
    yield from out


def _sqlite_messages(source: Path) -> Iterator[tuple[str, int, bytes]]:
    """(topic, timestamp, data) of every committed message, in insertion order.

    The database and its journal are copied first, so that sqlite's rollback of the transaction
    cut by the kill happens on the copy and the original stays untouched.
    """
    with tempfile.TemporaryDirectory(dir=source.parent.parent) as tmp:
        copy = Path(tmp) / source.name
        for suffix in ('', '-journal', '-wal'):
            if (src := source.with_name(source.name + suffix)).exists():
                shutil.copyfile(src, copy.with_name(copy.name + suffix))
        conn = sqlite3.connect(copy)
        try:
            rows = conn.execute('SELECT topics.name, messages.timestamp, messages.data FROM messages '
                                'JOIN topics ON messages.topic_id = topics.id ORDER BY messages.id').fetchall()
        except sqlite3.DatabaseError as exc:
            raise RecordingError(f'{str(source)!r}: {exc}; nothing is recoverable') from None
        finally:
            conn.close()
    yield from ((name, int(ts), bytes(data)) for name, ts, data in rows)
