"""ROS-free rosbag2 recording and read-back for PJM experiments.

Everything a run produces goes into one rosbag2 directory written with the
pure-Python `rosbags <https://gitlab.com/ternaris/rosbags>`_ library, so the
same code path serves two producers:

* the rclpy recorder node, which subscribes with ``raw=True`` and hands the
  CDR bytes it received to :meth:`BagWriter.write_raw` untouched, and
* the ROS-free core engine, which builds messages with :class:`MessageFactory`
  and hands them to :meth:`BagWriter.write`, which serializes them with the
  rosbags typestore for ROS 2 Jazzy.

Both routes produce the same CDR for the same content: the typestore's
field layout, alignment and type hashes (RIHS01) are those of Jazzy's
``rosidl`` (the test-suite checks this against ``rclpy``).  One caveat that
matters when comparing bytes: Fast-DDS (``rmw_fastrtps_cpp``) does not clear
alignment padding, and ``rclpy.serialization.serialize_message`` returns a
buffer of Fast-DDS' *estimated* size, a few bytes longer than the message
(8 for a JointState with empty arrays).  So rclpy's bytes differ from
rosbags' output *only* in padding bytes (rosbags always writes zeros there)
and by that trailing slack; every value byte is identical and both decode to
the same message.  :func:`deserialize_cdr` (used by :func:`read_bag`)
ignores trailing bytes as ROS does, where plain rosbags refuses more than 3.

Bags are rosbag2 format version 9 (Jazzy's) by default, with MCAP storage
(Jazzy's default) or sqlite3.  Each connection carries its full message
definition (``ros2msg``) and RIHS01 type hash, and ``metadata.yaml`` lists
every topic (also those without messages) with an offered QoS profile, so
``ros2 bag info``/``ros2 bag play`` read the bag without sourcing anything
extra.  Run-level key/value metadata goes into rosbag2's ``custom_data``.

Array conventions (``std_msgs/msg/Float64MultiArray``), shared by every
producer so that the bytes agree:

* matrices (Jacobians, shape ``(rows, cols)``): two dimensions
  ``[('rows', rows, rows*cols), ('cols', cols, cols)]``, ``data_offset`` 0,
  row-major ``data``;
* vectors (joint velocity commands, length ``n``): one dimension
  ``('joints', n, n)``, ``data_offset`` 0.

:func:`array_layout` returns these triples so that an rclpy node can build
the identical layout without importing this module's rosbags objects.

This module imports neither ``rclpy`` nor any ROS message package.
"""

from __future__ import annotations

import operator
import re
import threading
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = [
    'DEFAULT_OFFERED_QOS',
    'INTERFACE_TOPICS',
    'MATRIX_DIM_LABELS',
    'STORAGE_MCAP',
    'STORAGE_SQLITE3',
    'TYPESTORE_ID',
    'VECTOR_DIM_LABEL',
    'BagContents',
    'BagExistsError',
    'BagNotFoundError',
    'BagWriter',
    'MessageFactory',
    'RecordingError',
    'TopicSeries',
    'array_layout',
    'default_typestore',
    'deserialize_cdr',
    'read_bag',
    'series_array',
    'stamp_to_ns',
]

# --------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------

#: The experiment's interface: topic name -> ROS 2 message type.
INTERFACE_TOPICS: dict[str, str] = {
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

#: rosbag2 storage identifiers accepted by :class:`BagWriter`.
STORAGE_MCAP = 'mcap'
STORAGE_SQLITE3 = 'sqlite3'

#: The rosbags typestore whose definitions match the target distribution.
TYPESTORE_ID: Stores = Stores.ROS2_JAZZY

#: Dimension labels of a matrix in a ``Float64MultiArray`` (row-major).
MATRIX_DIM_LABELS: tuple[str, str] = ('rows', 'cols')

#: Dimension label of a vector in a ``Float64MultiArray``.
VECTOR_DIM_LABEL = 'joints'

_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" as Jazzy writes it

#: Offered QoS recorded for every topic unless told otherwise: what a default
#: rclpy publisher offers (reliable, volatile, keep-last 10, no deadline).
DEFAULT_OFFERED_QOS: tuple[Qos, ...] = (
    Qos(
        history=QosHistory.KEEP_LAST,
        depth=10,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.VOLATILE,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    ),
)

_STORAGE_PLUGINS: dict[str, StoragePlugin] = {
    STORAGE_MCAP: StoragePlugin.MCAP,
    STORAGE_SQLITE3: StoragePlugin.SQLITE3,
}
_WRITER_VERSIONS = (8, 9)
_NS_PER_S = 1_000_000_000
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_TIME_TYPES = frozenset({'builtin_interfaces/msg/Time', 'builtin_interfaces/msg/Duration'})


# --------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------


class RecordingError(Exception):
    """Base class of every error raised by this module."""


class BagExistsError(RecordingError, FileExistsError):
    """The bag path exists already; bags are never overwritten or appended to."""


class BagNotFoundError(RecordingError, FileNotFoundError):
    """There is no bag at the given path."""


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------


def default_typestore() -> Typestore:
    """Return a new rosbags typestore for ROS 2 Jazzy (:data:`TYPESTORE_ID`).

    Returns:
        A fresh typestore; each one compiles its (de)serializers lazily and
        caches them, so reuse one per writer/reader where possible.
    """
    return get_typestore(TYPESTORE_ID)


def stamp_to_ns(stamp: Any) -> int:
    """Convert a ``builtin_interfaces`` Time/Duration-like object to nanoseconds.

    Args:
        stamp: Any object with integer ``sec`` and ``nanosec`` attributes
            (rosbags or rclpy messages alike).

    Returns:
        ``sec * 1e9 + nanosec`` as a Python int.
    """
    return int(stamp.sec) * _NS_PER_S + int(stamp.nanosec)


def array_layout(shape: Sequence[int] | int) -> tuple[tuple[str, int, int], ...]:
    """Return the ``MultiArrayLayout`` dimensions used for an array of ``shape``.

    Args:
        shape: ``n`` or ``(n,)`` for a vector, ``(rows, cols)`` for a matrix.

    Returns:
        ``(label, size, stride)`` per dimension: ``(('joints', n, n),)`` for a
        vector, ``(('rows', r, r*c), ('cols', c, c))`` for a matrix.
        ``data_offset`` is always 0.

    Raises:
        RecordingError: ``shape`` is not 1-D or 2-D or has negative sizes.
    """
    dims = (shape,) if isinstance(shape, int | np.integer) else tuple(shape)
    try:
        sizes = tuple(operator.index(x) for x in dims)
    except TypeError as exc:
        msg = f'array shape must be integers, got {shape!r}'
        raise RecordingError(msg) from exc
    if any(s < 0 for s in sizes):
        msg = f'array shape must be non-negative, got {sizes!r}'
        raise RecordingError(msg)
    if len(sizes) == 1:
        return ((VECTOR_DIM_LABEL, sizes[0], sizes[0]),)
    if len(sizes) == 2:
        rows, cols = sizes
        return ((MATRIX_DIM_LABELS[0], rows, rows * cols), (MATRIX_DIM_LABELS[1], cols, cols))
    msg = f'only vectors and matrices are supported, got shape {sizes!r}'
    raise RecordingError(msg)


def _add_note(exc: BaseException, note: str) -> None:
    """``exc.add_note(note)`` where Python has it (3.11+)."""
    add = getattr(exc, 'add_note', None)
    if add is not None:
        add(note)


def _as_timestamp(timestamp_ns: object) -> int:
    try:
        value = operator.index(timestamp_ns)  # type: ignore[arg-type]
    except TypeError as exc:
        msg = f'timestamp_ns must be an integer number of nanoseconds, got {timestamp_ns!r}'
        raise RecordingError(msg) from exc
    if not 0 <= value < 2**63:
        msg = f'timestamp_ns must be in [0, 2**63), got {value}'
        raise RecordingError(msg)
    return value


def _float_array(values: object, name: str, *, length: int | None = None) -> np.ndarray:
    """Return ``values`` as the C-contiguous 1-D float64 array rosbags serializes."""
    try:
        arr = np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError) as exc:
        msg = f'{name} must be numeric, got {values!r}'
        raise RecordingError(msg) from exc
    if length is not None and arr.shape[0] != length:
        msg = f'{name} must have {length} elements, got {arr.shape[0]}'
        raise RecordingError(msg)
    return arr


