"""PyBullet plant: a velocity-commanded robot with a Gymnasium-like ``reset``/``step`` API, ROS-free.

The ``pjm_sim`` node wraps it; the model, its frames and every physics setting (and why) are in
``doc/simulator.md``.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pjm_control.controller_params import YOUBOT_JOINT_NAMES
from pjm_control.errors import ParameterError
from pjm_control.param_spec import specs_of
from pjm_sim.run_config import SimParams


@contextlib.contextmanager
def _quiet_c_stdout(fds: tuple[int, ...] = (1,)) -> Iterator[None]:
    """Discard what C code writes to the file descriptors ``fds`` inside the block (best effort)."""
    try:
        libc: Any = ctypes.CDLL(None)
        sys.stdout.flush()
        sys.stderr.flush()
        libc.fflush(None)  # pending C output still goes to the real stdout
        saved = [os.dup(fd) for fd in fds]
    except (OSError, AttributeError, TypeError, ValueError):  # no libc or no fd: do not silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(devnull, fd)
        yield
    finally:
        libc.fflush(None)
        for fd, copy in zip(fds, saved):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with _quiet_c_stdout((1, 2)):  # pybullet prints its build time on import
    import pybullet as pb

__all__ = [
    'DEFAULT_EE_LINK',
    'DEFAULT_URDF',
    'YOUBOT_Q0',
    'InvalidCommandError',
    'InvalidConfigError',
    'ModelError',
    'SimConfig',
    'SimState',
    'Simulator',
    'SimulatorClosedError',
    'SimulatorError',
    'resolve_urdf',
    'sim_config',
]

FloatArray = NDArray[np.float64]
_Vector = Sequence[float] | FloatArray  # what PyBullet returns (tuples) or numpy
_Quat = tuple[float, float, float, float]

DEFAULT_URDF: Path = Path(__file__).resolve().parent / 'models' / 'youbot.urdf'
"""The bundled youBot model (primitive shapes, 8 movable joints)."""

DEFAULT_EE_LINK = 'ee_link'
"""End-effector link of the bundled youBot: gripper fingertip centre."""

_DEG = math.pi / 180.0

YOUBOT_Q0: tuple[float, ...] = (
    0.0,  # base_x [m]
    0.0,  # base_y [m]
    0.0,  # base_yaw [rad]
    170.0 * _DEG,  # arm_joint_1: cancels the 170 deg joint origin yaw -> arm faces +x (forward)
    55.0 * _DEG,  # arm_joint_2: upper arm leaning back 10 deg from vertical
    -76.0 * _DEG,  # arm_joint_3: forearm 60 deg from vertical, forward (elbow bent 70 deg)
    172.5 * _DEG,  # arm_joint_4: wrist bent 70 deg further, gripper 40 deg below horizontal
    167.5 * _DEG,  # arm_joint_5: cancels the 167.5 deg joint origin yaw -> fingers in the arm plane
)
"""Default initial configuration of the bundled youBot: arm raised and bent forward, end effector at
(0.449, 0, 0.327) m; why these values: ``doc/simulator.md``, "Default initial configuration"."""

_ORIGIN = [0.0, 0.0, 0.0]
_BACKSTOP = 0.1  # m or rad beyond a URDF limit where PyBullet's own limit constraint sits
_FALLBACK_EFFORT = 100.0  # N or N m, for URDF joints that give no effort (effort <= 0)


class SimulatorError(Exception):
    """Base class of every error raised by :mod:`pjm_sim.plant`."""


class InvalidConfigError(SimulatorError, ValueError):
    """A configuration value (``SimConfig`` field or initial joint configuration) is invalid.

    Attributes:
        field: Name of the offending field or joint.
    """

    def __init__(self, field_name: str, message: str) -> None:
        self.field = field_name
        super().__init__(f'{field_name}: {message}')


class InvalidCommandError(SimulatorError, ValueError):
    """A joint velocity command has the wrong length or a non-finite entry.

    Attributes:
        joints: ``(index, name, value)`` of every offending joint (empty for a length error).
    """

    def __init__(self, message: str, joints: Sequence[tuple[int, str, float]] = ()) -> None:
        self.joints = tuple(joints)
        super().__init__(message)


class ModelError(SimulatorError):
    """The URDF cannot be loaded or does not fit the simulator (no movable joint, no ee link)."""


class SimulatorClosedError(SimulatorError, RuntimeError):
    """The simulator was used after :meth:`Simulator.close`."""


@dataclass(frozen=True)
class SimConfig:
    """Configuration of a :class:`Simulator`.

    Attributes:
        urdf_path: Robot URDF; ``None`` loads the bundled youBot (:data:`DEFAULT_URDF`).
        ee_link: Name of the link whose frame origin is the end-effector point.
        sample_time: Sample time ``Ts`` [s]; one :meth:`Simulator.step` advances the plant by it.
        substeps: Physics steps per ``Ts`` (physics time step = ``Ts / substeps``).
        gui: Open the PyBullet GUI instead of the headless DIRECT mode.
        q0: Default initial configuration; ``None`` uses :data:`YOUBOT_Q0` for the bundled
            youBot and zeros clipped into the joint limits for any other URDF. Every movable
            joint in URDF order, or, with ``q0_joints``, the positions of those joints only.
        q0_joints: Joints that ``q0`` names, in its order (empty: ``q0`` is the full vector);
            the others keep the robot default (:data:`YOUBOT_Q0`, or zeros clipped into the
            limits).
        command_joints: Joints that :meth:`Simulator.step` commands, in the order of its
            ``omega`` (ros2_control's ``joints`` of a JointGroupVelocityController); ``None``:
            every movable joint in URDF order. The others are held by a zero-velocity motor.
        max_force_scale: Force bound of each velocity motor as a multiple of the URDF joint
            effort (why 10: ``doc/simulator.md``, "Physics settings").
        gravity: Magnitude of gravity along world -z [m/s^2].
        exact_solver: Use Bullet's direct MLCP (Dantzig) constraint solver (why: the same
            section); ``False`` selects the iterative PGS solver.
        solver_iterations: Iterations of the PGS solver (PyBullet's default 50); with the exact
            solver only used if the MLCP solve fails and Bullet falls back to PGS.
    """

    urdf_path: str | None = None
    ee_link: str = DEFAULT_EE_LINK
    sample_time: float = 0.01
    substeps: int = 4
    gui: bool = False
    q0: tuple[float, ...] | None = None
    q0_joints: tuple[str, ...] = ()
    command_joints: tuple[str, ...] | None = None
    max_force_scale: float = 10.0
    gravity: float = 9.81
    exact_solver: bool = True
    solver_iterations: int = 50

    def __post_init__(self) -> None:
        """Validate every field; errors name the field. The fields the ``pjm_sim`` node sets
        (``sample_time``, ``substeps``, ``gui``) are checked with :class:`SimParams`' specs."""
        specs = specs_of(SimParams)
        for name in ('sample_time', 'substeps', 'gui'):
            try:
                specs[name].check(name, getattr(self, name))
            except ParameterError as exc:
                raise InvalidConfigError(name, exc.reason) from None
        if self.urdf_path is not None:
            if isinstance(self.urdf_path, os.PathLike):
                object.__setattr__(self, 'urdf_path', os.fspath(self.urdf_path))
            if not isinstance(self.urdf_path, str) or not self.urdf_path:
                raise InvalidConfigError(
                    'urdf_path', f'must be a non-empty path or None, got {self.urdf_path!r}'
                )
        if not isinstance(self.ee_link, str) or not self.ee_link:
            raise InvalidConfigError('ee_link', f'must be a non-empty link name, got {self.ee_link!r}')
        if not isinstance(self.exact_solver, bool):
            raise InvalidConfigError('exact_solver', f'must be a bool, got {self.exact_solver!r}')
        if self.q0 is not None:
            try:
                q0 = tuple(float(v) for v in self.q0)
            except (TypeError, ValueError) as exc:
                raise InvalidConfigError(
                    'q0', f'must be a sequence of numbers, got {self.q0!r}'
                ) from exc
            bad = [i for i, v in enumerate(q0) if not math.isfinite(v)]
            if bad:
                raise InvalidConfigError('q0', f'entries {bad} are not finite: {q0!r}')
            object.__setattr__(self, 'q0', q0)
        object.__setattr__(self, 'q0_joints', _names_field('q0_joints', self.q0_joints))
        if self.q0_joints and (self.q0 is None or len(self.q0) != len(self.q0_joints)):
            given = 0 if self.q0 is None else len(self.q0)
            raise InvalidConfigError('q0_joints', f'names {len(self.q0_joints)} joints but q0 has {given} '
                                                  f'values: give one q0 value per named joint')
        if self.command_joints is not None:
            names = _names_field('command_joints', self.command_joints)
            if not names:
                raise InvalidConfigError('command_joints', 'give at least one joint, or None for every movable '
                                                           'joint')
            object.__setattr__(self, 'command_joints', names)
        _check_positive_real('max_force_scale', self.max_force_scale)
        if isinstance(self.gravity, bool) or not isinstance(self.gravity, (int, float)):
            raise InvalidConfigError('gravity', f'must be a real number, got {self.gravity!r}')
        if not math.isfinite(self.gravity) or self.gravity < 0.0:
            raise InvalidConfigError('gravity', f'must be finite and >= 0, got {self.gravity!r}')
        _check_positive_int('solver_iterations', self.solver_iterations)

    @property
    def physics_time_step(self) -> float:
        """Physics time step ``Ts / substeps`` [s]."""
        return self.sample_time / self.substeps


@dataclass(frozen=True)
class SimState:
    """Plant state after a reset or a step. Arrays are read-only copies.

    Attributes:
        time: Time since the last reset [s] (``steps * Ts``).
        q: Positions of every movable joint (commanded and held), URDF order, shape (n,) [m or rad].
        dq: Joint velocities measured by PyBullet (``getJointState``), shape (n,).
        ee_position: End-effector point in the world ("odom") frame, shape (3,) [m].
        ee_orientation: End-effector link orientation, quaternion (x, y, z, w), shape (4,).
    """

    time: float
    q: FloatArray
    dq: FloatArray
    ee_position: FloatArray
    ee_orientation: FloatArray
    _jacobian_of: Callable[[FloatArray], FloatArray] = field(repr=False, compare=False)
    _cache: list[FloatArray] = field(default_factory=list, repr=False, compare=False)

    @property
    def jacobian(self) -> FloatArray:
        """True position Jacobian d(ee_position)/dq_c at ``q``, world frame, over the commanded
        joints q_c (:attr:`Simulator.command_joints`, in their order), shape (3, n_c).

        For diagnostics only (the controller must not use it). Computed on first access (it is
        a function of ``q`` alone, so when does not matter while the simulator is open): a
        step whose Jacobian nobody reads does not pay for it.
        """
        if not self._cache:
            self._cache.append(self._jacobian_of(self.q))
        return self._cache[0]


@dataclass(frozen=True)
class _Joint:
    index: int
    name: str
    lower: float
    upper: float
    velocity_limit: float
    max_force: float


class Simulator:
    """A velocity-commanded PyBullet plant with its own physics client.

    Example:
        >>> with Simulator() as sim:
        ...     state = sim.reset()
        ...     state = sim.step([0.1, 0, 0, 0, 0, 0, 0, 0])

    Attributes:
        config: The configuration.
        joint_names: Movable joints in PyBullet index order (the order of :attr:`SimState.q`).
        n_joints: Number of movable joints ``n``.
        command_joints: The joints :meth:`step` commands, in the order of its ``omega``.
        command_index: Position of each commanded joint in :attr:`joint_names`.
        joint_indices: PyBullet joint index of each movable joint.
        sample_time: ``Ts`` [s].
        lower_limits: Lower position limits, shape (n,) (``-inf`` for an unlimited joint).
        upper_limits: Upper position limits, shape (n,) (``+inf`` for an unlimited joint).
        velocity_limits: Velocity limits, shape (n,) (``+inf`` where the URDF gives none).
        max_forces: Force bound of each velocity motor, shape (n,) [N or N m].
        ee_link: End-effector link name.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        """Connect a physics client, load the robot and reset it to the default ``q0``.

        Args:
            config: Configuration; ``None`` uses :class:`SimConfig` defaults (bundled youBot).

        Raises:
            ModelError: The URDF cannot be loaded, has no movable joint or no ``ee_link``.
            InvalidConfigError: ``config.q0`` has the wrong length or is outside the limits, or
                ``q0_joints`` / ``command_joints`` names a joint that is not movable or one twice.
        """
        self.config = config if config is not None else SimConfig()
        self._urdf = self.config.urdf_path if self.config.urdf_path is not None else str(DEFAULT_URDF)
        self._is_default_model = Path(self._urdf).resolve() == DEFAULT_URDF
        if not Path(self._urdf).is_file():
            raise ModelError(f'URDF not found: {self._urdf}')
        self.sample_time: float = float(self.config.sample_time)
        self._dt = self.config.physics_time_step
        self.ee_link: str = self.config.ee_link
        self._cid = -1
        self._closed = False
        mode = pb.GUI if self.config.gui else pb.DIRECT
        self._cid = pb.connect(mode)
        if self._cid < 0:
            raise SimulatorError('could not connect a PyBullet physics client')
        try:
            self._body = self._load_world()
            self._joints = self._read_joints()
            self._ee_index = self._find_link(self.ee_link)
            self._configure_body()
        except BaseException:
            self.close()
            raise
        self.joint_names: tuple[str, ...] = tuple(j.name for j in self._joints)
        self.n_joints: int = len(self._joints)
        self._indices = [j.index for j in self._joints]
        self.joint_indices: tuple[int, ...] = tuple(self._indices)
        self.lower_limits: FloatArray = _readonly(np.array([j.lower for j in self._joints]))
        self.upper_limits: FloatArray = _readonly(np.array([j.upper for j in self._joints]))
        self.velocity_limits: FloatArray = _readonly(np.array([j.velocity_limit for j in self._joints]))
        self.max_forces: FloatArray = _readonly(np.array([j.max_force for j in self._joints]))
        self._forces = [j.max_force for j in self._joints]
        self._lower = self.lower_limits.tolist()  # plain-float copies for the hot path
        self._upper = self.upper_limits.tolist()
        self._vel_limits = self.velocity_limits.tolist()
        self._zeros = [0.0] * self.n_joints
        try:
            self.command_joints: tuple[str, ...] = self._resolve_command_joints()
            self.command_index: tuple[int, ...] = tuple(self.joint_names.index(n) for n in self.command_joints)
            # Every movable joint, in URDF order: commands and Jacobians need no reordering.
            self._all_commanded = self.command_joints == self.joint_names
            self._cmd_idx = np.array(self.command_index, dtype=np.intp)
            self._ee_local, self._ee_local_orn = self._ee_local_frame()
            self._default_q0 = self._resolve_default_q0()
        except BaseException:
            self.close()
            raise
        self._steps = 0
        self._applied: list[float] = [0.0] * self.n_joints
        self._state = self._reset_joints(self._default_q0)

    # ------------------------------------------------------------------ public API

    @property
    def state(self) -> SimState:
        """The state after the last :meth:`reset` or :meth:`step`."""
        return self._state

    @property
    def default_q0(self) -> FloatArray:
        """The configuration :meth:`reset` uses when called without ``q0``."""
        return self._default_q0.copy()

    @property
    def n_commands(self) -> int:
        """Number of commanded joints ``n_c`` (the length of :meth:`step`'s ``omega``)."""
        return len(self.command_joints)

    def commanded(self, values: FloatArray) -> FloatArray:
        """The :attr:`command_joints` entries, in their order, of a vector over every movable joint
        (``SimState.q``, the limits); ``values`` itself when every joint is commanded."""
        return values if self._all_commanded else values[self._cmd_idx]

    @property
    def applied_command(self) -> FloatArray:
        """The last command after velocity-limit clipping, over every movable joint in URDF order
        (held joints 0), shape (n,) (zeros after a reset).

        The position-limit stop may reduce it further within a sub-step.
        """
        return np.array(self._applied)

    @property
    def urdf_path(self) -> Path:
        """The URDF the robot was loaded from (:data:`DEFAULT_URDF` unless ``config.urdf_path``)."""
        return Path(self._urdf)

    @property
    def physics_client(self) -> int:
        """PyBullet client id of this simulator (for advanced use, e.g. debug drawing)."""
        self._check_open()
        return self._cid

    @property
    def body_id(self) -> int:
        """PyBullet body id of the robot (changes on every reset)."""
        return self._body

    def reset(self, *, q0: ArrayLike | None = None) -> SimState:
        """Rebuild the world and place the robot at rest at ``q0``.

        The world is recreated from scratch (``resetSimulation`` and reload), so everything
        after a reset depends only on ``q0`` and the commands that follow. The plant draws no
        random numbers, so it takes no seed.

        Args:
            q0: Joint positions, shape (n,); ``None`` uses :attr:`default_q0`. Must be finite
                and inside the position limits.

        Returns:
            The state at time 0 (``dq`` = 0).

        Raises:
            InvalidConfigError: ``q0`` has the wrong length, a non-finite entry, or is outside
                the limits (the message names the joint).
        """
        self._check_open()
        q = self._default_q0 if q0 is None else self._validate_q0(q0, 'q0')
        self._body = self._load_world()
        self._configure_body()
        self._steps = 0
        self._applied = [0.0] * self.n_joints
        self._state = self._reset_joints(q)
        return self._state

    def step(self, omega: ArrayLike) -> SimState:
        """Hold the joint velocity command ``omega`` for one sample time.

        Each entry is clipped to its velocity limit, then applied with ``substeps`` physics
        steps; a joint that would leave its position range stops at the limit. Joints not in
        :attr:`command_joints` get zero velocity (held).

        Args:
            omega: Velocity commands of :attr:`command_joints`, in their order, shape (n_c,)
                [m/s or rad/s].

        Returns:
            The state at the end of the sample time.

        Raises:
            InvalidCommandError: Wrong length, or a NaN/inf entry (the message names the
                joint, its index and the value).
        """
        self._check_open()
        # Plain floats on the hot path: clip, the limit test and the motor call take lists.
        values = [min(max(v, -lim), lim) for v, lim in zip(self._validate_command(omega), self._vel_limits)]
        self._applied = values
        if self._far_from_limits(values):
            self._step_free(values)
            self._steps += 1
            self._state = self._read_state()
            return self._state
        cmd = np.array(values)
        cid, body, idx, dt = self._cid, self._body, self._indices, self._dt
        lower, upper = self.lower_limits, self.upper_limits
        states = pb.getJointStates(body, idx, physicsClientId=cid)
        for _ in range(self.config.substeps):
            q = np.array([s[0] for s in states])
            # Largest velocities that do not cross a limit within this sub-step (never outward
            # once at or past the limit).
            hi = np.maximum((upper - q) / dt, 0.0)
            lo = np.minimum((lower - q) / dt, 0.0)
            target = np.minimum(np.maximum(cmd, lo), hi)
            pb.setJointMotorControlArray(
                body,
                idx,
                pb.VELOCITY_CONTROL,
                targetVelocities=target.tolist(),
                forces=self._forces,
                physicsClientId=cid,
            )
            pb.stepSimulation(physicsClientId=cid)
            states = pb.getJointStates(body, idx, physicsClientId=cid)
            if self._clamp_to_limits(states):
                states = pb.getJointStates(body, idx, physicsClientId=cid)
        self._steps += 1
        self._state = self._read_state(states)
        return self._state

    def _far_from_limits(self, cmd: list[float]) -> bool:
        """Whether no joint can reach a position limit within this sample time.

        With a margin of twice the commanded travel, the per-sub-step limit logic of
        :meth:`step` would leave every target at ``cmd`` and clamp nothing, so the motors are set
        once and the sub-steps run bare: the same physics inputs, bit for bit, at the cost of
        the physics alone.
        """
        ts = self.sample_time
        for q, c, lo, hi in zip(self._state.q.tolist(), cmd, self._lower, self._upper):
            travel = 2.0 * abs(c) * ts
            if not (q + travel < hi and q - travel > lo):
                return False
        return True

    def _step_free(self, cmd: list[float]) -> None:
        cid, body = self._cid, self._body
        pb.setJointMotorControlArray(body, self._indices, pb.VELOCITY_CONTROL, targetVelocities=cmd,
                                     forces=self._forces, physicsClientId=cid)
        for _ in range(self.config.substeps):
            pb.stepSimulation(physicsClientId=cid)

    def close(self) -> None:
        """Disconnect the physics client. Safe to call more than once."""
        if self._cid >= 0:
            try:
                pb.disconnect(physicsClientId=self._cid)
            except pb.error:  # already disconnected (e.g. GUI window closed)
                pass
        self._cid = -1
        self._closed = True

    def __enter__(self) -> Simulator:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass

    def __repr__(self) -> str:
        status = 'closed' if self._closed else f'client {self._cid}'
        return f'Simulator({Path(self._urdf).name}, n={getattr(self, "n_joints", "?")}, {status})'

    # ------------------------------------------------------------------ internals

    def _check_open(self) -> None:
        if self._closed:
            raise SimulatorClosedError('the simulator is closed')

    def _load_world(self) -> int:
        cid = self._cid
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -float(self.config.gravity), physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self._dt,
            numSubSteps=0,
            numSolverIterations=self.config.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        if self.config.exact_solver:
            # resetSimulation restores PGS, so this is set on every load; Bullet prints a
            # two-line notice to the C stdout when switching, which is silenced.
            with _quiet_c_stdout():
                pb.setPhysicsEngineParameter(
                    constraintSolverType=pb.CONSTRAINT_SOLVER_LCP_DANTZIG, physicsClientId=cid
                )
        try:
            body = pb.loadURDF(
                self._urdf,
                basePosition=(0.0, 0.0, 0.0),
                baseOrientation=(0.0, 0.0, 0.0, 1.0),
                useFixedBase=True,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=cid,
            )
        except pb.error as exc:
            raise ModelError(f'cannot load URDF {self._urdf}: {exc}') from exc
        return body

    def _configure_body(self) -> None:
        """Zero all damping, disable sleeping, move PyBullet's joint-limit constraints aside.

        No damping: a joint moves exactly as its velocity motor commands. The position limits
        are enforced by :meth:`step`; PyBullet's limit constraint, engaged together with the
        velocity motor at a joint sitting exactly on its limit, makes the exact MLCP solve
        fail and Bullet fall back to PGS for that step (errors ~1e-5 on the other joints).
        It is therefore widened by :data:`_BACKSTOP` beyond the URDF limit, where it only
        acts as a backstop that the simulator's own clamping never lets a joint reach.
        """
        cid, body = self._cid, self._body
        for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
            pb.changeDynamics(
                body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=cid
            )
        # Never put the robot to sleep: a plant at rest must respond to the next command at once
        # and cost the same per step as a moving one.
        pb.changeDynamics(
            body, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid
        )
        for j in self._joints:
            if math.isfinite(j.lower) and math.isfinite(j.upper):
                pb.changeDynamics(
                    body,
                    j.index,
                    jointLowerLimit=j.lower - _BACKSTOP,
                    jointUpperLimit=j.upper + _BACKSTOP,
                    physicsClientId=cid,
                )

    def _read_joints(self) -> list[_Joint]:
        joints: list[_Joint] = []
        scale = float(self.config.max_force_scale)
        for i in range(pb.getNumJoints(self._body, physicsClientId=self._cid)):
            info = pb.getJointInfo(self._body, i, physicsClientId=self._cid)
            if info[2] not in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
                continue
            lower, upper = float(info[8]), float(info[9])
            if not lower <= upper:  # PyBullet's marker of an unlimited (continuous) joint
                lower, upper = -math.inf, math.inf
            vmax = float(info[11])
            effort = float(info[10])
            joints.append(
                _Joint(
                    index=i,
                    name=info[1].decode(),
                    lower=lower,
                    upper=upper,
                    velocity_limit=vmax if vmax > 0.0 else math.inf,
                    max_force=scale * (effort if effort > 0.0 else _FALLBACK_EFFORT),
                )
            )
        if not joints:
            raise ModelError(f'{self._urdf} has no prismatic or revolute joint')
        return joints

    def _find_link(self, name: str) -> int:
        links = []
        for i in range(pb.getNumJoints(self._body, physicsClientId=self._cid)):
            link = pb.getJointInfo(self._body, i, physicsClientId=self._cid)[12].decode()
            if link == name:
                return i
            links.append(link)
        raise ModelError(f'ee_link {name!r} is not a (non-root) link of {self._urdf}; links: {links}')

    def _ee_local_frame(self) -> tuple[tuple[float, float, float], _Quat]:
        """Pose of the ee link's URDF frame in its inertial (centre-of-mass) frame.

        PyBullet reports a link's centre-of-mass frame in double precision, but its URDF link
        frame (``getLinkState`` index 4/5) only in float32 precision (~1e-7 m), too coarse for
        finite differences. The ee point is therefore computed from the centre-of-mass frame
        and this fixed offset. ``calculateJacobian`` takes its point in the URDF link frame
        (verified against finite differences, also for a link with a non-zero inertial
        origin such as the iiwa's ``lbr_iiwa_link_7``), so the Jacobian point is the
        link-frame origin, ``[0, 0, 0]``, the same point as :attr:`SimState.ee_position`.

        Returns:
            The link-frame origin in the inertial frame and the link-frame orientation in the
            inertial frame (quaternion x, y, z, w).
        """
        info = pb.getDynamicsInfo(self._body, self._ee_index, physicsClientId=self._cid)
        inv = _quat_conj(info[4])  # inertial frame -> link frame
        x, y, z = _quat_rotate(inv, info[3])
        return (-x, -y, -z), inv

    def _resolve_default_q0(self) -> FloatArray:
        if self.config.q0 is not None and not self.config.q0_joints:
            return self._validate_q0(self.config.q0, 'SimConfig.q0')
        if self._is_default_model and self.joint_names == YOUBOT_JOINT_NAMES:
            q = self._validate_q0(YOUBOT_Q0, 'YOUBOT_Q0')
        else:
            q = np.clip(np.zeros(self.n_joints), self.lower_limits, self.upper_limits)
        if self.config.q0 is None:
            return q
        q = q.copy()
        for name, value in zip(self._known('q0_joints', self.config.q0_joints), self.config.q0):
            q[self.joint_names.index(name)] = value
        return self._validate_q0(q, 'SimConfig.q0')

    def _resolve_command_joints(self) -> tuple[str, ...]:
        names = self.config.command_joints
        return self.joint_names if names is None else self._known('command_joints', names)

    def _known(self, what: str, names: tuple[str, ...]) -> tuple[str, ...]:
        """``names``, each a movable joint of the robot (the field checked that none repeats)."""
        for i, name in enumerate(names):
            if name not in self.joint_names:
                raise InvalidConfigError(f'{what}[{i}]', f'{name!r} is not a movable joint of '
                                                         f'{Path(self._urdf).name}; its movable joints: '
                                                         f'{list(self.joint_names)}')
        return names

    def _validate_q0(self, q0: ArrayLike, what: str) -> FloatArray:
        try:
            q = np.array(q0, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InvalidConfigError(what, f'must be {self.n_joints} numbers, got {q0!r}') from exc
        if q.shape != (self.n_joints,):
            raise InvalidConfigError(what, f'expected {self.n_joints} joint positions, got {q.size}')
        rows = zip(self.joint_names, q, self.lower_limits, self.upper_limits)
        for i, (name, v, lo, hi) in enumerate(rows):
            if not math.isfinite(v):
                raise InvalidConfigError(what, f'joint {name!r} (index {i}) is {v!r}')
            if not lo <= v <= hi:
                raise InvalidConfigError(
                    what, f'joint {name!r} (index {i}) = {float(v)!r} is outside its limits '
                          f'[{float(lo)!r}, {float(hi)!r}]'
                )
        return q

    def _validate_command(self, omega: ArrayLike) -> list[float]:
        """The command over every movable joint (held joints 0) of one over :attr:`command_joints`."""
        n_c = len(self.command_joints)
        try:
            cmd = np.array(omega, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidCommandError(f'omega must be {n_c} numbers, got {omega!r}') from exc
        if cmd.shape != (n_c,):
            raise InvalidCommandError(
                f'omega must have shape ({n_c},) for command_joints {list(self.command_joints)}, '
                f'got shape {cmd.shape}'
            )
        values: list[float] = cmd.tolist()
        if not math.isfinite(sum(values)):  # one cheap test; the names only when it fails
            self._refuse_non_finite(cmd)
        if self._all_commanded:
            return values
        full = [0.0] * self.n_joints
        for i, v in zip(self.command_index, values):
            full[i] = v
        return full

    def _refuse_non_finite(self, cmd: FloatArray) -> None:
        bad = np.flatnonzero(~np.isfinite(cmd))
        if bad.size:
            joints = [(int(i), self.command_joints[i], float(cmd[i])) for i in bad]
            text = ', '.join(f'joint {name!r} (index {i}) = {v!r}' for i, name, v in joints)
            raise InvalidCommandError(f'omega has non-finite entries: {text}', joints)

    def _reset_joints(self, q: FloatArray) -> SimState:
        for j, v in zip(self._indices, q):
            pb.resetJointState(self._body, j, float(v), 0.0, physicsClientId=self._cid)
        # Motors hold the configuration until the first command.
        pb.setJointMotorControlArray(
            self._body,
            self._indices,
            pb.VELOCITY_CONTROL,
            targetVelocities=self._zeros,
            forces=self._forces,
            physicsClientId=self._cid,
        )
        return self._read_state()

    def _clamp_to_limits(self, states: Sequence[Sequence[Any]]) -> bool:
        """Put a joint that overshot its limit back on it, at rest; True if any was clamped."""
        clamped = False
        for k, (s, lo, hi) in enumerate(zip(states, self.lower_limits, self.upper_limits)):
            if s[0] > hi or s[0] < lo:
                pb.resetJointState(
                    self._body,
                    self._indices[k],
                    float(min(max(s[0], lo), hi)),
                    0.0,
                    physicsClientId=self._cid,
                )
                clamped = True
        return clamped

    def _read_state(self, states: Sequence[Sequence[Any]] | None = None) -> SimState:
        cid, body = self._cid, self._body
        if states is None:
            states = pb.getJointStates(body, self._indices, physicsClientId=cid)
        link = pb.getLinkState(body, self._ee_index, computeForwardKinematics=True, physicsClientId=cid)
        (px, py, pz), com_orn = link[0], link[1]
        rx, ry, rz = _quat_rotate(com_orn, self._ee_local)
        return SimState(
            time=self._steps * self.sample_time,
            q=_readonly([s[0] for s in states]),
            dq=_readonly([s[1] for s in states]),
            ee_position=_readonly([px + rx, py + ry, pz + rz]),
            ee_orientation=_readonly(_quat_mul(com_orn, self._ee_local_orn)),
            _jacobian_of=self._jacobian_at,
        )

    def _jacobian_at(self, q: FloatArray) -> FloatArray:
        """The true position Jacobian at ``q`` (the model is the same after a reset)."""
        self._check_open()
        jac_t, _ = pb.calculateJacobian(self._body, self._ee_index, _ORIGIN, q.tolist(), self._zeros,
                                        self._zeros, physicsClientId=self._cid)
        J = np.array(jac_t)
        return _readonly(J if self._all_commanded else J[:, self._cmd_idx])


def _quat_conj(q: _Vector) -> _Quat:
    return (-float(q[0]), -float(q[1]), -float(q[2]), float(q[3]))


def _quat_mul(a: _Vector, b: _Vector) -> _Quat:
    """Hamilton product ``a * b`` of (x, y, z, w) quaternions (plain floats: no numpy cost)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _quat_rotate(q: _Vector, v: _Vector) -> tuple[float, float, float]:
    """Rotate ``v`` by the unit (x, y, z, w) quaternion ``q``: ``v + w t + u x t``, ``t = 2 u x v``."""
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def _readonly(a: FloatArray | Sequence[float]) -> FloatArray:
    a = np.asarray(a, dtype=float)
    a.setflags(write=False)
    return a


def _check_positive_real(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidConfigError(name, f'must be a real number, got {value!r}')
    if not math.isfinite(value) or value <= 0.0:
        raise InvalidConfigError(name, f'must be finite and > 0, got {value!r}')


def _check_positive_int(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InvalidConfigError(name, f'must be an int, got {value!r}')
    if value < 1:
        raise InvalidConfigError(name, f'must be >= 1, got {value!r}')


def _names_field(name: str, value: Any) -> tuple[str, ...]:
    """A tuple of distinct, non-empty joint names (the field ``name``)."""
    if isinstance(value, str) or not isinstance(value, (tuple, list)):
        raise InvalidConfigError(name, f'must be a sequence of joint names, got {value!r}')
    names = tuple(value)
    for i, v in enumerate(names):
        if not isinstance(v, str) or not v:
            raise InvalidConfigError(f'{name}[{i}]', f'must be a non-empty joint name, got {v!r}')
        if v in names[:i]:
            raise InvalidConfigError(f'{name}[{i}]', f'{v!r} is given twice')
    return names


def sim_config(params: SimParams) -> SimConfig:
    """The plant configuration of the ``pjm_sim`` parameters."""
    kwargs: dict[str, object] = {'sample_time': params.sample_time, 'substeps': params.substeps,
                                 'gui': params.gui}
    if params.urdf_path:
        kwargs['urdf_path'] = str(resolve_urdf(params.urdf_path))
    if params.ee_link:
        kwargs['ee_link'] = params.ee_link
    if params.q0:
        kwargs['q0'] = tuple(params.q0)
    if params.q0_joints:
        kwargs['q0_joints'] = tuple(params.q0_joints)
    if params.command_joints:
        kwargs['command_joints'] = tuple(params.command_joints)
    return SimConfig(**kwargs)  # type: ignore[arg-type]


def resolve_urdf(path: str) -> Path:
    """A URDF path as given, or relative to ``pybullet_data`` (e.g. ``kuka_iiwa/model.urdf``).

    Raises:
        InvalidConfigError: neither exists (names the field ``urdf_path``).
    """
    given = Path(path).expanduser()
    if given.exists():
        return given
    import pybullet_data

    bundled = Path(pybullet_data.getDataPath()) / path
    if bundled.exists():
        return bundled
    raise InvalidConfigError('urdf_path', f'{path!r}: no such file here or in pybullet_data')
