"""What a viewer needs to draw a run, ROS-free: robot description, TF transforms and markers.

* :class:`RobotModel` reads the simulated URDF once and gives

  - :attr:`~RobotModel.description`: the text of /robot_description. Mesh file names that are
    relative or ``package://`` paths PyBullet resolved next to the URDF become absolute
    ``file://`` URIs, so RViz and Foxglove on this machine find them; the bundled youBot has
    primitives only. The *virtual base chain* (below) is cut out, so the description is rooted
    at the robot's first link with geometry (youBot: ``base_link``).
  - :meth:`~RobotModel.static_transforms` (/tf_static) and :meth:`~RobotModel.transforms`
    (/tf, one per state): parent -> child of every URDF joint, as ``robot_state_publisher``
    computes them (joint origin, then the joint's motion by its /joint_states position), plus
    ``frame_id`` (``odom``) -> the description's root. That last transform is the virtual base
    chain composed: the URDF root and the joints from it through links without geometry
    (youBot: ``world`` -> base_x -> base_y -> base_yaw -> ``base_link``), i.e. the base joints
    x, y, yaw become ``odom -> base_link``, as a mobile robot's odometry publishes it. A URDF
    whose root has geometry (the iiwa) gets a static identity ``odom -> root``: the simulator
    places the root at the origin. The cut joints stay in the description inside an XML comment
    (:data:`BASE_CHAIN_COMMENT`, which URDF parsers skip), so that the TF can be derived again
    from the description and /joint_states alone (the recorder, ``pjm report``).

* :class:`MarkerTrail` gives the /pjm/markers content at a state: the goal chi_d(k) (sphere),
  the reference path planned over the run (line strip) and the end-effector trace so far
  (line strip), sampled every ``marker_period`` of sim time, more sparsely when the path would have
  more than :data:`MAX_PATH_POINTS` points, and the trace keeps its last :data:`MAX_TRACE_POINTS`:
  a long run's markers stay small.

Both engines and the nodes use these, so a bag carries the same bytes whichever recorded it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pjm_control.rotation import IDENTITY, Quat, Vec3, compose, quat_from_rpy, quat_mul

__all__ = [
    'BASE_CHAIN_COMMENT',
    'GOAL_FRAME',
    'MAX_PATH_POINTS',
    'MAX_TRACE_POINTS',
    'MARKER_GOAL',
    'MARKER_PATH',
    'MARKER_TRACE',
    'Marker',
    'MarkerTrail',
    'RobotModel',
    'Transform',
    'UrdfError',
    'compose',
    'goal_transform',
    'marker_every',
]

FloatArray = NDArray[np.float64]
_Quat = Quat
_Vec = Vec3
_Point = Sequence[float] | NDArray[np.float64]  # a position as numpy or plain floats

MAX_PATH_POINTS = 200
"""At most this many points in the planned reference path (sampled evenly over the run)."""
MAX_TRACE_POINTS = 500
"""At most this many points in the end-effector trace (the latest ones; sampled like the path)."""
MARKER_GOAL, MARKER_PATH, MARKER_TRACE = 'goal', 'reference_path', 'ee_trace'
GOAL_FRAME = 'pjm_goal'
"""TF frame of the goal pose (task pose, doc/pose.md), child of the reference's frame: its own /tf message
per state, after the robot's (the recorder derives it from /pjm/reference_pose on the node graph; the
reference node also broadcasts it live where ``tf2_msgs`` is importable)."""
"""Marker namespaces (each holds one marker, id 0)."""
BASE_CHAIN_COMMENT = 'pjm_base_chain'
"""First word of the description's comment that keeps the joints composed into ``frame_id -> root``."""
_MOVING = ('revolute', 'continuous', 'prismatic')


class UrdfError(ValueError):
    """The URDF cannot be parsed into a kinematic tree (names the file and what is wrong)."""


# --------------------------------------------------------------------------- rigid transforms

class Transform(NamedTuple):
    """One TF transform: the pose of frame ``child`` in frame ``parent`` (a tuple: cheap at every state).

    Attributes:
        parent: Parent frame id.
        child: Child frame id.
        translation: (x, y, z) [m].
        rotation: Unit quaternion (x, y, z, w).
    """

    parent: str
    child: str
    translation: _Vec
    rotation: _Quat


