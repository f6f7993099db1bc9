"""The interface contract of the pjm nodes, ROS-free: topics, message layouts, QoS and stamps.

Every node, both engines, the recorder, the analysis and the tests take topic names, types,
array layouts, QoS and the stamp rule from here; the README's interface table is generated
from :data:`TOPICS` (and a test keeps it so). The rclpy side (QoS profiles, messages) is built
from these values in :mod:`pjm_control.nodes.ros_adapters`; the rosbags side in
:mod:`pjm_sim.recording`.

Stamp rule: state k of a run with sample time Ts is stamped :func:`step_stamp_ns` ``(k, Ts)`` =
``round(k Ts 1e9)`` ns, every message derived from that state carries the same stamp, and the
reference is evaluated at :func:`step_time` of that stamp (= k Ts exactly), so that the node graph
and the ROS-free engine give bit-identical runs.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    'REFERENCE_POSE',
    'POSE_TOPICS',
    'ORIENTATION_GAINS',
    'ORIENTATION_FREN_INPUT',
    'ORIENTATION_ERROR',
    'CLOCK',
    'COMMANDS',
    'EE_POSE',
    'ERROR',
    'EXCITATION',
    'FREN_INPUT',
    'GAINS',
    'JACOBIAN',
    'JOINT_STATES',
    'MARKERS',
    'MATRIX_DIM_LABELS',
    'OPTIONAL_TOPICS',
    'NS_PER_S',
    'QOS_COMMAND',
    'QOS_LATCHED',
    'QOS_PUBLISH',
    'QOS_RECORD',
    'QOS_STATE',
    'REFERENCE',
    'REFERENCE_VELOCITY',
    'ROBOT_DESCRIPTION',
    'STATE_TOPICS',
    'TF',
    'TF_STATIC',
    'TOPICS',
    'TRUE_EE_POSE',
    'UNEXCITED_EE_POSE',
    'TRUE_JACOBIAN',
    'VECTOR_DIM_LABEL',
    'VIEW_TOPICS',
    'ArrayDim',
    'QosSpec',
    'Topic',
    'interface_table',
    'layout_shape',
    'matrix_layout',
    'ns_to_time',
    'step_stamp_ns',
    'step_time',
    'time_to_ns',
    'topic',
    'vector_layout',
]

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as data (keep-last history).

    Attributes:
        depth: History depth.
        reliable: Reliable (True) or best effort (False).
        transient_local: Transient-local durability (a late subscriber gets the last ``depth``
            messages, as ``robot_state_publisher`` offers /robot_description); volatile if False.
    """

    depth: int
    reliable: bool
    transient_local: bool = False

    def best_effort(self) -> QosSpec:
        """The same depth and durability, best effort."""
        return QosSpec(self.depth, reliable=False, transient_local=self.transient_local)

    def reliable_copy(self) -> QosSpec:
        """The same depth and durability, reliable (where nothing may be lost, e.g. the in-process graph)."""
        return QosSpec(self.depth, reliable=True, transient_local=self.transient_local)


QOS_PUBLISH = QosSpec(100, reliable=True)
"""Every publisher of the pjm nodes."""
QOS_STATE = QosSpec(100, reliable=False)
"""State subscriptions (/joint_states, /ee_pose): best effort, so they match any driver."""
QOS_COMMAND = QosSpec(100, reliable=True)
"""Command and reference subscriptions."""
QOS_RECORD = QosSpec(1000, reliable=True)
"""Recorder subscriptions (deep, so a busy recorder loses nothing)."""
QOS_LATCHED = QosSpec(1, reliable=True, transient_local=True)
"""/robot_description and /tf_static, publisher and subscriptions: the last message reaches late joiners."""


@dataclass(frozen=True)
class Topic:
    """One topic of the interface.

    Attributes:
        name: Absolute default name (nodes use it relative, so it follows a namespace).
        msgtype: ROS 2 type, ``pkg/msg/Name``.
        publisher: The pjm node that publishes it.
        meaning: One line for users.
        stamped: The message has a header stamped with the state's stamp.
        latched: Published once, transient local (:data:`QOS_LATCHED`).
    """

    name: str
    msgtype: str
    publisher: str
    meaning: str
    stamped: bool = True
    latched: bool = False

    @property
    def qos(self) -> QosSpec:
        """The QoS its publisher offers."""
        return QOS_LATCHED if self.latched else QOS_PUBLISH

    @property
    def relative(self) -> str:
        """The name without its leading slash, as the nodes create it."""
        return self.name.lstrip('/')


_SIM, _CTRL, _REF = 'pjm_sim', 'pjm_controller', 'pjm_reference'

