"""Per-step messages packed straight from the numbers: rosbags' bytes, without message objects.

One mechanism for every per-step message type: a :class:`Layout` (one row of a table) says how a
call's arguments split into a *layout key* (the strings and lengths that fix where every byte
goes), a stamp and *runs* of float64 values, and how :class:`~pjm_sim.recording.MessageFactory`
builds the same message. For each new key, :class:`Packer` serializes a probe message (sentinel
stamp and values) with rosbags and finds where the sentinels landed: that serialization is the
template, and packing is copying it and writing the numbers in with :mod:`struct` at those offsets.
The first message of every key is then encoded both ways and compared: equal, the template serves
that key from then on; different (or a sentinel not found once), rosbags does. So the bytes are
always those of :func:`~pjm_sim.recording.serialize` of the factory's message.

The marker arrays (every ``marker_period``, layouts that change as the trace grows) simply go
through rosbags (:class:`MarkerSerializer`).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from pjm_sim.recording.errors import RecordingError
from pjm_sim.recording.messages import MarkerLike, MessageFactory, TransformLike, _floats, serialize

__all__ = [
    'ClockSerializer',
    'JointStateSerializer',
    'Layout',
    'MarkerSerializer',
    'MatrixSerializer',
    'Packer',
    'PointStampedSerializer',
    'PoseStampedSerializer',
    'TfSerializer',
    'Vector3StampedSerializer',
    'VectorSerializer',
]

_NS_PER_S = 1_000_000_000
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: sec, nanosec
_PROBE_NS = 1_234_567_890 * _NS_PER_S + 987_654_321  # a stamp no real message of a template has
Runs = tuple[Any, ...]
"""The float64 runs of one message, in message order: float64 arrays (row-major) or sequences of floats."""


@dataclass(frozen=True)
class Layout:
    """How one message type is packed (a row of the table below).

    Attributes:
        msgtype: The ROS message type.
        split: The packer's call arguments -> (layout key, stamp [ns], runs).
        build: (layout key, stamp, runs) -> :class:`~pjm_sim.recording.MessageFactory`'s message.
    """

    msgtype: str
    split: Callable[..., tuple[Hashable, int, Runs]]
    build: Callable[[Any, int, Runs], object]


class _Template:
    """rosbags' bytes of one layout cut at the stamps and runs: the constant pieces around them."""

    __slots__ = ('head', 'size', 'slots', 'stamped')

    def __init__(self, data: bytes, stamps: tuple[int, ...], runs: tuple[tuple[int, int, int], ...]) -> None:
        spans = sorted([(start, start + _STAMP.size, -1) for start in stamps] + [(a, b, i) for i, a, b in runs])
        ends = [a for a, _, _ in spans[1:]] + [len(data)]
        self.head = data[:spans[0][0]] if spans else data
        # (run index or -1 for the stamp, struct of the run's floats, the constant bytes after it)
        self.slots = tuple((i, struct.Struct(f'<{(b - a) // 8}d'), data[b:end]) for (a, b, i), end in zip(spans, ends))
        self.size = len(data)
        self.stamped = bool(stamps)

    def fill(self, stamp_ns: int, runs: Runs) -> bytes:
        """The message of ``stamp_ns`` and ``runs`` (their lengths are the template's)."""
        stamp = _STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)) if self.stamped else b''
        out = [self.head]
        append = out.append
        for i, floats, after in self.slots:
            if i < 0:
                append(stamp)
            else:
                values = runs[i]
                append(values.astype('<f8', copy=False).tobytes() if type(values) is np.ndarray  # every bit kept
                       else floats.pack(*values))
            append(after)
        data = b''.join(out)
        if len(data) != self.size:  # an array of another length than the layout's
            raise RecordingError(f'{self.size}-byte message layout: a float array has the wrong length '
                                 f'({[len(r) for r in runs]}); give the lengths of the first message')
        return data


