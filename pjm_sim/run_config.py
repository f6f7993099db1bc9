"""Parameter sets of the simulated experiment (simulator, reference scenario, recorder) and of a run.

One :class:`~pjm_control.param_spec.ParamSet` per node, like the controller's; :class:`RunConfig`
is the four node sections of one run. Also the names every engine shares: node names, scenarios
and the bag's custom-metadata keys. The scenario defaults are explained in the README, "Choices the
paper leaves open" (goals, circle, durations).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pjm_control import interface as itf
from pjm_control.controller_params import CONTROLLER_NODE, ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.param_spec import (
    MAX_DURATION_S,
    MAX_PATH,
    MIN_SAMPLE_TIME_S,
    RCLPY_PARAMETERS,
    ParamSet,
    ParamSpec,
    param,
    quote,
    read_ros_yaml,
    specs_of,
    to_ros_yaml,
)

__all__ = [
    'META_ENGINE',
    'META_INIT',
    'META_INTERRUPTED',
    'META_PARAMS',
    'META_STEPS',
    'META_WALL',
    'RECORDER_NODE',
    'REFERENCE_NODE',
    'PAPER_SCENARIOS',
    'SCENARIOS',
    'SIM_NODE',
    'RecorderParams',
    'RunConfig',
    'ScenarioParams',
    'SimParams',
]

SIM_NODE = 'pjm_sim'
REFERENCE_NODE = 'pjm_reference'
RECORDER_NODE = 'pjm_recorder'
PAPER_SCENARIOS = ('regulation', 'disturbance', 'circle')
"""The paper's three scenarios (Section 4)."""
SCENARIOS = (*PAPER_SCENARIOS, 'identify')
"""Every scenario: the paper's three and ``identify`` (hold chi(0) while exciting, issue 11)."""
DEFAULT_DURATION_S = {'circle': 40.0, 'identify': 20.0}
"""Scenario durations other than ScenarioParams.duration's default, when no file gives one."""
# Custom-metadata keys of a recorded run: what the analysis needs beyond the topics.
META_PARAMS = 'pjm/params.yaml'
"""The effective parameters (all four node sections)."""
META_ENGINE = 'pjm/engine'
META_INIT = 'pjm/init'
META_WALL = 'pjm/wall_time_s'
META_STEPS = 'pjm/steps'
META_INTERRUPTED = 'pjm/interrupted'