CLOCK = '/clock'
JOINT_STATES = '/joint_states'
EE_POSE = '/ee_pose'
TRUE_JACOBIAN = '/pjm/true_jacobian'
COMMANDS = '/velocity_controller/commands'
JACOBIAN = '/pjm/jacobian'
ERROR = '/pjm/error'
GAINS = '/pjm/gains'
FREN_INPUT = '/pjm/fren_input'
EXCITATION = '/pjm/excitation'
REFERENCE = '/pjm/reference'
REFERENCE_VELOCITY = '/pjm/reference_velocity'
ROBOT_DESCRIPTION = '/robot_description'
TF = '/tf'
TF_STATIC = '/tf_static'
MARKERS = '/pjm/markers'
TRUE_EE_POSE = '/pjm/true_ee_pose'
REFERENCE_POSE = '/pjm/reference_pose'
ORIENTATION_ERROR = '/pjm/orientation_error'
ORIENTATION_GAINS = '/pjm/orientation_gains'
ORIENTATION_FREN_INPUT = '/pjm/orientation_fren_input'
UNEXCITED_EE_POSE = '/pjm/unexcited_ee_pose'

TOPICS: tuple[Topic, ...] = (
    Topic(CLOCK, 'rosgraph_msgs/msg/Clock', _SIM, 'sim time', stamped=False),
    Topic(JOINT_STATES, 'sensor_msgs/msg/JointState', _SIM,
          'every movable joint of the robot, commanded or held (youBot: `base_x, base_y, base_yaw, '
          'arm_joint_1..5`): position, velocity'),
    Topic(EE_POSE, 'geometry_msgs/msg/PoseStamped', _SIM, 'end-effector pose, frame `odom`'),
    Topic(TRUE_JACOBIAN, 'std_msgs/msg/Float64MultiArray', _SIM,
          'ground-truth 3 x n Jacobian over the commanded joints (`command_joints` order), dims rows(3) x '
          'cols(n), row-major; diagnostics only', stamped=False),
    Topic(COMMANDS, 'std_msgs/msg/Float64MultiArray', _CTRL,
          'n joint velocities in `joint_names` order = the simulator\'s `command_joints` (ros2_control '
          'JointGroupVelocityController)',
          stamped=False),
    Topic(JACOBIAN, 'std_msgs/msg/Float64MultiArray', _CTRL, 'J_hat(k) after the update at step k, same layout',
          stamped=False),
    Topic(ERROR, 'geometry_msgs/msg/Vector3Stamped', _CTRL, 'e(k) = chi(k) - chi_d(k)'),
    Topic(GAINS, 'geometry_msgs/msg/Vector3Stamped', _CTRL, 'K_sx, K_sy, K_sz'),
    Topic(FREN_INPUT, 'geometry_msgs/msg/Vector3Stamped', _CTRL, 's_x, s_y, s_z'),
    Topic(EXCITATION, 'std_msgs/msg/Float64MultiArray', _CTRL,
          'the excitation part s N d of each command, same layout; zero when `excitation` is none',
          stamped=False),
    Topic(REFERENCE, 'geometry_msgs/msg/PointStamped', _REF, 'chi_d(k)'),
    Topic(REFERENCE_VELOCITY, 'geometry_msgs/msg/Vector3Stamped', _REF, 'nu_d(k), same stamp as chi_d'),
)
"""The topics of the experiment (one message per state each), in the order the README lists them."""

VIEW_TOPICS: tuple[Topic, ...] = (
    Topic(ROBOT_DESCRIPTION, 'std_msgs/msg/String', _SIM,
          'the simulated URDF (mesh paths as `file://` URIs, virtual base links cut: rooted at `base_link`); '
          'once, transient local', stamped=False, latched=True),
    Topic(TF_STATIC, 'tf2_msgs/msg/TFMessage', _SIM, 'fixed joints of the URDF; once, transient local',
          stamped=False, latched=True),
    Topic(TF, 'tf2_msgs/msg/TFMessage', _SIM,
          '`odom -> base_link` (the base joints) and every moving joint, one message per state; pjm_reference '
          'adds the goal frame `pjm_goal` live, one message per goal pose (a bag has it with task pose only, '
          'derived from /pjm/reference_pose: doc/pose.md)', stamped=False),
    Topic(MARKERS, 'visualization_msgs/msg/MarkerArray', _REF,
          'goal chi_d, planned reference path, end-effector trace; every `marker_period`', stamped=False),
)
"""What a viewer needs (RViz, Foxglove): in every bag, computed by :mod:`pjm_sim.visualization`. A ROS
install without ``tf2_msgs`` in Python cannot publish /tf live: the recorder then derives /tf and /tf_static
from /joint_states and /robot_description (README, "Watch a run")."""

