"""Recording and read-back of the interface topics, ROS-free: a thin layer over rosbags.

:class:`BagWriter` (a rosbag2 version 9 ``Writer``, MCAP or sqlite3) writes the recorder node's raw
CDR bytes or the core engine's :class:`MessageFactory` messages, with equal value bytes for equal
content; :func:`read_bag` returns the arrays the analysis needs. What a run's bag holds: README,
"Running scenarios: `pjm`"; topics, layouts and stamps: :mod:`pjm_control.interface`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Connection, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Point as Point
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__PointStamped as PointStamped
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Pose as Pose
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__PoseStamped as PoseStamped
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Quaternion as Quaternion
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Vector3 as Vector3
from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Vector3Stamped as Vector3Stamped
from rosbags.typesys.stores.ros2_jazzy import rosgraph_msgs__msg__Clock as Clock
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as Float64MultiArray
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayDimension as MultiArrayDimension
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as MultiArrayLayout

from pjm_control.interface import (
    JOINT_STATES,
    QOS_PUBLISH,
    TOPICS,
    ArrayDim,
    QosSpec,
    layout_shape,
    matrix_layout,
    ns_to_time,
    time_to_ns,
    topic,
    vector_layout,
)

__all__ = [
    'BagContents',
    'BagExistsError',
    'BagWriter',
    'MessageFactory',
    'RecordingError',
    'TopicSeries',
    'offered_qos',
    'read_bag',
]

FloatArray = NDArray[np.float64]
_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration as Jazzy writes it


class RecordingError(Exception):
    """A bag cannot be written or read as asked."""


class BagExistsError(RecordingError, FileExistsError):
    """The bag path exists already: bags are never overwritten."""


def _typestore() -> Typestore:
    return get_typestore(Stores.ROS2_JAZZY)


def offered_qos(spec: QosSpec) -> Qos:
    """The rosbag2 offered-QoS entry of a publisher with ``spec`` (keep-last, volatile, no deadline)."""
    reliability = QosReliability.RELIABLE if spec.reliable else QosReliability.BEST_EFFORT
    return Qos(history=QosHistory.KEEP_LAST, depth=spec.depth, reliability=reliability,
               durability=QosDurability.VOLATILE, deadline=_INFINITE, lifespan=_INFINITE,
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


# --------------------------------------------------------------------------- writing

class BagWriter:
    """One new rosbag2 bag (version 9), open from construction until :meth:`close` or the ``with`` exit.

    Args:
        path: Bag directory to create; it must not exist (missing parents are created).
        topics: Interface topic names to register (default: all of :data:`~pjm_control.interface.TOPICS`).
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
        for key, value in (custom_metadata or {}).items():
            self.set_custom_metadata(key, value)
        try:
            self._writer.open()
        except WriterError:  # the path appeared meanwhile
            raise BagExistsError(self._exists()) from None
        self._store, qos = _typestore(), [offered_qos(QOS_PUBLISH)]
        self._connections = {t.name: self._writer.add_connection(t.name, t.msgtype, typestore=self._store,
                                                                 offered_qos_profiles=qos) for t in specs}
        self._counts = dict.fromkeys(self._connections, 0)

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

    def write_raw(self, topic_name: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write CDR bytes (encapsulation header included) as they are, e.g. from a raw subscription."""
        self._writer.write(self._connection(topic_name), int(timestamp_ns), data)
        self._counts[topic_name] += 1

    def write(self, topic_name: str, timestamp_ns: int, msg: object) -> None:
        """Serialize a typestore message (:class:`MessageFactory`) as little-endian CDR and write it."""
        connection = self._connection(topic_name)
        data = self._store.serialize_cdr(msg, connection.msgtype, little_endian=True)
        self._writer.write(connection, int(timestamp_ns), data)
        self._counts[topic_name] += 1

    def _connection(self, topic_name: str) -> Connection:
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

    def __enter__(self) -> BagWriter:
        """The open writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag, also when an exception (or Ctrl-C) is propagating."""
        self.close()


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


def _interface_connections(reader: Reader) -> list[Connection]:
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
        raise RecordingError(f'cannot read bag {str(bag_path)!r}: {exc}') from None
    joint_states = messages.get(JOINT_STATES) or []
    topics = {c.topic: _series(c.msgtype, stamps[c.topic], messages[c.topic], c.topic) for c in connections}
    return BagContents(bag_path, custom, topics, tuple(joint_states[0].name) if joint_states else ())