@dataclass(frozen=True)
class SimParams(ParamSet):
    """Parameters of the ``pjm_sim`` node; the PyBullet plant (:class:`pjm_sim.plant.Simulator`)
    takes this set as its configuration."""

    node_name: ClassVar[str] = SIM_NODE

    sample_time: float = param(0.01, ParamSpec(
        'double', 'Sample time Ts: one step() per command', 's', low=MIN_SAMPLE_TIME_S, high=1.0))
    substeps: int = param(4, ParamSpec('integer', 'Physics steps per sample time', low=1, high=1000))
    mode: str = param('realtime', ParamSpec(
        'string', 'realtime: steps on a wall timer, like a driver; lockstep: one step per received command '
                  '(the experiment mode pjm run selects)',
        choices=('lockstep', 'realtime')))
    task: str = param('position', ParamSpec(
        'string', 'The controller\'s task (pjm_controller.task; pjm run sets it from there): position publishes '
                  'the 3 x n /pjm/true_jacobian, pose the 6 x n one (position over world-frame angular rows, '
                  'doc/pose.md)', choices=('position', 'pose')))
    real_time_factor: float = param(1.0, ParamSpec(
        'double', 'Sim seconds per wall second in realtime mode', '', low=0.0, low_open=True))
    command_timeout: float = param(0.5, ParamSpec(
        'double', 'realtime mode: hold the last command this long, then apply zero', 's', low=0.0, low_open=True))
    q0: tuple[float, ...] = param((), ParamSpec(
        'double_array', 'Initial joint positions: every movable joint in URDF order, or those q0_joints names '
                        '(empty: the robot default)', 'm or rad'))
    q0_joints: tuple[str, ...] = param((), ParamSpec(
        'string_array', 'Joints q0 sets, in its order; the others keep the robot default (empty: q0 is the full '
                        'vector)'))
    command_joints: tuple[str, ...] = param((), ParamSpec(
        'string_array', 'Joints the command sets, in the order of its Float64MultiArray (like a '
                        'JointGroupVelocityController\'s joints); the others hold their position (empty: every '
                        'movable joint, URDF order)'))
    urdf_path: str = param('', ParamSpec(
        'string', 'URDF of the robot (empty: the bundled youBot)', max_length=MAX_PATH))
    ee_link: str = param('', ParamSpec('string', 'End-effector link (empty: the robot default)'))
    gui: bool = param(False, ParamSpec('bool', 'Open the PyBullet GUI (DIRECT when false)'))
    frame_id: str = param('odom', ParamSpec('string', 'Frame of /ee_pose (the world frame)'))
    duration: float = param(0.0, ParamSpec(
        'double', 'pjm_sim node: sim time after which the plant stops stepping (0: unlimited)', 's',
        low=0.0, high=MAX_DURATION_S))
    wait_for_recorder: bool = param(False, ParamSpec(
        'bool', 'pjm_sim node, lockstep: publish t = 0 only once a recorder (a subscriber of '
                '/pjm/true_jacobian) and every discovered subscriber of the state topics have matched'))

    # Measurement and drive realism (doc/plant_realism.md); every default off = the ideal plant, bit for bit.
    ee_position_noise_std: float = param(0.0, ParamSpec(
        'double', 'Std of zero-mean Gaussian noise added to each axis of the measured end-effector position '
                  '(/ee_pose; 0: none)', 'm', low=0.0, high=1.0))
    joint_position_noise_std: float = param(0.0, ParamSpec(
        'double', 'Std of Gaussian noise added to each measured joint position (/joint_states; 0: none)',
        'm or rad', low=0.0, high=1.0))
    joint_velocity_noise_std: float = param(0.0, ParamSpec(
        'double', 'Std of Gaussian noise added to each measured joint velocity (/joint_states; 0: none)',
        'm/s or rad/s', low=0.0, high=10.0))
    noise_seed: int = param(0, ParamSpec(
        'integer', 'Seed of the measurement noise (the same seed, the same noise after every reset)',
        low=0, high=2**31 - 1))
    measurement_delay_steps: int = param(0, ParamSpec(
        'integer', 'The measured states (/joint_states, /ee_pose) reach the controller this many samples late '
                   '(0: none)', low=0, high=100))
    joint_acceleration_limits: tuple[float, ...] = param((), ParamSpec(
        'double_array', 'Acceleration limit of each commanded joint (command_joints order): the commanded '
                        'velocity is rate-limited before the motor, like a drive\'s ramp (empty: unlimited)',
        'm/s^2 or rad/s^2', low=0.0, low_open=True))

    @property
    def measures(self) -> bool:
        """Whether a measurement knob (noise or delay) is on: the measured states then differ from the
        truth, which goes out on /pjm/true_ee_pose."""
        return bool(self.ee_position_noise_std or self.joint_position_noise_std or self.joint_velocity_noise_std
                    or self.measurement_delay_steps)

    def validate(self) -> None:
        """``q0_joints`` pairs with ``q0``; joint names are distinct and non-empty. Whether they are
        joints of the robot, and ``q0`` inside its limits, is checked when the URDF is loaded
        (:class:`pjm_sim.plant.joints.JointSet`)."""
        for key in ('q0_joints', 'command_joints'):
            names = getattr(self, key)
            for i, name in enumerate(names):
                if not name:
                    raise ParameterError(f'{key}[{i}]', 'is empty: give a joint name')
                if name in names[:i]:
                    raise ParameterError(f'{key}[{i}]', f'{quote(name)} is given twice')
        acc = self.joint_acceleration_limits
        if acc and self.command_joints and len(acc) != len(self.command_joints):
            raise ParameterError('joint_acceleration_limits', f'has {len(acc)} values for {len(self.command_joints)} '
                                                              f'command_joints: give one per commanded joint')
        if self.q0_joints and len(self.q0) != len(self.q0_joints):
            raise ParameterError('q0_joints', f'names {len(self.q0_joints)} joints but q0 has {len(self.q0)} values: '
                                              f'give one q0 value per named joint')