# --------------------------------------------------------------------------- URDF

@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: tuple[_Vec, _Quat]
    axis: _Vec

    def motion(self, q: float) -> tuple[_Vec, _Quat]:
        """The joint's motion at position ``q`` (rad or m), in the joint frame."""
        if self.kind == 'prismatic':
            return (self.axis[0] * q, self.axis[1] * q, self.axis[2] * q), IDENTITY
        if self.kind in ('revolute', 'continuous'):
            s = math.sin(q / 2)
            return (0.0, 0.0, 0.0), (self.axis[0] * s, self.axis[1] * s, self.axis[2] * s, math.cos(q / 2))
        return (0.0, 0.0, 0.0), IDENTITY

    def pose(self, q: float) -> tuple[_Vec, _Quat]:
        """Child frame in the parent frame at position ``q``."""
        if self.kind in ('revolute', 'continuous'):  # a pure rotation after the origin
            s = math.sin(q / 2)
            ax, ay, az = self.axis
            return self.origin[0], quat_mul(self.origin[1], (ax * s, ay * s, az * s, math.cos(q / 2)))
        return compose(self.origin, self.motion(q)) if self.kind == 'prismatic' else self.origin


def _floats(text: str | None, default: _Vec, what: str) -> _Vec:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise UrdfError(f'{what}: {text!r} is not three numbers') from None
    if len(values) != 3:
        raise UrdfError(f'{what}: {text!r} is not three numbers')
    return (values[0], values[1], values[2])


def _parse_joint(element: ET.Element) -> _Joint:
    name = element.get('name', '')
    parent, child = element.find('parent'), element.find('child')
    if parent is None or child is None:
        raise UrdfError(f'joint {name!r} has no parent or child link')
    origin = element.find('origin')
    xyz = _floats(origin.get('xyz') if origin is not None else None, (0.0, 0.0, 0.0), f'joint {name!r} origin')
    rpy = _floats(origin.get('rpy') if origin is not None else None, (0.0, 0.0, 0.0), f'joint {name!r} origin')
    axis_el = element.find('axis')
    axis = _floats(axis_el.get('xyz') if axis_el is not None else None, (1.0, 0.0, 0.0), f'joint {name!r} axis')
    norm = math.sqrt(sum(a * a for a in axis)) or 1.0
    return _Joint(name, element.get('type', 'fixed'), parent.get('link', ''), child.get('link', ''),
                  (xyz, quat_from_rpy(*rpy)), (axis[0] / norm, axis[1] / norm, axis[2] / norm))


def _resolve_meshes(root: ET.Element, base: Path) -> None:
    """Rewrite mesh file names as absolute ``file://`` URIs where the file exists here."""
    for mesh in root.iter('mesh'):
        name = mesh.get('filename', '')
        if name.startswith('file://'):
            continue
        found = next((c for c in _mesh_candidates(name, base) if c.is_file()), None)
        if found is not None:
            mesh.set('filename', found.as_uri())


def _mesh_candidates(name: str, base: Path) -> list[Path]:
    """Where a mesh reference may point, relative to the URDF's folder ``base``.

    ``package://pkg/path`` is ``path`` inside package ``pkg`` (ROS), but PyBullet-style URDFs
    also write ``package://path`` relative to the URDF (pybullet_data's Panda): both are tried,
    in the URDF's folder and its parents.
    """
    if not name.startswith('package://'):
        return [(base / name).resolve()]
    rest = name[len('package://'):]
    tails = [rest] + ([rest.split('/', 1)[1]] if '/' in rest else [])
    return [(folder / tail).resolve() for tail in tails for folder in (base, *base.parents[:2])]