# --------------------------------------------------------------------------
# Message construction
# --------------------------------------------------------------------------


class MessageFactory:
    """Build rosbags typestore message objects from plain numbers and numpy.

    The objects serialize (``typestore.serialize_cdr`` / :meth:`serialize`)
    to the same CDR as the equivalent rclpy message.  Scalar fields are
    Python ``float``/``int``; ``float64[]`` fields are C-contiguous 1-D
    ``numpy.float64`` arrays (rosbags' serializer writes them with
    ``ndarray.view(uint8)``, so lists would not do); ``string[]`` fields are
    lists of ``str``.

    Attributes:
        typestore: The rosbags typestore the messages belong to.
    """

    def __init__(self, typestore: Typestore | None = None) -> None:
        """Initialize.

        Args:
            typestore: Typestore to take message classes from; default a new
                ROS 2 Jazzy store (:func:`default_typestore`).
        """
        self.typestore: Typestore = typestore if typestore is not None else default_typestore()
        types = self.typestore.types
        try:
            self._time = types['builtin_interfaces/msg/Time']
            self._header = types['std_msgs/msg/Header']
            self._clock = types['rosgraph_msgs/msg/Clock']
            self._joint_state = types['sensor_msgs/msg/JointState']
            self._point = types['geometry_msgs/msg/Point']
            self._quaternion = types['geometry_msgs/msg/Quaternion']
            self._pose = types['geometry_msgs/msg/Pose']
            self._pose_stamped = types['geometry_msgs/msg/PoseStamped']
            self._point_stamped = types['geometry_msgs/msg/PointStamped']
            self._vector3 = types['geometry_msgs/msg/Vector3']
            self._vector3_stamped = types['geometry_msgs/msg/Vector3Stamped']
            self._dim = types['std_msgs/msg/MultiArrayDimension']
            self._layout = types['std_msgs/msg/MultiArrayLayout']
            self._f64_array = types['std_msgs/msg/Float64MultiArray']
        except KeyError as exc:
            msg = f'typestore lacks message type {exc.args[0]!r}'
            raise RecordingError(msg) from None

    # -- building blocks ----------------------------------------------------

    def time(self, stamp_ns: int) -> Any:
        """Return a ``builtin_interfaces/msg/Time`` for ``stamp_ns``.

        Args:
            stamp_ns: Time in nanoseconds (may be negative; ``nanosec`` is
                always in ``[0, 1e9)`` as in rclpy's ``Time.to_msg``).

        Raises:
            RecordingError: Not an integer or ``sec`` does not fit int32.
        """
        try:
            value = operator.index(stamp_ns)
        except TypeError as exc:
            msg = f'stamp_ns must be an integer number of nanoseconds, got {stamp_ns!r}'
            raise RecordingError(msg) from exc
        sec, nanosec = divmod(value, _NS_PER_S)
        if not _INT32_MIN <= sec <= _INT32_MAX:
            msg = f'stamp_ns={value} does not fit builtin_interfaces/Time (int32 seconds)'
            raise RecordingError(msg)
        return self._time(sec=sec, nanosec=nanosec)

    def header(self, stamp_ns: int, frame_id: str = '') -> Any:
        """Return a ``std_msgs/msg/Header``.

        Args:
            stamp_ns: Header stamp in nanoseconds.
            frame_id: Frame id.
        """
        return self._header(stamp=self.time(stamp_ns), frame_id=str(frame_id))

    # -- interface messages ---------------------------------------------------

    def clock(self, stamp_ns: int) -> Any:
        """Return a ``rosgraph_msgs/msg/Clock`` for simulated time ``stamp_ns``."""
        return self._clock(clock=self.time(stamp_ns))

    def joint_state(
        self,
        stamp_ns: int,
        names: Iterable[str],
        position: object,
        velocity: object,
        effort: object = (),
        *,
        frame_id: str = '',
    ) -> Any:
        """Return a ``sensor_msgs/msg/JointState``.

        Args:
            stamp_ns: Header stamp in nanoseconds.
            names: Joint names.
            position: Positions, empty or one per name.
            velocity: Velocities, empty or one per name.
            effort: Efforts, empty (default) or one per name.
            frame_id: Header frame id (normally empty).

        Raises:
            RecordingError: An array is neither empty nor as long as ``names``.
        """
        name_list = [str(n) for n in names]
        arrays = {}
        for label, values in (('position', position), ('velocity', velocity), ('effort', effort)):
            arr = _float_array(values, label)
            if arr.shape[0] not in (0, len(name_list)):
                msg = (
                    f'joint_state {label} has {arr.shape[0]} elements; expected 0 or '
                    f'{len(name_list)} (one per name)'
                )
                raise RecordingError(msg)
            arrays[label] = arr
        return self._joint_state(header=self.header(stamp_ns, frame_id), name=name_list, **arrays)

    def pose_stamped(
        self, stamp_ns: int, frame_id: str, position: object, orientation_xyzw: object
    ) -> Any:
        """Return a ``geometry_msgs/msg/PoseStamped``.

        Args:
            stamp_ns: Header stamp in nanoseconds.
            frame_id: Header frame id.
            position: ``(x, y, z)``.
            orientation_xyzw: Quaternion ``(x, y, z, w)`` (not normalized here).
        """
        p = _float_array(position, 'position', length=3)
        q = _float_array(orientation_xyzw, 'orientation_xyzw', length=4)
        pose = self._pose(
            position=self._point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=self._quaternion(
                x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
            ),
        )
        return self._pose_stamped(header=self.header(stamp_ns, frame_id), pose=pose)

    def point_stamped(self, stamp_ns: int, frame_id: str, p: object) -> Any:
        """Return a ``geometry_msgs/msg/PointStamped`` with point ``p`` = ``(x, y, z)``."""
        a = _float_array(p, 'point', length=3)
        point = self._point(x=float(a[0]), y=float(a[1]), z=float(a[2]))
        return self._point_stamped(header=self.header(stamp_ns, frame_id), point=point)

    def vector3_stamped(self, stamp_ns: int, frame_id: str, v: object) -> Any:
        """Return a ``geometry_msgs/msg/Vector3Stamped`` with vector ``v`` = ``(x, y, z)``."""
        a = _float_array(v, 'vector', length=3)
        vector = self._vector3(x=float(a[0]), y=float(a[1]), z=float(a[2]))
        return self._vector3_stamped(header=self.header(stamp_ns, frame_id), vector=vector)

    def _multiarray(self, data: np.ndarray, shape: Sequence[int]) -> Any:
        dims = [
            self._dim(label=label, size=size, stride=stride)
            for label, size, stride in array_layout(shape)
        ]
        layout = self._layout(dim=dims, data_offset=0)
        return self._f64_array(layout=layout, data=data)

    def matrix_msg(self, m: object) -> Any:
        """Return a ``std_msgs/msg/Float64MultiArray`` holding matrix ``m``.

        Args:
            m: Array of shape ``(rows, cols)``.

        Returns:
            Message with dims ``rows``/``cols`` (see :func:`array_layout`) and
            row-major data.

        Raises:
            RecordingError: ``m`` is not 2-D numeric.
        """
        arr = np.asarray(m, dtype=np.float64)
        if arr.ndim != 2:
            msg = f'matrix_msg needs a 2-D array, got shape {arr.shape}'
            raise RecordingError(msg)
        data = np.ascontiguousarray(arr).reshape(-1)
        return self._multiarray(data, arr.shape)

    def vector_msg(self, v: object) -> Any:
        """Return a ``std_msgs/msg/Float64MultiArray`` holding vector ``v``.

        Args:
            v: 1-D array (e.g. joint velocity commands) of length ``n``.

        Returns:
            Message with one dimension ``('joints', n, n)`` and ``data`` = ``v``.

        Raises:
            RecordingError: ``v`` is not 1-D numeric.
        """
        arr = np.asarray(v, dtype=np.float64)
        if arr.ndim != 1:
            msg = f'vector_msg needs a 1-D array, got shape {arr.shape}'
            raise RecordingError(msg)
        data = np.ascontiguousarray(arr)
        return self._multiarray(data, arr.shape)

    # -- serialization --------------------------------------------------------

    def serialize(self, msg: object) -> bytes:
        """Serialize a message of this factory's typestore to little-endian CDR.

        Args:
            msg: A rosbags message object (has ``__msgtype__``).

        Returns:
            The CDR bytes, encapsulation header included.

        Raises:
            RecordingError: ``msg`` is not a typestore message or cannot be
                serialized.
        """
        msgtype = getattr(msg, '__msgtype__', None)
        if not isinstance(msgtype, str):
            msg_ = f'not a rosbags message object: {type(msg).__name__}'
            raise RecordingError(msg_)
        return _serialize(self.typestore, msg, msgtype, what=msgtype)

    def deserialize(self, data: bytes | memoryview, msgtype: str) -> Any:
        """Deserialize CDR bytes with this factory's typestore (see :func:`deserialize_cdr`)."""
        return deserialize_cdr(self.typestore, data, msgtype)


