"""Reading a closed bag back: the interface topics as arrays (:func:`read_bag`).

rosbags' Reader gives the metadata and connections (and sqlite3's messages); MCAP messages come
from whole, CRC-checked chunks (:mod:`~pjm_sim.recording.integrity`), so a damaged bag is named,
never read as different numbers.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from rosbags.interfaces import Connection as BagConnection
from rosbags.rosbag2 import Reader, ReaderError

from pjm_control.interface import (
    JOINT_STATES,
    OPTIONAL_TOPICS,
    ROBOT_DESCRIPTION,
    TOPICS,
    layout_shape,
    time_to_ns,
    topic,
)
from pjm_sim.recording.errors import RecordingError
from pjm_sim.recording.integrity import Damage, mcap_messages, mcap_storage
from pjm_sim.recording.messages import deserialize
from pjm_sim.recording.recovery import recovered_path, unclosed_storage
from pjm_sim.recording.series import BagContents, TopicSeries

__all__ = ['BagContents', 'TopicSeries', 'read_bag', 'read_robot_description']

FloatArray = NDArray[np.float64]


def _xyz(p: Any) -> tuple[float, float, float]:
    return (p.x, p.y, p.z)


def _shaped(msg: Any) -> FloatArray:
    return np.asarray(msg.data).reshape(layout_shape(list(msg.layout.dim), len(msg.data)))


_ARRAYS: dict[str, dict[str, Callable[[Any], Any]]] = {
    'rosgraph_msgs/msg/Clock': {},
    'sensor_msgs/msg/JointState': {'position': lambda m: m.position, 'velocity': lambda m: m.velocity},
    'geometry_msgs/msg/PoseStamped': {'xyz': lambda m: _xyz(m.pose.position),
                                      'xyzw': lambda m: (m.pose.orientation.x, m.pose.orientation.y,
                                                         m.pose.orientation.z, m.pose.orientation.w)},
    'geometry_msgs/msg/PointStamped': {'xyz': lambda m: _xyz(m.point)},
    'geometry_msgs/msg/Vector3Stamped': {'xyz': lambda m: _xyz(m.vector)},
    'std_msgs/msg/Float64MultiArray': {'data': _shaped},
}
"""What :func:`read_bag` takes from each interface message type."""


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
    connections = [c for c in reader.connections if c.topic in {t.name for t in (*TOPICS, *OPTIONAL_TOPICS)}]
    for c in connections:
        if c.msgtype != topic(c.topic).msgtype:
            raise RecordingError(f'{c.topic} is a {c.msgtype} in {str(reader.path)!r}; the interface has '
                                 f'{topic(c.topic).msgtype}')
    return connections


def read_bag(path: str | Path) -> BagContents:
    """Read the interface topics of a rosbag2 bag (MCAP or sqlite3, recorded by either engine).

    Other topics are ignored. MCAP messages come from whole, checksummed chunks only
    (:mod:`~pjm_sim.recording.integrity`); message counts that disagree with metadata.yaml are
    named in :attr:`BagContents.notes`.

    Raises:
        RecordingError: No bag at ``path``, an unreadable or damaged bag (the damage named), an
            interface topic of another type, or a message that does not decode (or whose array
            layout is not the interface's).
    """
    bag_path = Path(path)
    _check_closed(bag_path)
    try:
        with Reader(bag_path) as reader:
            connections = _interface_connections(reader)
            stamps: dict[str, list[int]] = {c.topic: [] for c in connections}
            messages: dict[str, list[Any]] = {c.topic: [] for c in connections}
            for conn, timestamp, raw in _records(reader, bag_path, connections):
                try:
                    msg = deserialize(raw, conn.msgtype)
                except RecordingError as exc:
                    raise RecordingError(f'{conn.topic} at {timestamp} ns in {str(bag_path)!r}: {exc}') from None
                stamp = msg.header.stamp if topic(conn.topic).stamped else None
                stamps[conn.topic].append(timestamp if stamp is None else time_to_ns(stamp.sec, stamp.nanosec))
                messages[conn.topic].append(msg)
            custom = dict(reader.storage.metadata.custom or {})
    except _READ_ERRORS as exc:
        raise _unreadable(bag_path, exc) from None
    notes = tuple(f'{c.topic}: metadata.yaml counts {c.msgcount} messages, the storage holds '
                  f'{len(messages[c.topic])} (the bag was changed after it closed)'
                  for c in connections if c.msgcount != len(messages[c.topic]))
    joint_states = messages.get(JOINT_STATES) or []
    topics = {c.topic: _series(c.msgtype, stamps[c.topic], messages[c.topic], c.topic) for c in connections}
    return BagContents(bag_path, custom, topics, tuple(joint_states[0].name) if joint_states else (), notes)


_READ_ERRORS = (ReaderError, OSError, ValueError, OverflowError, struct.error, KeyError, IndexError, TypeError,
                AttributeError, yaml.YAMLError)
"""What rosbags' Reader raises on a damaged bag (metadata.yaml or MCAP summary)."""


def _records(reader: Reader, bag_path: Path, connections: list[BagConnection],
             ) -> Iterator[tuple[BagConnection, int, bytes | memoryview]]:
    """(connection, bag time, CDR bytes) of the interface messages: MCAP from the whole chunks in file
    order (:func:`~pjm_sim.recording.integrity.mcap_messages`), sqlite3 through rosbags."""
    storage = mcap_storage(bag_path)
    if storage is None:
        yield from (reader.messages(connections=connections) if connections else ())
        return
    by_topic = {c.topic: c for c in connections}
    damage: list[Damage] = []
    for name, timestamp, data in mcap_messages(storage, damage):
        conn = by_topic.get(name)
        if conn is not None:
            yield conn, timestamp, data
    if damage:
        raise RecordingError(damaged_message(bag_path, damage[0]))


def damaged_message(bag_path: Path, damage: Damage) -> str:
    """The one line of a closed bag whose storage is damaged, and what to do."""
    return (f'bag {str(bag_path)!r} is damaged: {damage.describe()}: `pjm report` analyses the whole chunks '
            f'before it (recovered into {str(recovered_path(bag_path))!r}); the bag itself is not changed')


def _unreadable(bag_path: Path, exc: BaseException) -> RecordingError:
    if isinstance(exc, RecordingError):
        return exc
    storage = mcap_storage(bag_path)
    if storage is not None:
        damage: list[Damage] = []
        for _ in mcap_messages(storage, damage):
            pass
        if damage:
            return RecordingError(damaged_message(bag_path, damage[0]))
    why = ' '.join(str(exc).split())  # one line: a YAML error quotes the damaged line under a caret
    return RecordingError(f'cannot read bag {str(bag_path)!r}: {type(exc).__name__}: {why}; its metadata.yaml '
                          f'or storage file is damaged or was changed after the bag closed')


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
    except _READ_ERRORS as exc:
        raise _unreadable(bag_path, exc) from None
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
