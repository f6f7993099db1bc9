"""Reading a closed bag back: the interface topics as arrays (:func:`read_bag`), through rosbags' Reader."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Connection as BagConnection
from rosbags.rosbag2 import Reader, ReaderError

from pjm_control.interface import JOINT_STATES, ROBOT_DESCRIPTION, TOPICS, layout_shape, time_to_ns, topic
from pjm_sim.recording.errors import RecordingError
from pjm_sim.recording.messages import deserialize
from pjm_sim.recording.recovery import recovered_path, unclosed_storage

__all__ = ['BagContents', 'TopicSeries', 'read_bag', 'read_robot_description']

FloatArray = NDArray[np.float64]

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
    try:
        with Reader(bag_path) as reader:
            connections = _interface_connections(reader)
            stamps: dict[str, list[int]] = {c.topic: [] for c in connections}
            messages: dict[str, list[Any]] = {c.topic: [] for c in connections}
            for conn, timestamp, raw in (reader.messages(connections=connections) if connections else ()):
                try:
                    msg = deserialize(raw, conn.msgtype)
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
    try:
        with Reader(bag_path) as reader:
            connections = [c for c in reader.connections if c.topic == ROBOT_DESCRIPTION]
            for conn, _, raw in (reader.messages(connections=connections) if connections else ()):
                return str(deserialize(raw, conn.msgtype).data)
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