POSE_TOPICS: tuple[Topic, ...] = (
    Topic(REFERENCE_POSE, 'geometry_msgs/msg/PoseStamped', _REF,
          'task pose: the goal pose chi_d (position as /pjm/reference, orientation R_goal); same stamp'),
    Topic(ORIENTATION_ERROR, 'geometry_msgs/msg/Vector3Stamped', _CTRL,
          'task pose: e_o(k) = Log(R R_goal^T), world-frame rotation vector, rad'),
    Topic(ORIENTATION_GAINS, 'geometry_msgs/msg/Vector3Stamped', _CTRL, 'task pose: K_srx, K_sry, K_srz'),
    Topic(ORIENTATION_FREN_INPUT, 'geometry_msgs/msg/Vector3Stamped', _CTRL, 'task pose: s_rx, s_ry, s_rz'),
)
"""Published with ``pjm_controller.task: pose`` only (doc/pose.md), then recorded by default; /pjm/error,
/pjm/gains, /pjm/fren_input keep the position rows and /pjm/jacobian, /pjm/true_jacobian carry 6 x n."""
OPTIONAL_TOPICS: tuple[Topic, ...] = (
    Topic(TRUE_EE_POSE, 'geometry_msgs/msg/PoseStamped', _SIM,
          'the noise-free, undelayed end-effector pose, same stamps as /ee_pose; only when a measurement knob '
          '(noise, delay) of pjm_sim is on, then recorded by default; diagnostics only'),
    Topic(UNEXCITED_EE_POSE, 'geometry_msgs/msg/PoseStamped', _SIM,
          'the true end-effector pose of the same run with `excitation: none`, same stamps as /ee_pose; only '
          'with `pjm_recorder.unexcited_twin` (core engine), then recorded by default; diagnostics only'),
    *POSE_TOPICS,
)
"""Topics published only in some configurations, recorded when present (doc/plant_realism.md)."""

STATE_TOPICS = (JOINT_STATES, EE_POSE)
"""The driver's state topics (what a best-effort robot driver publishes)."""

_BY_NAME = {t.name: t for t in (*TOPICS, *VIEW_TOPICS, *OPTIONAL_TOPICS)}


def topic(name: str) -> Topic:
    """The interface topic called ``name`` (absolute).

    Raises:
        KeyError: ``name`` is not an interface topic (the message lists them).
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f'{name!r} is not an interface topic; use one of {", ".join(_BY_NAME)}') from None


# --------------------------------------------------------------------------- array layouts

VECTOR_DIM_LABEL = 'joints'
"""Dimension label of a vector in a ``Float64MultiArray``."""
MATRIX_DIM_LABELS = ('rows', 'cols')
"""Dimension labels of a row-major matrix in a ``Float64MultiArray``."""


@dataclass(frozen=True)
class ArrayDim:
    """One ``std_msgs/MultiArrayDimension``: label, size, stride."""

    label: str
    size: int
    stride: int


def vector_layout(n: int) -> tuple[ArrayDim, ...]:
    """Layout of a vector of ``n`` values: one dimension ``('joints', n, n)``."""
    return (ArrayDim(VECTOR_DIM_LABEL, n, n),)


def matrix_layout(rows: int, cols: int) -> tuple[ArrayDim, ...]:
    """Layout of a row-major matrix: ``('rows', rows, rows cols), ('cols', cols, cols)``."""
    return (ArrayDim(MATRIX_DIM_LABELS[0], rows, rows * cols), ArrayDim(MATRIX_DIM_LABELS[1], cols, cols))


def layout_shape(dims: tuple[ArrayDim, ...] | list[ArrayDim], length: int) -> tuple[int, ...]:
    """The array shape a layout describes, checked against the data length.

    An empty layout is a flat vector of ``length`` values (a foreign publisher's commands).

    Raises:
        ValueError: the layout is not one of :func:`vector_layout` / :func:`matrix_layout` shapes
            or does not match ``length``.
    """
    if not dims:
        return (length,)
    shape = tuple(int(d.size) for d in dims)
    expected = vector_layout(shape[0]) if len(shape) == 1 else matrix_layout(*shape) if len(shape) == 2 else None
    got = tuple(ArrayDim(d.label, int(d.size), int(d.stride)) for d in dims)
    if expected is None or got != expected:
        raise ValueError(f'layout {[(d.label, d.size, d.stride) for d in got]} is neither a vector '
                         f"('joints', n, n) nor a row-major matrix ('rows', r, r*c), ('cols', c, c)")
    size = 1
    for s in shape:
        size *= s
    if size != length:
        raise ValueError(f'layout {shape} needs {size} values, the message has {length}')
    return shape


# --------------------------------------------------------------------------- stamps

def step_stamp_ns(k: int, sample_time: float) -> int:
    """Stamp of state ``k``: ``round(k Ts 1e9)`` ns (the same in both engines)."""
    return int(round(k * sample_time * 1e9))


def step_time(stamp_ns: int, sample_time: float) -> float:
    """Reference time of a state stamped ``stamp_ns``: ``k Ts`` with ``k = round(stamp / (Ts 1e9))``.

    With ``sample_time`` 0 (a driver without a fixed rate) it is the stamp in seconds.
    """
    if sample_time > 0.0:
        return round(stamp_ns / (sample_time * 1e9)) * sample_time
    return stamp_ns * 1e-9


def time_to_ns(sec: int, nanosec: int) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time`` given as ``(sec, nanosec)``."""
    return int(sec) * NS_PER_S + int(nanosec)


def ns_to_time(ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of ``ns`` nanoseconds (``nanosec`` in [0, 1e9))."""
    return divmod(int(ns), NS_PER_S)


def interface_table() -> str:
    """The README's interface table (Markdown)."""
    rows = ['| topic | type | from | meaning |', '|---|---|---|---|']
    rows += [f'| {t.name} | {t.msgtype} | {t.publisher} | {t.meaning} |' for t in (*TOPICS, *VIEW_TOPICS)]
    return '\n'.join(rows)