@dataclass(frozen=True)
class ScenarioParams(ParamSet):
    """Parameters of the ``pjm_reference`` node: chi_d(t) and nu_d(t) on sim time."""

    node_name: ClassVar[str] = REFERENCE_NODE

    scenario: str = param('regulation', ParamSpec(
        'string', 'Reference scenario (identify: hold chi(0), goal_offset unused)', choices=SCENARIOS))
    duration: float = param(30.0, ParamSpec(
        'double', 'Length of the run', 's', low=0.0, low_open=True, high=MAX_DURATION_S))
    goal_offset: tuple[float, ...] = param((0.4, 0.3, -0.1), ParamSpec(
        'double_array', 'Regulation goal minus chi(0)', 'm', length=3))
    disturbance_time: float = param(15.0, ParamSpec(
        'double', 'When the goal moves (disturbance)', 's', low=0.0))
    disturbance_offset: tuple[float, ...] = param((-0.2, 0.2, 0.05), ParamSpec(
        'double_array', 'How far the goal moves (disturbance)', 'm', length=3))
    goal_orientation_offset: tuple[float, ...] = param((0.0, 0.0, 0.0), ParamSpec(
        'double_array', 'task pose: goal orientation R_goal = Exp(r) R_0 (regulation, disturbance), r this rotation '
                        'vector in the world frame, R_0 the orientation at t = 0; circle and identify hold R_0',
        'rad', length=3))
    disturbance_orientation_offset: tuple[float, ...] = param((0.0, 0.0, 0.0), ParamSpec(
        'double_array', 'task pose: how far the goal orientation turns at the disturbance, R_goal <- Exp(r) '
                        'R_goal (world frame)', 'rad', length=3))
    circle_center_offset: tuple[float, ...] = param((0.1, 0.1, 0.0), ParamSpec(
        'double_array', 'Circle centre minus chi(0); the circle lies at z = chi(0)_z + offset_z',
        'm', length=3))
    circle_radius: float = param(0.2, ParamSpec('double', 'Circle radius', 'm', low=0.0, low_open=True))
    circle_period: float = param(20.0, ParamSpec('double', 'Time for one lap', 's', low=0.0, low_open=True))
    frame_id: str = param('odom', ParamSpec('string', 'Frame of /pjm/reference'))
    marker_period: float = param(0.1, ParamSpec(
        'double', 'Sim time between two /pjm/markers messages (goal, reference path, end-effector trace; '
                  '0: none)', 's', low=0.0, high=60.0))
    sample_time: float = param(0.0, ParamSpec(
        'double', 'pjm_reference node: sample time Ts of the states, t = round(stamp / Ts) * Ts '
                  '(0: t = stamp)', 's', low=0.0, high=1.0))

    def validate(self) -> None:
        """The goal moves before the run ends."""
        if self.scenario == 'disturbance' and self.disturbance_time >= self.duration:
            raise ParameterError('disturbance_time', f'{self.disturbance_time!r} must be before '
                                                     f'duration = {self.duration!r}')