def _serialize(typestore: Typestore, msg: object, msgtype: str, *, what: str) -> bytes:
    try:
        return bytes(typestore.serialize_cdr(msg, msgtype, little_endian=True))
    except Exception as exc:  # SerdeError, struct.error, AttributeError, ... from generated code
        msg_ = f'cannot serialize {what} as {msgtype}: {type(exc).__name__}: {exc}'
        raise RecordingError(msg_) from exc


def deserialize_cdr(typestore: Typestore, data: bytes | memoryview, msgtype: str) -> Any:
    """Deserialize CDR bytes the way ROS does: trailing bytes are ignored.

    ``typestore.deserialize_cdr`` rejects buffers with more than 3 bytes
    after the message.  Bytes from ``rclpy.serialization.serialize_message``
    on Fast-DDS (``rmw_serialize``) are sized by Fast-DDS' *estimated* size
    and can carry 4-8+ such bytes (e.g. a JointState with empty arrays), which
    ROS' own deserializers ignore.  This function accepts them too.

    Args:
        typestore: Typestore holding ``msgtype``.
        data: CDR bytes including the 4-byte encapsulation header.
        msgtype: ROS 2 message type name.

    Returns:
        The rosbags message object (arrays are read-only views of ``data``).

    Raises:
        RecordingError: Not CDR, truncated, or otherwise undecodable.
    """
    try:
        return typestore.deserialize_cdr(data, msgtype)
    except SerdeError as exc:
        if 'size mismatch' not in str(exc):
            msg = f'cannot deserialize {msgtype}: {exc}'
            raise RecordingError(msg) from exc
    except Exception as exc:
        msg = f'cannot deserialize {msgtype}: {type(exc).__name__}: {exc}'
        raise RecordingError(msg) from exc
    # Decoded fine but has trailing slack: decode again without the size check.
    msgdef = typestore.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    try:
        message, _ = func(data[4:], 0, msgdef.cls, typestore)
    except Exception as exc:
        msg = f'cannot deserialize {msgtype}: {type(exc).__name__}: {exc}'
        raise RecordingError(msg) from exc
    return message


