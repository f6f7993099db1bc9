"""The :class:`Simulator`: a velocity-commanded PyBullet plant with a Gymnasium-like ``reset``/``step`` API."""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from itertools import repeat
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pjm_sim.plant.errors import (
    InvalidCommandError,
    InvalidConfigError,
    ModelError,
    SimulatorClosedError,
    SimulatorError,
)
from pjm_sim.plant.joints import JointSet, read_joints
from pjm_sim.plant.measurement import Measurement
from pjm_sim.plant.model import (
    DEFAULT_EE_LINK,
    DEFAULT_URDF,
    PhysicsParams,
    configure_body,
    ee_local_frame,
    find_link,
    load_world,
    pb,
    resolve_urdf,
)
from pjm_sim.plant.state import Readout, SimState, readonly
from pjm_sim.run_config import SimParams

__all__ = ['Simulator']

FloatArray = NDArray[np.float64]
_FLOAT64 = np.dtype(np.float64)  # the native float64 dtype object; any other (e.g. '>f8') takes the copying path


class Simulator:
    """A velocity-commanded PyBullet plant with its own physics client.

    Example:
        >>> with Simulator() as sim:
        ...     state = sim.reset()
        ...     state = sim.step([0.1, 0, 0, 0, 0, 0, 0, 0])

    Args:
        params: The ``pjm_sim`` parameters; the plant uses ``urdf_path``, ``ee_link``,
            ``sample_time``, ``substeps``, ``gui``, ``q0``, ``q0_joints``, ``command_joints``,
            ``joint_acceleration_limits`` and the measurement knobs (:mod:`pjm_sim.plant.measurement`)
            (``None``: the defaults, the bundled youBot).
        physics: The physics constants (``None``: :class:`PhysicsParams` defaults).

    Attributes:
        params: The ``pjm_sim`` parameters.
        physics: The physics constants.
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

    def __init__(self, params: SimParams | None = None, *, physics: PhysicsParams | None = None) -> None:
        """Connect a physics client, load the robot and reset it to the default ``q0``.

        Raises:
            InvalidConfigError: ``urdf_path`` is found neither as given nor in ``pybullet_data``;
                ``q0`` has the wrong length or is outside the limits; ``q0_joints`` or
                ``command_joints`` names a joint that is not movable.
            ModelError: The URDF cannot be loaded, has no movable joint or no ``ee_link``.
        """
        self.params = params if params is not None else SimParams()
        self.physics = physics if physics is not None else PhysicsParams()
        self._urdf = str(resolve_urdf(self.params.urdf_path))
        self._is_default_model = Path(self._urdf).resolve() == DEFAULT_URDF
        if not Path(self._urdf).is_file():
            raise ModelError(f'URDF not found: {self._urdf}')
        self.sample_time: float = float(self.params.sample_time)
        self._substeps = self.params.substeps
        self._dt = self.sample_time / self._substeps
        self.ee_link: str = self.params.ee_link or DEFAULT_EE_LINK
        self._cid = -1
        self._closed = False
        self._cid = pb.connect(pb.GUI if self.params.gui else pb.DIRECT)
        if self._cid < 0:
            raise SimulatorError('could not connect a PyBullet physics client')
        try:
            self._body = load_world(self._cid, self._urdf, physics=self.physics, time_step=self._dt)
            joints = read_joints(self._cid, self._body, urdf=self._urdf, max_force_scale=self.physics.max_force_scale)
            self._ee_index = find_link(self._cid, self._body, self.ee_link, urdf=self._urdf)
            self._limited = [(j.index, j.lower, j.upper) for j in joints
                             if math.isfinite(j.lower) and math.isfinite(j.upper)]
            configure_body(self._cid, self._body, self._limited)
        except BaseException:
            self.close()
            raise
        self._joints = JointSet(joints, urdf=self._urdf)
        self.joint_names: tuple[str, ...] = self._joints.names
        self.n_joints: int = len(joints)
        self._indices = [j.index for j in joints]
        self.joint_indices: tuple[int, ...] = tuple(self._indices)
        self.lower_limits: FloatArray = readonly(self._joints.lower)
        self.upper_limits: FloatArray = readonly(self._joints.upper)
        self.velocity_limits: FloatArray = readonly(np.array([j.velocity_limit for j in joints]))
        self.max_forces: FloatArray = readonly(np.array([j.max_force for j in joints]))
        self._forces = [j.max_force for j in joints]
        self._lower = self.lower_limits.tolist()  # plain-float copies for the hot path
        self._upper = self.upper_limits.tolist()
        self._vel_limits = self.velocity_limits.tolist()
        self._neg_limits = [-v for v in self._vel_limits]
        self._two_ts = 2.0 * self.sample_time  # 2 |c| Ts == |c| (2 Ts) bit for bit: doubling is exact
        self._zeros = [0.0] * self.n_joints
        try:
            self.command_joints: tuple[str, ...] = self._joints.command_joints(self.params)
            self.command_index: tuple[int, ...] = tuple(self.joint_names.index(n) for n in self.command_joints)
            self._n_c = len(self.command_joints)
            # Every movable joint, in URDF order: commands and Jacobians need no reordering.
            self._all_commanded = self.command_joints == self.joint_names
            self._cmd_idx = np.array(self.command_index, dtype=np.intp)
            self._ee_local = ee_local_frame(self._cid, self._body, self._ee_index)
            self._default_q0 = self._joints.default_q0(self.params, youbot=self._is_default_model)
        except BaseException:
            self.close()
            raise
        try:
            self._ramp = self._velocity_ramp()
        except BaseException:
            self.close()
            raise
        self._measurement = Measurement(self.params)
        self._measures = self._measurement.active
        self._steps = 0
        self._applied: list[float] = [0.0] * self.n_joints
        self._readout = self._new_readout()
        self._state = self._reset_joints(self._default_q0)
        self._seen = self._measurement.reset(self._state)

    # ------------------------------------------------------------------ public API

    @property
    def state(self) -> SimState:
        """The measured state after the last :meth:`reset` or :meth:`step` (what they returned; the true
        state itself unless a measurement knob is on, :mod:`pjm_sim.plant.measurement`)."""
        return self._seen

    @property
    def true_state(self) -> SimState:
        """The noise-free, undelayed state after the last :meth:`reset` or :meth:`step`."""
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
        """The URDF the robot was loaded from (:data:`DEFAULT_URDF` unless ``params.urdf_path``)."""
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
        after a reset depends only on ``q0`` and the commands that follow. The physics draws no
        random numbers; the measurement noise (if any) restarts from ``noise_seed`` at every reset.

        Args:
            q0: Joint positions, shape (n,); ``None`` uses :attr:`default_q0`. Must be finite
                and inside the position limits.

        Returns:
            The measured state at time 0 (``dq`` = 0 before noise); :attr:`true_state` is the truth.

        Raises:
            InvalidConfigError: ``q0`` has the wrong length, a non-finite entry, or is outside
                the limits (the message names the joint).
        """
        self._check_open()
        q = self._default_q0 if q0 is None else self._joints.check_q0(q0, 'q0')
        self._body = load_world(self._cid, self._urdf, physics=self.physics, time_step=self._dt)
        configure_body(self._cid, self._body, self._limited)
        self._readout = self._new_readout()
        self._steps = 0
        self._applied = [0.0] * self.n_joints
        self._state = self._reset_joints(q)
        self._seen = self._measurement.reset(self._state)
        return self._seen

    def step(self, omega: ArrayLike) -> SimState:
        """Hold the joint velocity command ``omega`` for one sample time.

        Each entry is clipped to its velocity limit and, with ``joint_acceleration_limits``, to within
        a_i Ts of the velocity applied in the previous sample (a drive's ramp), then applied with
        ``substeps`` physics steps; a joint that would leave its position range stops at the limit. Joints not in
        :attr:`command_joints` get zero velocity (held).

        Args:
            omega: Velocity commands of :attr:`command_joints`, in their order, shape (n_c,)
                [m/s or rad/s].

        Returns:
            The measured state at the end of the sample time (noise, delay:
            :mod:`pjm_sim.plant.measurement`); :attr:`true_state` is the truth.

        Raises:
            InvalidCommandError: Wrong length, or a NaN/inf entry (the message names the
                joint, its index and the value).
        """
        if self._closed:
            self._check_open()
        # Plain floats on the hot path: clip, the limit test and the motor call take lists.
        values = self._validate_command(omega)
        if not (all(map(operator.le, values, self._vel_limits)) and all(map(operator.ge, values, self._neg_limits))):
            values = [min(max(v, -lim), lim) for v, lim in zip(values, self._vel_limits)]  # else: each v itself
        if self._ramp is not None:
            values = [min(max(v, p - r), p + r) for v, p, r in zip(values, self._applied, self._ramp)]
        self._applied = values
        if self._far_from_limits(values):
            self._step_free(values)
            self._steps += 1
            self._state = self._readout.state(self._steps * self.sample_time, self._jacobian_at)
        else:
            self._step_at_limits(values)
        self._seen = self._measurement.observe(self._state) if self._measures else self._state
        return self._seen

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

    # ------------------------------------------------------------------ stepping

    def _far_from_limits(self, cmd: list[float]) -> bool:
        """Whether no joint can reach a position limit within this sample time.

        With a margin of twice the commanded travel, the per-sub-step limit logic of
        :meth:`_step_at_limits` would leave every target at ``cmd`` and clamp nothing, so the
        motors are set once and the sub-steps run bare: the same physics inputs, bit for bit, at
        the cost of the physics alone.
        """
        q = self._readout.last_q  # self._state.q, as floats
        # First with the largest travel for every joint: rounding is monotonic, so where it holds, each
        # joint's own test (q + 2 |c| Ts < upper, q - 2 |c| Ts > lower) holds too.
        most = repeat(max(map(abs, cmd)) * self._two_ts)
        if all(map(operator.lt, map(operator.add, q, most), self._upper)) and \
                all(map(operator.gt, map(operator.sub, q, most), self._lower)):
            return True
        travel = list(map(operator.mul, map(abs, cmd), repeat(self._two_ts)))  # 2 |c| Ts, each joint
        return (all(map(operator.lt, map(operator.add, q, travel), self._upper))
                and all(map(operator.gt, map(operator.sub, q, travel), self._lower)))

    def _step_free(self, cmd: list[float]) -> None:
        cid, body = self._cid, self._body
        pb.setJointMotorControlArray(body, self._indices, pb.VELOCITY_CONTROL, targetVelocities=cmd,
                                     forces=self._forces, physicsClientId=cid)
        for _ in range(self._substeps):
            pb.stepSimulation(physicsClientId=cid)

    def _step_at_limits(self, values: list[float]) -> None:
        """One sample time near a position limit: each sub-step's targets stop at the limits."""
        cmd = np.array(values)
        cid, body, idx, dt = self._cid, self._body, self._indices, self._dt
        lower, upper = self.lower_limits, self.upper_limits
        states = pb.getJointStates(body, idx, physicsClientId=cid)
        for _ in range(self._substeps):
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
        self._state = self._readout.state(self._steps * self.sample_time, self._jacobian_at, states)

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

    # ------------------------------------------------------------------ internals

    def _velocity_ramp(self) -> list[float] | None:
        """Largest velocity change per sample, a_i Ts, of every movable joint (inf where held), or None
        without ``joint_acceleration_limits``."""
        acc = self.params.joint_acceleration_limits
        if not acc:
            return None
        if len(acc) != len(self.command_joints):
            raise InvalidConfigError('joint_acceleration_limits', f'{len(acc)} values for the '
                                     f'{len(self.command_joints)} commanded joints {list(self.command_joints)}: '
                                     f'give one per commanded joint')
        ramp = [math.inf] * self.n_joints
        for i, a in zip(self.command_index, acc):
            ramp[i] = a * self.sample_time
        return ramp

    def _check_open(self) -> None:
        if self._closed:
            raise SimulatorClosedError('the simulator is closed')

    def _new_readout(self) -> Readout:
        return Readout(cid=self._cid, body=self._body, indices=self._indices, ee_index=self._ee_index,
                       ee_local=self._ee_local, columns=None if self._all_commanded else self._cmd_idx)

    def _validate_command(self, omega: ArrayLike) -> list[float]:
        """The command over every movable joint (held joints 0) of one over :attr:`command_joints`."""
        n_c = self._n_c
        if type(omega) is np.ndarray and omega.dtype is _FLOAT64 and omega.shape == (n_c,):
            cmd = omega  # only read: the copy below is for other inputs
        else:
            cmd = self._as_array(omega, n_c)
        values: list[float] = cmd.tolist()
        if not math.isfinite(sum(values)):  # one cheap test; the names only when it fails
            self._refuse_non_finite(cmd)
        if self._all_commanded:
            return values
        full = [0.0] * self.n_joints
        for i, v in zip(self.command_index, values):
            full[i] = v
        return full

    def _as_array(self, omega: ArrayLike, n_c: int) -> FloatArray:
        try:
            cmd = np.array(omega, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidCommandError(f'omega must be {n_c} numbers, got {omega!r}') from exc
        if cmd.shape != (n_c,):
            raise InvalidCommandError(
                f'omega must have shape ({n_c},) for command_joints {list(self.command_joints)}, '
                f'got shape {cmd.shape}'
            )
        return cmd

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
        return self._readout.state(self._steps * self.sample_time, self._jacobian_at)

    def pose_jacobian(self, q: FloatArray) -> FloatArray:
        """The true 6 x n_c Jacobian (position over world-frame angular rows) at the full joint vector ``q``
        (``SimState.q``), over the commanded joints; diagnostics of task pose only."""
        self._check_open()
        return self._readout.pose_jacobian(np.asarray(q, dtype=np.float64))

    def _jacobian_at(self, q: FloatArray) -> FloatArray:
        """The true position Jacobian at ``q`` (the model is the same after a reset)."""
        self._check_open()
        return self._readout.jacobian(q)