@dataclass(frozen=True)
class RecorderParams(ParamSet):
    """Parameters of the ``pjm_recorder`` node."""

    node_name: ClassVar[str] = RECORDER_NODE

    bag_path: str = param('', ParamSpec(
        'string', 'Bag directory to create (must not exist)', max_length=MAX_PATH))
    storage: str = param('mcap', ParamSpec('string', 'rosbag2 storage plugin', choices=('mcap', 'sqlite3')))
    topics: tuple[str, ...] = param((), ParamSpec(
        'string_array', 'Interface topics to record, each once (empty: every interface topic, and with task '
                        'pose the task-pose topics)'))
    task: str = param('position', ParamSpec(
        'string', 'The controller\'s task (pjm_controller.task; pjm run, the launch file and pjm_graph set it from '
                  'there): with pose and topics empty the recorder also records the task-pose topics (doc/pose.md)',
        choices=('position', 'pose')))
    state_reliability: str = param('reliable', ParamSpec(
        'string', 'QoS of the /joint_states and /ee_pose subscriptions: reliable loses nothing from a '
                  'reliable publisher; best_effort also matches a best-effort driver',
        choices=('reliable', 'best_effort')))
    tf_frame_id: str = param('odom', ParamSpec(
        'string', 'pjm_recorder node: world frame of the /tf it derives where tf2_msgs is not importable '
                  '(the simulator\'s frame_id)'))
    unexcited_twin: bool = param(False, ParamSpec(
        'bool', 'pjm run, core engine: also run the scenario with excitation none and record its true end-effector '
                'pose on /pjm/unexcited_ee_pose, the baseline of the excitation cost (doc/plant_realism.md)'))
    metadata_file: str = param('', ParamSpec(
        'string', f'pjm_recorder node: parameter file whose text is stored in the bag custom metadata '
                  f'{META_PARAMS}; several joined by the path separator are merged, later keys winning '
                  f'(empty: none)', max_length=MAX_PATH))

    def validate(self) -> None:
        """Each topic is an interface topic, given once."""
        self.topic_names()

    def topic_names(self, *, task_topics: bool = True) -> tuple[str, ...]:
        """The interface topics to record, with their leading slash (every one when ``topics`` is empty,
        followed with ``task`` pose and ``task_topics`` by :data:`~pjm_control.interface.POSE_TOPICS`).

        Raises:
            ParameterError: a topic that is not an interface topic, or one given twice.
        """
        every = tuple(t.name for t in (*itf.TOPICS, *itf.VIEW_TOPICS))
        if not self.topics:
            pose = task_topics and self.task == 'pose'
            return (*every, *(t.name for t in itf.POSE_TOPICS)) if pose else every
        known = (*every, *(t.name for t in itf.OPTIONAL_TOPICS))
        names = tuple('/' + name.lstrip('/') for name in self.topics)
        for i, name in enumerate(names):
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1)
                hint = f'did you mean {close[0]}?' if close else 'README "Interface" lists them'
                raise ParameterError(f'topics[{i}]', f'{quote(self.topics[i])} is not an interface topic ({hint})')
            if name in names[:i]:
                raise ParameterError(f'topics[{i}]', f'{name} is given twice')
        return names