# --------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------


def _check_custom_item(key: object, value: object) -> None:
    if not isinstance(key, str) or not key:
        msg = f'custom metadata keys must be non-empty strings, got {key!r}'
        raise RecordingError(msg)
    if not isinstance(value, str):
        msg = (
            f'custom metadata value for {key!r} must be a string, got '
            f'{type(value).__name__}; convert it first (e.g. json.dumps)'
        )
        raise RecordingError(msg)


class BagWriter:
    """Write one rosbag2 bag (metadata version 9 by default, MCAP or sqlite3).

    Every topic of ``topics`` is registered when the bag is opened, with its
    message definition and RIHS01 hash from the typestore, so the bag lists
    them all even if some never get a message.  Use as a context manager::

        with BagWriter(run_dir / 'bag', custom_metadata={'seed': '3'}) as bag:
            bag.write('/clock', t_ns, factory.clock(t_ns))
            bag.write_raw('/joint_states', t_ns, cdr_bytes)

    Leaving the ``with`` block closes the bag *also when an exception escapes
    it*, so everything written before the error stays readable.  Writes are
    serialized with a lock, so several executor threads may share a writer.

    Attributes:
        path: The bag directory.
        storage: ``'mcap'`` or ``'sqlite3'``.
        version: rosbag2 metadata version (8 or 9).
        topics: Topic -> message type registered in the bag.
        typestore: Typestore used for message definitions and :meth:`write`.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        topics: Mapping[str, str] = INTERFACE_TOPICS,
        storage: str = STORAGE_MCAP,
        version: int = 9,
        custom_metadata: Mapping[str, str] | None = None,
        qos: Sequence[Qos] | Mapping[str, Sequence[Qos]] = DEFAULT_OFFERED_QOS,
        typestore: Typestore | None = None,
    ) -> None:
        """Validate everything; create nothing (see :meth:`open`).

        Args:
            path: Bag directory to create; must not exist. Missing parents
                are created on :meth:`open`.
            topics: Topic -> ROS 2 message type to register.
            storage: :data:`STORAGE_MCAP` (default, as Jazzy) or
                :data:`STORAGE_SQLITE3`.
            version: rosbag2 metadata version, 9 (Jazzy) or 8 (Iron).
            custom_metadata: Initial ``custom_data`` key/value strings.
            qos: Offered QoS profiles recorded for every topic, or a mapping
                topic -> profiles (topics not in it get
                :data:`DEFAULT_OFFERED_QOS`).
            typestore: Typestore for definitions and serialization; default a
                new ROS 2 Jazzy store.

        Raises:
            BagExistsError: ``path`` exists already (nothing is touched).
            RecordingError: Any other argument is invalid.
        """
        self.path = Path(path)
        if self.path.exists() or self.path.is_symlink():
            raise BagExistsError(self._exists_message())
        if storage not in _STORAGE_PLUGINS:
            msg = f'unknown storage {storage!r}; use {STORAGE_MCAP!r} or {STORAGE_SQLITE3!r}'
            raise RecordingError(msg)
        if version not in _WRITER_VERSIONS:
            msg = f'rosbags writes rosbag2 versions {_WRITER_VERSIONS}, not {version!r}'
            raise RecordingError(msg)
        self.storage = storage
        self.version = version
        self.typestore: Typestore = typestore if typestore is not None else default_typestore()

        self.topics: dict[str, str] = {}
        for topic, msgtype in topics.items():
            if not isinstance(topic, str) or not topic.startswith('/'):
                msg = f'topic names must be absolute strings, got {topic!r}'
                raise RecordingError(msg)
            if msgtype not in self.typestore.fielddefs:
                msg = f'message type {msgtype!r} of topic {topic!r} is not in the typestore'
                raise RecordingError(msg)
            self.topics[topic] = msgtype
        if not self.topics:
            msg = 'a bag needs at least one topic'
            raise RecordingError(msg)

        self._qos: dict[str, tuple[Qos, ...]] = {}
        for topic in self.topics:
            profiles = qos.get(topic, DEFAULT_OFFERED_QOS) if isinstance(qos, Mapping) else qos
            profiles = tuple(profiles)
            if not all(isinstance(p, Qos) for p in profiles):
                msg = f'QoS profiles for {topic!r} must be rosbags.interfaces.Qos objects'
                raise RecordingError(msg)
            self._qos[topic] = profiles

        self._custom: dict[str, str] = {}
        for key, value in (custom_metadata or {}).items():
            _check_custom_item(key, value)
            self._custom[key] = value

        self._lock = threading.Lock()
        self._writer: Writer | None = None
        self._connections: dict[str, Any] = {}
        self._counts: dict[str, int] = dict.fromkeys(self.topics, 0)
        self._state = 'new'  # new -> open -> closed

    def _exists_message(self) -> str:
        return (
            f'bag path {str(self.path)!r} exists already; bags are never overwritten. '
            'Choose a new path (e.g. a fresh run directory) or delete the old bag first.'
        )

    # -- state ----------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        """Whether the bag is open for writing."""
        return self._state == 'open'

    @property
    def closed(self) -> bool:
        """Whether the bag has been closed (metadata.yaml written)."""
        return self._state == 'closed'

    @property
    def message_count(self) -> dict[str, int]:
        """Messages written so far per registered topic (a copy)."""
        with self._lock:
            return dict(self._counts)

    @property
    def custom_metadata(self) -> dict[str, str]:
        """The ``custom_data`` that is or will be written (a copy)."""
        with self._lock:
            return dict(self._custom)

    def open(self) -> BagWriter:
        """Create the bag directory and storage file and register all topics.

        Returns:
            ``self``, for chaining.

        Raises:
            BagExistsError: The path appeared since construction.
            RecordingError: Opened before, or rosbags refused.
        """
        with self._lock:
            if self._state != 'new':
                msg = f'bag {str(self.path)!r} was already {self._state}; a BagWriter opens once'
                raise RecordingError(msg)
            if self.path.exists() or self.path.is_symlink():
                raise BagExistsError(self._exists_message())
            try:
                writer = Writer(
                    self.path,
                    version=self.version,  # type: ignore[arg-type]
                    storage_plugin=_STORAGE_PLUGINS[self.storage],
                )
            except WriterError as exc:
                raise BagExistsError(self._exists_message()) from exc
            try:
                writer.open()
            except WriterError as exc:
                raise BagExistsError(self._exists_message()) from exc
            except OSError as exc:
                msg = f'cannot create bag {str(self.path)!r}: {exc}'
                raise RecordingError(msg) from exc
            try:
                for topic, msgtype in self.topics.items():
                    self._connections[topic] = writer.add_connection(
                        topic,
                        msgtype,
                        typestore=self.typestore,
                        offered_qos_profiles=self._qos[topic],
                    )
            except Exception as exc:
                try:
                    writer.abort()
                finally:
                    self._connections.clear()
                msg = f'cannot register topics in bag {str(self.path)!r}: {exc}'
                raise RecordingError(msg) from exc
            self._writer = writer
            self._state = 'open'
        return self

    def __enter__(self) -> BagWriter:
        """Open the bag (if not open yet) and return it."""
        if self._state == 'new':
            self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> None:
        """Close the bag, also when an exception is propagating."""
        if exc_val is None:
            self.close()
            return
        try:
            self.close()
        except Exception as close_exc:
            note = f'additionally, closing bag {str(self.path)!r} failed: {close_exc!r}'
            _add_note(exc_val, note)

    # -- metadata ---------------------------------------------------------------

    def set_custom_metadata(self, key: str, value: str) -> None:
        """Set one rosbag2 ``custom_data`` entry (written on :meth:`close`).

        May be called before opening and any time while open.

        Args:
            key: Non-empty string key.
            value: String value (serialize structured data yourself, e.g. JSON).

        Raises:
            RecordingError: Bad key/value, or the bag is already closed.
        """
        _check_custom_item(key, value)
        with self._lock:
            if self._state == 'closed':
                msg = f'bag {str(self.path)!r} is closed; custom metadata can no longer change'
                raise RecordingError(msg)
            self._custom[key] = value

    # -- writing ----------------------------------------------------------------

    def _connection(self, topic: str) -> Any:
        if self._state != 'open':
            if self._state == 'new':
                msg = f'bag {str(self.path)!r} is not open; call open() or use "with"'
            else:
                msg = f'bag {str(self.path)!r} is closed; cannot write to {topic!r}'
            raise RecordingError(msg)
        try:
            return self._connections[topic]
        except KeyError:
            known = ', '.join(sorted(self.topics))
            msg = f'topic {topic!r} is not registered in bag {str(self.path)!r}; known: {known}'
            raise RecordingError(msg) from None

    def write_raw(
        self, topic: str, timestamp_ns: int, data: bytes | bytearray | memoryview
    ) -> None:
        """Write already serialized CDR bytes, unchanged.

        Args:
            topic: A registered topic.
            timestamp_ns: Bag (receive) timestamp in nanoseconds.
            data: CDR bytes including the 4-byte encapsulation header, e.g.
                exactly what an rclpy ``raw=True`` subscription delivers.

        Raises:
            RecordingError: Unknown topic, bag not open, bad timestamp, or
                ``data`` does not start with a CDR encapsulation header.
        """
        stamp = _as_timestamp(timestamp_ns)
        view = memoryview(data).cast('B') if not isinstance(data, bytes) else data
        if len(view) < 4 or bytes(view[:2]) not in (b'\x00\x00', b'\x00\x01'):
            msg = f'data for {topic!r} is not plain CDR (missing encapsulation header)'
            raise RecordingError(msg)
        with self._lock:
            connection = self._connection(topic)
            assert self._writer is not None
            self._writer.write(connection, stamp, bytes(view))
            self._counts[topic] += 1

    def write(self, topic: str, timestamp_ns: int, msg: object) -> None:
        """Serialize a rosbags message object with the typestore and write it.

        Args:
            topic: A registered topic.
            timestamp_ns: Bag timestamp in nanoseconds.
            msg: Message object whose ``__msgtype__`` is the topic's type
                (e.g. from :class:`MessageFactory`).

        Raises:
            RecordingError: Unknown topic, bag not open, bad timestamp, wrong
                message type, or serialization failure.
        """
        stamp = _as_timestamp(timestamp_ns)
        with self._lock:
            self._connection(topic)  # fail fast on unknown topic / closed bag
        expected = self.topics[topic]
        got = getattr(msg, '__msgtype__', type(msg).__name__)
        if got != expected:
            msg_ = f'topic {topic!r} carries {expected}, got a {got} message'
            raise RecordingError(msg_)
        data = _serialize(self.typestore, msg, expected, what=f'message for {topic!r}')
        with self._lock:
            connection = self._connection(topic)
            assert self._writer is not None
            self._writer.write(connection, stamp, data)
            self._counts[topic] += 1

    def close(self) -> None:
        """Finish the storage file and write a complete ``metadata.yaml``.

        Idempotent: later calls do nothing.  On a writer that was never
        opened it does nothing either (no bag is created).

        Raises:
            RecordingError: rosbags failed to finish the bag.
        """
        with self._lock:
            if self._state != 'open':
                return
            writer, self._writer = self._writer, None
            self._state = 'closed'
            assert writer is not None
            try:
                for key, value in self._custom.items():
                    writer.set_custom_data(key, value)
                writer.close()
            except Exception as exc:
                try:
                    writer.abort()
                except Exception as abort_exc:
                    _add_note(exc, f'abort after failed close also failed: {abort_exc!r}')
                msg = f'cannot finish bag {str(self.path)!r}: {exc}'
                raise RecordingError(msg) from exc

    def __repr__(self) -> str:
        """Short description."""
        return f'BagWriter({str(self.path)!r}, storage={self.storage!r}, state={self._state!r})'


# --------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TopicSeries:
    """All messages of one topic, in bag order.

    Attributes:
        topic: Topic name.
        msgtype: ROS 2 message type.
        stamps_ns: ``int64`` bag (receive) timestamps, shape ``(N,)``.
        header_stamps_ns: ``int64`` message stamps, shape ``(N,)``: the
            ``header.stamp`` where the type has a header, the ``clock`` value
            for ``rosgraph_msgs/msg/Clock``, else equal to ``stamps_ns``.
        messages: Deserialized rosbags message objects.
    """

    topic: str
    msgtype: str
    stamps_ns: np.ndarray
    header_stamps_ns: np.ndarray
    messages: list[Any] = dataclass_field(repr=False)

    def __len__(self) -> int:
        """Return the number of messages."""
        return len(self.messages)

    def array(self, field_path: str, *, dtype: Any = None) -> np.ndarray:
        """Shorthand for :func:`series_array` on this series."""
        return series_array(self, field_path, dtype=dtype)


@dataclass(frozen=True, eq=False)
class BagContents:
    """A whole bag read into memory.

    Attributes:
        path: Bag directory (or storage file) that was read.
        storage: ``'mcap'`` or ``'sqlite3'``.
        version: rosbag2 metadata version, or ``None`` if unknown.
        ros_distro: ``ros_distro`` from the metadata (rosbags writes
            ``'rosbags'``), or ``None``.
        custom_metadata: rosbag2 ``custom_data``.
        topics: Topic -> series, for every topic in the bag (empty ones too).
        message_count: Total number of messages read.
        start_ns: Earliest bag timestamp (0 if there are no messages).
        end_ns: Latest bag timestamp (0 if there are no messages).
        duration_ns: ``end_ns - start_ns`` (note: rosbags' ``Reader.duration``
            is one larger).
    """

    path: Path
    storage: str
    version: int | None
    ros_distro: str | None
    custom_metadata: dict[str, str]
    topics: dict[str, TopicSeries]
    message_count: int
    start_ns: int
    end_ns: int
    duration_ns: int

    def __getitem__(self, topic: str) -> TopicSeries:
        """Return the series of ``topic``.

        Raises:
            RecordingError: The bag has no such topic.
        """
        try:
            return self.topics[topic]
        except KeyError:
            known = ', '.join(sorted(self.topics)) or '(none)'
            msg = f'bag {str(self.path)!r} has no topic {topic!r}; it has: {known}'
            raise RecordingError(msg) from None

    def __contains__(self, topic: object) -> bool:
        """Whether the bag has ``topic``."""
        return topic in self.topics


def _register_bag_types(typestore: Typestore, connections: Iterable[Any]) -> None:
    """Add types the typestore lacks from the message definitions in the bag."""
    missing: dict[str, Any] = {}
    for conn in connections:
        if conn.msgtype in typestore.fielddefs or conn.msgtype in missing:
            continue
        definition = conn.msgdef
        if getattr(definition.format, 'name', '') == 'MSG' and definition.data:
            try:
                missing.update(get_types_from_msg(definition.data, conn.msgtype))
            except Exception:
                continue
    if missing:
        typestore.register({k: v for k, v in missing.items() if k not in typestore.fielddefs})


def _metadata_scalar(text: str, key: str) -> str | None:
    """Return a scalar of the top-level ``rosbag2_bagfile_information`` mapping.

    Only keys at the mapping's own indentation count, so a ``custom_data``
    entry of the same name cannot shadow them.
    """
    head = re.search(r'^rosbag2_bagfile_information:[ \t]*\n([ ]+)\S', text, flags=re.MULTILINE)
    if head is None:
        return None
    indent = head.group(1)
    pattern = rf'^{indent}{re.escape(key)}:[ \t]*[\'"]?([^\'"\s#]+)'
    match = re.search(pattern, text, flags=re.MULTILINE)
    return match.group(1) if match else None


def _describe_storage(path: Path) -> tuple[str, int | None]:
    """Return (storage id, metadata version) of the bag at ``path``."""
    if path.is_dir():
        meta = path / 'metadata.yaml'
        text = meta.read_text(encoding='utf8') if meta.exists() else ''
        storage = _metadata_scalar(text, 'storage_identifier')
        version_text = _metadata_scalar(text, 'version')
        version = int(version_text) if version_text and version_text.isdigit() else None
        if storage is None:
            storage = STORAGE_MCAP if any(path.glob('*.mcap*')) else STORAGE_SQLITE3
        return storage, version
    return (STORAGE_MCAP if path.suffix == '.mcap' else STORAGE_SQLITE3), None


def _message_stamp(msg: Any) -> int | None:
    header = getattr(msg, 'header', None)
    stamp = getattr(header, 'stamp', None)
    if stamp is not None:
        return stamp_to_ns(stamp)
    clock = getattr(msg, 'clock', None)
    if clock is not None and hasattr(clock, 'nanosec'):
        return stamp_to_ns(clock)
    return None


def _collect_series(
    reader: Reader, connections: list[Any], store: Typestore, bag_path: Path
) -> dict[str, TopicSeries]:
    """Deserialize the messages of ``connections`` into one series per topic."""
    msgtypes = {c.topic: c.msgtype for c in connections}
    stamps: dict[str, list[int]] = {topic: [] for topic in msgtypes}
    headers: dict[str, list[int]] = {topic: [] for topic in msgtypes}
    messages: dict[str, list[Any]] = {topic: [] for topic in msgtypes}
    if connections:
        for conn, timestamp, raw in reader.messages(connections=connections):
            try:
                message = deserialize_cdr(store, raw, conn.msgtype)
            except RecordingError as exc:
                msg = f'{conn.topic!r} at {timestamp} ns in {str(bag_path)!r}: {exc}'
                raise RecordingError(msg) from exc
            stamps[conn.topic].append(timestamp)
            header = _message_stamp(message)
            headers[conn.topic].append(timestamp if header is None else header)
            messages[conn.topic].append(message)

    series: dict[str, TopicSeries] = {}
    for topic in sorted(msgtypes):
        stamp_arr = np.asarray(stamps[topic], dtype=np.int64)
        header_arr = np.asarray(headers[topic], dtype=np.int64)
        stamp_arr.setflags(write=False)
        header_arr.setflags(write=False)
        series[topic] = TopicSeries(
            topic=topic,
            msgtype=msgtypes[topic],
            stamps_ns=stamp_arr,
            header_stamps_ns=header_arr,
            messages=messages[topic],
        )
    return series


def read_bag(
    path: str | Path,
    *,
    topics: Iterable[str] | None = None,
    typestore: Typestore | None = None,
) -> BagContents:
    """Read a rosbag2 bag (MCAP or sqlite3, any version rosbags reads).

    Args:
        path: Bag directory (or a bare ``.mcap``/``.db3`` file).
        topics: Only read these topics (default: all).  Names not in the bag
            are an error.
        typestore: Typestore to deserialize with; default a new ROS 2 Jazzy
            store.  Types it lacks are taken from the bag's definitions.

    Returns:
        The bag's contents.

    Raises:
        BagNotFoundError: Nothing at ``path``.
        RecordingError: Unreadable bag, unknown requested topic, or a message
            that cannot be deserialized.
    """
    bag_path = Path(path)
    if not bag_path.exists():
        msg = f'no bag at {str(bag_path)!r}'
        raise BagNotFoundError(msg)
    store = typestore if typestore is not None else default_typestore()
    storage_id, version = _describe_storage(bag_path)
    try:
        reader = Reader(bag_path)
        reader.open()
    except FileNotFoundError as exc:
        msg = f'{str(bag_path)!r} is not a complete rosbag2 bag: {exc}'
        raise BagNotFoundError(msg) from exc
    except (ReaderError, OSError, KeyError, ValueError) as exc:
        msg = f'cannot open bag {str(bag_path)!r}: {exc}'
        raise RecordingError(msg) from exc
    try:
        storage_meta = getattr(reader.storage, 'metadata', None)
        custom = dict(getattr(storage_meta, 'custom', None) or {})
        ros_distro = getattr(storage_meta, 'ros_distro', None)
        connections = list(reader.connections)
        in_bag = {c.topic: c.msgtype for c in connections}
        if topics is not None:
            wanted = set(topics)
            if unknown := sorted(wanted - set(in_bag)):
                msg = f'bag {str(bag_path)!r} has no topic(s) {unknown}; it has {sorted(in_bag)}'
                raise RecordingError(msg)
            connections = [c for c in connections if c.topic in wanted]
        _register_bag_types(store, connections)
        series = _collect_series(reader, connections, store, bag_path)
    except ReaderError as exc:
        msg = f'cannot read bag {str(bag_path)!r}: {exc}'
        raise RecordingError(msg) from exc
    finally:
        reader.close()

    nonempty = [s.stamps_ns for s in series.values() if len(s)]
    start = int(min(a.min() for a in nonempty)) if nonempty else 0
    end = int(max(a.max() for a in nonempty)) if nonempty else 0
    return BagContents(
        path=bag_path,
        storage=storage_id,
        version=version,
        ros_distro=ros_distro,
        custom_metadata=custom,
        topics=series,
        message_count=sum(len(s) for s in series.values()),
        start_ns=start,
        end_ns=end,
        duration_ns=end - start,
    )


# --------------------------------------------------------------------------
# Series -> numpy
# --------------------------------------------------------------------------

_INT_BASES = frozenset(
    {'int8', 'int16', 'int32', 'int64', 'uint8', 'uint16', 'uint32', 'uint64', 'byte', 'char'}
)


def _field_names(obj: Any) -> tuple[str, ...]:
    """Message field names of a rosbags message object (``__msgtype__`` excluded)."""
    names = getattr(type(obj), '__dataclass_fields__', {})
    return tuple(name for name in names if not name.startswith('__'))


def _xyz_fields(msg: Any) -> tuple[str, ...] | None:
    keys = _field_names(msg)
    return keys if keys in (('x', 'y', 'z'), ('x', 'y', 'z', 'w')) else None


def _leaf_value(value: Any, parent: Any, name: str, where: str) -> Any:
    """Convert one resolved field value to something numpy can stack."""
    if isinstance(value, np.ndarray):
        if name == 'data' and hasattr(parent, 'layout'):
            return _apply_layout(value, parent.layout, where)
        return np.array(value)
    msgtype = getattr(value, '__msgtype__', None)
    if msgtype is not None:
        if msgtype in _TIME_TYPES:
            return stamp_to_ns(value)
        if keys := _xyz_fields(value):
            return np.array([float(getattr(value, k)) for k in keys])
        fields_ = ', '.join(_field_names(value))
        msg = f'{where} is a {msgtype} message; pick one of its fields: {fields_}'
        raise RecordingError(msg)
    if isinstance(value, list):
        if value and hasattr(value[0], '__msgtype__'):
            msg = f'{where} is a list of messages; it cannot be turned into an array'
            raise RecordingError(msg)
        return np.asarray(value)
    return value


def _apply_layout(data: np.ndarray, layout: Any, where: str) -> np.ndarray:
    """Shape ``MultiArray`` data by its layout (2+ dims reshape, 1 dim slices)."""
    dims = list(layout.dim)
    offset = int(layout.data_offset)
    if not dims:
        return np.array(data[offset:])
    sizes = tuple(int(d.size) for d in dims)
    count = int(np.prod(sizes))
    if offset + count > data.shape[0]:
        msg = (
            f'{where}: layout {sizes} (offset {offset}) needs {offset + count} values, '
            f'has {data.shape[0]}'
        )
        raise RecordingError(msg)
    return np.array(data[offset : offset + count]).reshape(sizes)


def _resolve(msg: Any, parts: list[str], series: TopicSeries) -> Any:
    value, parent = msg, None
    for i, part in enumerate(parts):
        parent = value
        try:
            value = getattr(value, part)
        except AttributeError:
            here = '.'.join(parts[:i]) or series.msgtype
            fields_ = ', '.join(_field_names(parent)) or '(none)'
            msg_ = (
                f'{series.topic} ({series.msgtype}): {here} has no field {part!r}; '
                f'fields: {fields_}'
            )
            raise RecordingError(msg_) from None
    return _leaf_value(value, parent, parts[-1], f'{series.topic}:{".".join(parts)}')


def _empty_shape(
    series: TopicSeries, parts: list[str], typestore: Typestore
) -> tuple[tuple[int, ...], Any]:
    """Shape and dtype of a field's array for a series without messages."""
    typename = series.msgtype
    node: tuple[Any, Any] = (Nodetype.NAME, typename)
    for i, part in enumerate(parts):
        if node[0] != Nodetype.NAME or node[1] not in typestore.fielddefs:
            msg = f'{series.topic}: {".".join(parts[:i])} is not a message; cannot take {part!r}'
            raise RecordingError(msg)
        fields_ = dict(typestore.fielddefs[node[1]][1])
        if part not in fields_:
            msg = f'{series.topic} ({series.msgtype}) has no field {".".join(parts[: i + 1])!r}'
            raise RecordingError(msg)
        node = fields_[part]
    kind, desc = node
    if kind == Nodetype.NAME:
        if desc in _TIME_TYPES:
            return (0,), np.int64
        sub = [name for name, _ in typestore.fielddefs.get(desc, ((), ()))[1]]
        if tuple(sub) in (('x', 'y', 'z'), ('x', 'y', 'z', 'w')):
            return (0, len(sub)), np.float64
        msg = f'{series.topic}:{".".join(parts)} is a {desc} message; pick one of its fields'
        raise RecordingError(msg)
    if kind == Nodetype.BASE:
        return (0,), (np.int64 if desc[0] in _INT_BASES else np.float64)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return (0, int(desc[1]) if kind == Nodetype.ARRAY else 0), np.float64
    return (0,), np.float64