def _template(layout: Layout, key: Hashable, lengths: tuple[int, ...]) -> _Template | None:
    """The template of ``key``'s layout from rosbags' bytes of a probe message (None if a sentinel is
    not found exactly once: rosbags then serves the layout)."""
    rng = np.random.default_rng(len(lengths))
    probe = tuple(rng.uniform(1e3, 1e6, size=n) for n in lengths)  # random mantissas: never in the rest
    data = serialize(layout.build(key, _PROBE_NS, probe), layout.msgtype)
    stamp = _STAMP.pack(*divmod(_PROBE_NS, _NS_PER_S))
    stamps: list[int] = []
    at = data.find(stamp)
    while at >= 0:
        stamps.append(at)
        at = data.find(stamp, at + len(stamp))
    runs = []
    for i, values in enumerate(probe):
        if values.size:
            raw = values.astype('<f8').tobytes()
            if data.count(raw) != 1:
                return None
            start = data.index(raw)
            runs.append((i, start, start + len(raw)))
    return _Template(data, tuple(stamps), tuple(runs))


class Packer:
    """The CDR bytes of one message type (its :attr:`LAYOUT`), one checked template per layout key.

    Call an instance with the arguments of the :class:`~pjm_sim.recording.MessageFactory` method
    of the same message; a subclass names the layout.
    """

    LAYOUT: ClassVar[Layout]
    MSGTYPE: ClassVar[str]

    def __init_subclass__(cls) -> None:
        """Give each subclass its layout's message type as :attr:`MSGTYPE`."""
        super().__init_subclass__()
        if 'LAYOUT' in cls.__dict__:
            cls.MSGTYPE = cls.LAYOUT.msgtype

    def __init__(self) -> None:
        self._split = self.LAYOUT.split
        self._fills: dict[Hashable, Callable[[int, Runs], bytes]] = {}
        self._slow: set[Hashable] = set()  # the keys rosbags serves

    def __call__(self, *args: Any) -> bytes:
        """The CDR bytes of the factory's message of ``args``."""
        key, stamp, runs = self._split(*args)
        fill = self._fills.get(key)
        if fill is None:
            fill = self._checked(key, stamp, runs)
        return fill(stamp, runs)

    def _checked(self, key: Hashable, stamp: int, runs: Runs) -> Callable[[int, Runs], bytes]:
        """The packer of a new key: its template if it gives rosbags' bytes of this message, else rosbags."""
        fast = self._compile(key, tuple(int(np.size(r)) for r in runs))
        fill = fast if fast is not None and fast(stamp, runs) == self._fallback(stamp, runs, key=key) else None
        if fill is None:
            self._slow.add(key)

            def fill(stamp_ns: int, values: Runs) -> bytes:
                return self._fallback(stamp_ns, values, key=key)
        self._fills[key] = fill
        return fill

    def _compile(self, key: Hashable, lengths: tuple[int, ...]) -> Callable[[int, Runs], bytes] | None:
        template = _template(self.LAYOUT, key, lengths)
        return None if template is None else template.fill

    def _fallback(self, stamp_ns: int, runs: Runs, *, key: Hashable) -> bytes:
        return serialize(self.LAYOUT.build(key, stamp_ns, runs), self.LAYOUT.msgtype)

    @property
    def exact(self) -> dict[Hashable, bool]:
        """Layout key -> whether its template serves it (False: it fell back to rosbags)."""
        return {key: key not in self._slow for key in self._fills}


class _Frame(NamedTuple):
    """A transform rebuilt from a /tf layout key and its run (``x y z qx qy qz qw``)."""

    parent: str
    child: str
    translation: tuple[float, ...]
    rotation: tuple[float, ...]


def _matrix(matrix: object) -> tuple[Hashable, int, Runs]:
    m = np.asarray(matrix, dtype=np.float64)
    if m.ndim != 2:
        raise RecordingError(f'matrix_msg: give a 2-D array, got shape {m.shape}')
    return m.shape, 0, (m,)  # tobytes() is row-major


def _tf(stamp_ns: int, transforms: Iterable[TransformLike]) -> tuple[Hashable, int, Runs]:
    transforms = list(transforms)
    return (tuple((t.parent, t.child) for t in transforms), stamp_ns,
            tuple((*t.translation, *t.rotation) for t in transforms))


def _vector(values: object) -> tuple[Hashable, int, Runs]:
    data = _floats(values)
    return data.shape[0], 0, (data,)


def _joint_state(stamp_ns: int, names: Iterable[str], position: object, velocity: object,
                 ) -> tuple[Hashable, int, Runs]:
    pos, vel = _floats(position), _floats(velocity)
    return (tuple(names), pos.shape[0], vel.shape[0]), stamp_ns, (pos, vel)


_F = MessageFactory
_CLOCK = Layout('rosgraph_msgs/msg/Clock', lambda stamp_ns: (None, stamp_ns, ()),
               lambda key, stamp, runs: _F.clock(stamp))