@dataclass(frozen=True)
class RunConfig:
    """The four node sections of one run."""

    sim: SimParams = SimParams(mode='lockstep')
    controller: ControllerParams = ControllerParams()
    scenario: ScenarioParams = ScenarioParams()
    recorder: RecorderParams = RecorderParams()

    def recorded_topics(self) -> tuple[str, ...]:
        """The recorder's topics; with the default list and a measuring plant (:attr:`SimParams.measures`)
        also /pjm/true_ee_pose, the truth the analysis measures task errors against; with task pose also
        :data:`~pjm_control.interface.POSE_TOPICS`."""
        names = self.recorder.topic_names(task_topics=False)
        if self.sim.measures and not self.recorder.topics and itf.TRUE_EE_POSE not in names:
            names = (*names, itf.TRUE_EE_POSE)
        if self.controller.task == 'pose' and not self.recorder.topics:
            names = (*names, *(t.name for t in itf.POSE_TOPICS))
        if self.recorder.unexcited_twin and not self.recorder.topics:
            names = (*names, itf.UNEXCITED_EE_POSE)
        return names

    def step_count(self) -> int:
        """N = round(duration / Ts): a run has states k = 0..N and N plant steps."""
        return int(round(self.scenario.duration / self.sim.sample_time))

    @classmethod
    def load(cls, path: str | Path, *, scenario: str | None = None) -> RunConfig:
        """Read a parameter file with any of the sections ``pjm_sim``, ``pjm_controller``,
        ``pjm_reference``, ``pjm_recorder`` (``/**`` applies to all); unknown sections are errors.
        ``scenario`` as in :meth:`from_sections`.
        """
        sections = read_ros_yaml(path)
        nodes = sorted(c.node_name for c in _SETS)
        for name in sections:
            if name not in nodes and name != '**':
                raise ParameterError(name, f'unknown node section in {path}; use {", ".join(nodes)}')
        return cls.from_sections(sections, scenario=scenario)

    @classmethod
    def from_sections(cls, sections: dict[str, dict[str, Any]], *, scenario: str | None = None) -> RunConfig:
        """Build from ``{node: params}`` over the defaults.

        Args:
            sections: Node name (or ``'**'``) -> parameters.
            scenario: The scenario asked for besides the sections (``pjm run``'s positional
                argument); the sections' own ``scenario``, if any, must be the same. Without one
                in the sections it is set, with its default duration (40 s for the circle,
                20 s for identify). ``identify`` turns the controller's ``excitation`` to
                ``nullspace`` unless the sections set it.

        Raises:
            ParameterError: a key no node declares, a bad value, or the two scenarios differ.
        """
        wild = sections.get('**', {})
        for key in wild:  # as in ROS, a wildcard key goes to the nodes that declare it
            if key not in RCLPY_PARAMETERS and not any(key in specs_of(c) for c in _SETS):
                raise ParameterError('/**', f'{key}: no pjm node declares this parameter')

        def part(cls: type[ParamSet]) -> dict[str, Any]:
            merged = {**{k: v for k, v in wild.items() if k in specs_of(cls)}, **sections.get(cls.node_name, {})}
            return {k: v for k, v in merged.items() if k not in RCLPY_PARAMETERS}

        ref = part(ScenarioParams)
        if scenario is not None:
            given = specs_of(ScenarioParams)['scenario'].check('scenario', ref.setdefault('scenario', scenario))
            if given != scenario:
                raise ParameterError(f'{REFERENCE_NODE}.scenario', f'the file says {given!r} but the command '
                                                                   f'asks for {scenario!r}: make them agree')
        if ref.get('scenario') in DEFAULT_DURATION_S and 'duration' not in ref:
            ref['duration'] = DEFAULT_DURATION_S[ref['scenario']]
        ctrl = part(ControllerParams)
        if ref.get('scenario') == 'identify':  # identification is excitation: on unless a file says otherwise
            ctrl.setdefault('excitation', 'nullspace')
        controller = ControllerParams.from_dict(ctrl)
        sim = {'mode': 'lockstep', 'task': controller.task, **part(SimParams)}  # lockstep unless a file says so
        recorder = {'task': controller.task, **part(RecorderParams)}
        for node, given in ((SIM_NODE, sim['task']), (RECORDER_NODE, recorder['task'])):
            if given != controller.task:
                raise ParameterError(f'{node}.task', f'{given!r} but {CONTROLLER_NODE}.task is '
                                                     f'{controller.task!r}: make them agree (or leave it out)')
        return cls(SimParams.from_dict(sim), controller, ScenarioParams.from_dict(ref),
                   RecorderParams.from_dict(recorder))

    def dump(self) -> str:
        """All four sections as one ROS 2 parameter file."""
        return to_ros_yaml({p.node_name: p.to_dict() for p in (self.sim, self.controller, self.scenario,
                                                                 self.recorder)})


_SETS: tuple[type[ParamSet], ...] = (SimParams, ControllerParams, ScenarioParams, RecorderParams)
"""The parameter set of each node of a run."""