def series_array(series: TopicSeries, field: str, *, dtype: Any = None) -> np.ndarray:
    """Stack one field of every message of a series into a numpy array.

    ``field`` is a dotted path from the message root.  Leaves convert as:
    ``float64[]`` -> ``(n,)`` per message; Point/Vector3 -> ``(3,)``;
    Quaternion -> ``(4,)`` (x, y, z, w); Time/Duration -> ``int64`` ns;
    scalars as they are; ``MultiArray`` ``data`` -> shaped by its layout
    (two or more dims reshape, so a Jacobian gives ``(N, rows, cols)``; one
    dim gives ``(N, size)``; no dims gives the raw data).

    Examples: ``'position'`` (JointState) -> ``(N, n)``; ``'vector'``
    (Vector3Stamped) -> ``(N, 3)``; ``'point'`` -> ``(N, 3)``;
    ``'pose.position'`` -> ``(N, 3)``; ``'header.stamp'`` -> ``(N,)`` ns;
    ``'data'`` -> ``(N, rows, cols)`` or ``(N, n)``.

    Args:
        series: A series from :func:`read_bag`.
        field: Dotted field path.
        dtype: Optional dtype for the result.

    Returns:
        Array with the message axis first.  An empty series gives a
        zero-length array of the field's natural shape where it is known.

    Raises:
        RecordingError: Unknown field, a field that is a nested message
            without array meaning, or per-message shapes that differ.
    """
    parts = [p for p in field.split('.') if p]
    if not parts:
        msg = 'field must name a message field, e.g. "position" or "pose.position"'
        raise RecordingError(msg)
    if not series.messages:
        shape, natural = _empty_shape(series, parts, default_typestore())
        return np.empty(shape, dtype=dtype or natural)
    values = [_resolve(m, parts, series) for m in series.messages]
    shapes = {np.shape(v) for v in values}
    if len(shapes) > 1:
        msg = (
            f'{series.topic}:{field} changes shape between messages ({sorted(shapes)}); '
            'take messages one by one instead'
        )
        raise RecordingError(msg)
    return np.asarray(np.stack([np.asarray(v) for v in values]), dtype=dtype)