@dataclass(frozen=True)
class RobotModel:
    """The simulated robot's kinematic tree, as a viewer needs it (see the module docstring).

    Build with :meth:`from_urdf` (a file) or :meth:`from_description` (the /robot_description
    text, e.g. read back from a bag).

    Attributes:
        frame_id: The world frame (``odom``).
        root: Root link of :attr:`description` (youBot: ``base_link``).
        description: The /robot_description URDF text.
        base_joints: Joints of the virtual base chain, composed into ``frame_id -> root``.
    """

    frame_id: str
    root: str
    description: str
    base_joints: tuple[_Joint, ...]
    joints: tuple[_Joint, ...] = field(repr=False)

    @classmethod
    def from_urdf(cls, path: str | Path, *, frame_id: str = 'odom') -> RobotModel:
        """Read a URDF file (mesh paths are resolved relative to it).

        Raises:
            UrdfError: unreadable, not a URDF, or not one tree.
        """
        path = Path(path)
        try:
            root = ET.fromstring(path.read_text(encoding='utf-8'))
        except (OSError, ET.ParseError) as exc:
            raise UrdfError(f'{path}: cannot read the URDF: {exc}') from None
        _resolve_meshes(root, path.resolve().parent)
        return cls._from_tree(root, frame_id=frame_id, source=str(path))

    @classmethod
    def from_description(cls, text: str, *, frame_id: str = 'odom') -> RobotModel:
        """Read a /robot_description text (already cut and resolved: no base chain remains)."""
        parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
        try:
            root = ET.fromstring(text, parser=parser)
            kept = [el for el in root if callable(el.tag) and (el.text or '').split()[:1] == [BASE_CHAIN_COMMENT]]
            base = [_parse_joint(j) for c in kept
                    for j in ET.fromstring(f'<c>{(c.text or "").split(None, 1)[1]}</c>').findall('joint')]
        except (ET.ParseError, IndexError) as exc:
            raise UrdfError(f'/robot_description: not a URDF: {exc}') from None
        model = cls._from_tree(root, frame_id=frame_id, source='/robot_description')
        if not base:
            return model
        return cls(frame_id, model.root, text, tuple(base), model.joints)

    @classmethod
    def _from_tree(cls, robot: ET.Element, *, frame_id: str, source: str) -> RobotModel:
        if robot.tag != 'robot':
            raise UrdfError(f'{source}: the root element is <{robot.tag}>, not <robot>')
        links = {el.get('name', ''): el for el in robot.findall('link')}
        joints = [_parse_joint(el) for el in robot.findall('joint')]
        children = {j.child for j in joints}
        roots = [name for name in links if name not in children]
        if len(roots) != 1:
            raise UrdfError(f'{source}: the links form {len(roots)} trees (roots {roots}), need one')
        chain = _base_chain(roots[0], links, joints)
        cut = {j.name for j in chain}
        root = chain[-1].child if chain else roots[0]
        if chain:
            dropped = {roots[0]} | {j.child for j in chain[:-1]}
            removed = []
            for el in list(robot):
                if (el.tag == 'joint' and el.get('name') in cut) or (el.tag == 'link' and el.get('name') in dropped):
                    robot.remove(el)
                    if el.tag == 'joint':
                        el.tail = None
                        removed.append(ET.tostring(el, encoding='unicode'))
            robot.insert(0, ET.Comment(f' {BASE_CHAIN_COMMENT} {"".join(removed)} '))
        description = ET.tostring(robot, encoding='unicode')
        kept = tuple(j for j in joints if j.name not in cut)
        return cls(frame_id, root, description, tuple(chain), kept)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every movable joint (base chain first), the names /joint_states must carry."""
        return tuple(j.name for j in (*self.base_joints, *self.joints) if j.kind in _MOVING)

    @property
    def base_moves(self) -> bool:
        """Whether ``frame_id -> root`` is a moving (/tf) transform."""
        return any(j.kind in _MOVING for j in self.base_joints)

    def static_transforms(self) -> list[Transform]:
        """The /tf_static transforms: every fixed joint (and ``frame_id -> root`` if it never moves)."""
        out = [] if self.base_moves or self.root == self.frame_id else [self._base({})]
        out += [_transform(j, 0.0) for j in self.joints if j.kind not in _MOVING]
        return out

    def transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """The /tf transforms at joint ``positions`` (name -> value; a missing joint is at 0)."""
        out = [self._base(positions)] if self.base_moves else []
        out += [_transform(j, float(positions.get(j.name, 0.0))) for j in self.joints if j.kind in _MOVING]
        return out

    def link_poses(self, positions: Mapping[str, float]) -> dict[str, tuple[_Vec, _Quat]]:
        """Pose of every link of the description in ``frame_id``, composed as a TF listener would."""
        tree = {t.child: t for t in [*self.static_transforms(), *self.transforms(positions)]}
        poses: dict[str, tuple[_Vec, _Quat]] = {self.frame_id: ((0.0, 0.0, 0.0), IDENTITY)}

        def pose(frame: str) -> tuple[_Vec, _Quat]:
            if frame not in poses:
                t = tree[frame]
                poses[frame] = compose(pose(t.parent), (t.translation, t.rotation))
            return poses[frame]

        for child in tree:
            pose(child)
        return poses

    def _base(self, positions: Mapping[str, float]) -> Transform:
        pose: tuple[_Vec, _Quat] = ((0.0, 0.0, 0.0), IDENTITY)
        for j in self.base_joints:
            pose = compose(pose, j.pose(float(positions.get(j.name, 0.0))))
        return Transform(self.frame_id, self.root, *pose)


def _transform(joint: _Joint, q: float) -> Transform:
    return Transform(joint.parent, joint.child, *joint.pose(q))


def _base_chain(root: str, links: Mapping[str, ET.Element], joints: Sequence[_Joint]) -> list[_Joint]:
    """The joints from ``root`` through links without geometry, each the only joint of its parent."""
    chain: list[_Joint] = []
    link = root
    while links[link].find('visual') is None:
        out = [j for j in joints if j.parent == link]
        if len(out) != 1:
            break
        chain.append(out[0])
        link = out[0].child
    return chain


# --------------------------------------------------------------------------- markers

@dataclass(frozen=True)
class Marker:
    """One visualization_msgs/Marker's content, ROS-free.

    Attributes:
        ns: Namespace (:data:`MARKER_GOAL`, :data:`MARKER_PATH`, :data:`MARKER_TRACE`).
        kind: ``'sphere'`` or ``'line_strip'``.
        points: Sphere centre (one point) or the line's points, [m].
        scale: Sphere diameter or line width [m].
        color: (r, g, b, a) in [0, 1].
    """

    ns: str
    kind: str
    points: tuple[_Vec, ...]
    scale: float
    color: tuple[float, float, float, float]


def marker_every(marker_period: float, sample_time: float) -> int:
    """States between two /pjm/markers messages (0: no markers)."""
    if marker_period <= 0.0:
        return 0
    return max(1, int(round(marker_period / sample_time)))


class MarkerTrail:
    """The /pjm/markers content of one run, state by state.

    Args:
        every: States between two messages (:func:`marker_every`; > 0).
        n_steps: N, the run's last state (the planned path covers states 0..N).
        reference: chi_d at state k (the scenario's reference, anchored at chi(0)).
    """

    def __init__(self, *, every: int, n_steps: int, reference: Callable[[int], _Point]) -> None:
        self.every = every
        stride = every * max(1, math.ceil((n_steps // every + 1) / MAX_PATH_POINTS))
        self._path = tuple(_vec(reference(k)) for k in range(0, n_steps + 1, stride))
        self._trace: list[_Vec] = []
        self._trace_stride = stride
        self._reference = reference

    def due(self, k: int) -> bool:
        """Whether state ``k`` gets a markers message."""
        return k % self.every == 0

    def update(self, k: int, ee_position: _Point) -> tuple[Marker, ...]:
        """The markers at state ``k`` (call it for every state :meth:`due` says, in order)."""
        if k % self._trace_stride == 0:
            self._trace.append(_vec(ee_position))
            del self._trace[:-MAX_TRACE_POINTS]
        return (
            Marker(MARKER_GOAL, 'sphere', (_vec(self._reference(k)),), 0.04, (0.1, 0.8, 0.1, 0.9)),
            Marker(MARKER_PATH, 'line_strip', self._path, 0.005, (0.2, 0.4, 1.0, 0.8)),
            Marker(MARKER_TRACE, 'line_strip', tuple(self._trace) + (_vec(ee_position),), 0.008,
                   (1.0, 0.5, 0.0, 1.0)),
        )


def _vec(values: _Point) -> _Vec:
    return (float(values[0]), float(values[1]), float(values[2]))


def goal_transform(frame: str, goal: Sequence[float] | FloatArray) -> Transform:
    """The /tf transform ``frame -> pjm_goal`` of the goal pose (x, y, z, qx, qy, qz, qw)."""
    x, y, z, qx, qy, qz, qw = (float(v) for v in goal)
    return Transform(frame, GOAL_FRAME, (x, y, z), (qx, qy, qz, qw))