_JOINT_STATE = Layout('sensor_msgs/msg/JointState', _joint_state,
                     lambda key, stamp, runs: _F.joint_state(stamp, key[0], *runs))
_POSE_STAMPED = Layout('geometry_msgs/msg/PoseStamped',
                      lambda stamp_ns, frame_id, position, orientation_xyzw: (
                          frame_id, stamp_ns, ((*position, *orientation_xyzw),)),
                      lambda key, stamp, runs: _F.pose_stamped(stamp, key, runs[0][:3], runs[0][3:]))
_POINT_STAMPED = Layout('geometry_msgs/msg/PointStamped', lambda stamp_ns, frame_id, xyz: (frame_id, stamp_ns, (xyz,)),
                       lambda key, stamp, runs: _F.point_stamped(stamp, key, runs[0]))
_VECTOR3_STAMPED = Layout('geometry_msgs/msg/Vector3Stamped',
                         lambda stamp_ns, frame_id, xyz: (frame_id, stamp_ns, (xyz,)),
                         lambda key, stamp, runs: _F.vector3_stamped(stamp, key, runs[0]))
_VECTOR = Layout('std_msgs/msg/Float64MultiArray', _vector,
                lambda key, stamp, runs: _F.vector_msg(runs[0]))
_MATRIX = Layout('std_msgs/msg/Float64MultiArray', _matrix,
                lambda key, stamp, runs: _F.matrix_msg(np.reshape(runs[0], key)))
_TF = Layout('tf2_msgs/msg/TFMessage', _tf,
            lambda key, stamp, runs: _F.tf_message(stamp, [_Frame(p, c, tuple(r[:3]), tuple(r[3:]))
                                                          for (p, c), r in zip(key, runs)]))
"""The table: one :class:`Layout` per per-step message type."""


class ClockSerializer(Packer):
    """``rosgraph_msgs/Clock`` (:meth:`MessageFactory.clock`): call it with ``stamp_ns``."""

    LAYOUT = _CLOCK


class JointStateSerializer(Packer):
    """``sensor_msgs/JointState`` (:meth:`MessageFactory.joint_state`): ``stamp_ns, names, position, velocity``."""

    LAYOUT = _JOINT_STATE


class PoseStampedSerializer(Packer):
    """``geometry_msgs/PoseStamped`` (:meth:`MessageFactory.pose_stamped`): ``stamp_ns, frame_id, xyz, xyzw``
    (exactly three and four values)."""

    LAYOUT = _POSE_STAMPED


class PointStampedSerializer(Packer):
    """``geometry_msgs/PointStamped`` (:meth:`MessageFactory.point_stamped`): ``stamp_ns, frame_id, xyz``."""

    LAYOUT = _POINT_STAMPED


class Vector3StampedSerializer(Packer):
    """``geometry_msgs/Vector3Stamped`` (:meth:`MessageFactory.vector3_stamped`): ``stamp_ns, frame_id, xyz``."""

    LAYOUT = _VECTOR3_STAMPED


class VectorSerializer(Packer):
    """``std_msgs/Float64MultiArray`` of a vector (:meth:`MessageFactory.vector_msg`): ``values`` (flattened)."""

    LAYOUT = _VECTOR


class MatrixSerializer(Packer):
    """``std_msgs/Float64MultiArray`` of a 2-D matrix, row-major (:meth:`MessageFactory.matrix_msg`): ``matrix``.

    Raises ``RecordingError`` for a matrix that is not 2-D, as the factory does.
    """

    LAYOUT = _MATRIX


class TfSerializer(Packer):
    """``tf2_msgs/TFMessage`` (:meth:`MessageFactory.tf_message`): ``stamp_ns, transforms``; one layout per
    sequence of frames (fixed by the robot)."""

    LAYOUT = _TF


class MarkerSerializer:
    """``visualization_msgs/MarkerArray`` (:meth:`MessageFactory.marker_array`) through rosbags: sent every
    ``marker_period`` with a trace that grows, it has no fixed layout to pack."""

    MSGTYPE: ClassVar[str] = 'visualization_msgs/msg/MarkerArray'

    def __call__(self, stamp_ns: int, frame_id: str, markers: Iterable[MarkerLike]) -> bytes:
        """The CDR bytes of the marker array of ``markers``."""
        return serialize(MessageFactory.marker_array(stamp_ns, frame_id, markers), self.MSGTYPE)
