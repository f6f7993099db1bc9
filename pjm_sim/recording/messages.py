"""The interface messages as Jazzy typestore objects, and their CDR bytes through rosbags.

:class:`MessageFactory` builds the messages whose rosbags CDR (:func:`serialize`) *is* a bag's
content; the packers (:mod:`pjm_sim.recording.packers`) produce the same bytes faster, and are
checked against these. The viewer messages take any object with the fields of
:class:`pjm_sim.visualization.Transform` and :class:`~pjm_sim.visualization.Marker`
(:class:`TransformLike`, :class:`MarkerLike`): this package does not import the viewer's.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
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

from pjm_control.interface import ROBOT_DESCRIPTION, ArrayDim, matrix_layout, ns_to_time, topic, vector_layout
from pjm_sim.recording.errors import RecordingError

__all__ = ['MarkerLike', 'MessageFactory', 'TransformLike', 'deserialize', 'serialize']

FloatArray = NDArray[np.float64]


class TransformLike(Protocol):
    """A transform between two frames (:class:`pjm_sim.visualization.Transform`)."""

    @property
    def parent(self) -> str: ...
    @property
    def child(self) -> str: ...
    @property
    def translation(self) -> Sequence[float]: ...
    @property
    def rotation(self) -> Sequence[float]: ...


class MarkerLike(Protocol):
    """One marker's content (:class:`pjm_sim.visualization.Marker`): ``kind`` ``'sphere'`` or ``'line_strip'``."""

    @property
    def ns(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def points(self) -> Sequence[Sequence[float]]: ...
    @property
    def scale(self) -> float: ...
    @property
    def color(self) -> Sequence[float]: ...


@functools.cache
def _typestore() -> Typestore:
    """The Jazzy typestore (built once: it takes ~7 ms; nothing here registers types into it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def serialize(msg: object, msgtype: str) -> bytes:
    """Little-endian CDR of a typestore message, as :meth:`~pjm_sim.recording.BagWriter.write` stores it
    (a node publishes these bytes as they are: the bag then holds the same bytes whichever engine
    recorded it)."""
    return bytes(_typestore().serialize_cdr(msg, msgtype, little_endian=True))


def deserialize(raw: bytes | memoryview, msgtype: str) -> Any:
    """A typestore message from CDR bytes as a subscription hands them over, trailing bytes ignored.

    rclpy/Fast-DDS buffers may end in more slack than the 3 bytes ``deserialize_cdr`` accepts. A
    buffer cut by whole 4-byte words still decodes to the same message until the cut reaches the
    message (every read is bounds-checked and fails then), so the longest cut that decodes is it.

    Raises:
        RecordingError: the bytes do not decode as ``msgtype``.
    """
    store = _typestore()
    view = memoryview(raw)
    first: SerdeError | None = None
    for end in range(len(view), 3, -4):
        try:
            return store.deserialize_cdr(view[:end], msgtype)
        except SerdeError as exc:
            first = first or exc
    raise RecordingError(f'cannot decode a {msgtype}: {first}')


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


def _marker(header: Header, m: MarkerLike) -> RosMarker:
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
    """The interface messages as Jazzy typestore objects, for :meth:`~pjm_sim.recording.BagWriter.write`.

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
    def tf_message(stamp_ns: int, transforms: Iterable[TransformLike]) -> TFMessage:
        """``tf2_msgs/TFMessage`` of :class:`~pjm_sim.visualization.Transform` s, all stamped ``stamp_ns``."""
        sec, nanosec = ns_to_time(stamp_ns)
        return TFMessage(transforms=[TransformStamped(
            header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=t.parent), child_frame_id=t.child,
            transform=GeoTransform(translation=Vector3(x=t.translation[0], y=t.translation[1], z=t.translation[2]),
                                   rotation=Quaternion(x=t.rotation[0], y=t.rotation[1], z=t.rotation[2],
                                                       w=t.rotation[3])))
            for t in transforms])

    @staticmethod
    def marker_array(stamp_ns: int, frame_id: str, markers: Iterable[MarkerLike]) -> MarkerArray:
        """``visualization_msgs/MarkerArray`` of :class:`~pjm_sim.visualization.Marker` s (id 0 in each ns)."""
        header = _header(stamp_ns, frame_id)
        items: list[Any] = [_marker(header, m) for m in markers]
        return MarkerArray(markers=items)
