"""The robot in PyBullet: the physics constants, the world with the URDF loaded, the end-effector frame.

Why each physics setting: ``doc/simulator.md``, "Physics settings".
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pjm_control.param_spec import ParamSet, ParamSpec, param
from pjm_control.rotation import Pose, quat_conj, quat_rotate
from pjm_sim.plant.errors import InvalidConfigError, ModelError

__all__ = [
    'DEFAULT_EE_LINK',
    'DEFAULT_URDF',
    'PhysicsParams',
    'configure_body',
    'ee_local_frame',
    'find_link',
    'load_world',
    'pb',
    'resolve_urdf',
]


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

DEFAULT_URDF: Path = Path(__file__).resolve().parents[1] / 'models' / 'youbot.urdf'
"""The bundled youBot model (primitive shapes, 8 movable joints)."""

DEFAULT_EE_LINK = 'ee_link'
"""End-effector link of the bundled youBot: gripper fingertip centre."""

_BACKSTOP = 0.1  # m or rad beyond a URDF limit where PyBullet's own limit constraint sits


@dataclass(frozen=True)
class PhysicsParams(ParamSet):
    """The physics constants of the plant, which no node parameter sets (checked like one).

    Attributes:
        max_force_scale: Force bound of each velocity motor as a multiple of the URDF joint
            effort (why 10: ``doc/simulator.md``, "Physics settings").
        gravity: Magnitude of gravity along world -z [m/s^2].
        exact_solver: Use Bullet's direct MLCP (Dantzig) constraint solver (why: the same
            section); ``False`` selects the iterative PGS solver.
        solver_iterations: Iterations of the PGS solver (PyBullet's default 50); with the exact
            solver only used if the MLCP solve fails and Bullet falls back to PGS.
    """

    node_name: ClassVar[str] = ''

    max_force_scale: float = param(10.0, ParamSpec(
        'double', 'Velocity motor force bound / URDF joint effort', '', low=0.0, low_open=True))
    gravity: float = param(9.81, ParamSpec('double', 'Gravity along world -z', 'm/s^2', low=0.0))
    exact_solver: bool = param(True, ParamSpec('bool', 'MLCP Dantzig constraint solver (false: PGS)'))
    solver_iterations: int = param(50, ParamSpec('integer', 'PGS solver iterations', low=1))


def resolve_urdf(path: str) -> Path:
    """A URDF path as given, or relative to ``pybullet_data`` (e.g. ``kuka_iiwa/model.urdf``);
    the empty path is the bundled youBot (:data:`DEFAULT_URDF`).

    Raises:
        InvalidConfigError: neither exists (names the field ``urdf_path``).
    """
    if not path:
        return DEFAULT_URDF
    given = Path(path).expanduser()
    if given.exists():
        return given
    import pybullet_data

    bundled = Path(pybullet_data.getDataPath()) / path
    if bundled.exists():
        return bundled
    raise InvalidConfigError('urdf_path', f'{path!r}: no such file here or in pybullet_data')


def load_world(cid: int, urdf: str, *, physics: PhysicsParams, time_step: float) -> int:
    """Rebuild the world of client ``cid`` (gravity, solver, time step) with the robot, fixed base;
    returns the robot's body id.

    Raises:
        ModelError: PyBullet cannot load the URDF.
    """
    pb.resetSimulation(physicsClientId=cid)
    pb.setGravity(0.0, 0.0, -float(physics.gravity), physicsClientId=cid)
    pb.setPhysicsEngineParameter(
        fixedTimeStep=time_step,
        numSubSteps=0,
        numSolverIterations=physics.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=cid,
    )
    if physics.exact_solver:
        # resetSimulation restores PGS, so this is set on every load; Bullet prints a
        # two-line notice to the C stdout when switching, which is silenced.
        with _quiet_c_stdout():
            pb.setPhysicsEngineParameter(
                constraintSolverType=pb.CONSTRAINT_SOLVER_LCP_DANTZIG, physicsClientId=cid
            )
    try:
        body: int = pb.loadURDF(
            urdf,
            basePosition=(0.0, 0.0, 0.0),
            baseOrientation=(0.0, 0.0, 0.0, 1.0),
            useFixedBase=True,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
    except pb.error as exc:
        raise ModelError(f'cannot load URDF {urdf}: {exc}') from exc
    return body


def configure_body(cid: int, body: int, limits: Sequence[tuple[int, float, float]]) -> None:
    """Zero all damping, disable sleeping, move PyBullet's joint-limit constraints aside.

    No damping: a joint moves exactly as its velocity motor commands. The position limits
    are enforced by :meth:`pjm_sim.plant.Simulator.step`; PyBullet's limit constraint, engaged
    together with the velocity motor at a joint sitting exactly on its limit, makes the exact
    MLCP solve fail and Bullet fall back to PGS for that step (errors ~1e-5 on the other joints).
    It is therefore widened by :data:`_BACKSTOP` beyond the URDF limit, where it only acts as a
    backstop that the simulator's own clamping never lets a joint reach.

    Args:
        cid: Physics client.
        body: The robot.
        limits: ``(joint index, lower, upper)`` of each joint with finite limits.
    """
    for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
        pb.changeDynamics(
            body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=cid
        )
    # Never put the robot to sleep: a plant at rest must respond to the next command at once
    # and cost the same per step as a moving one.
    pb.changeDynamics(
        body, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid
    )
    for index, lower, upper in limits:
        pb.changeDynamics(
            body,
            index,
            jointLowerLimit=lower - _BACKSTOP,
            jointUpperLimit=upper + _BACKSTOP,
            physicsClientId=cid,
        )


def find_link(cid: int, body: int, name: str, *, urdf: str) -> int:
    """The PyBullet index of the link ``name``.

    Raises:
        ModelError: the robot has no such (non-root) link (names its links).
    """
    links = []
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        link = pb.getJointInfo(body, i, physicsClientId=cid)[12].decode()
        if link == name:
            return i
        links.append(link)
    raise ModelError(f'ee_link {name!r} is not a (non-root) link of {urdf}; links: {links}')


def ee_local_frame(cid: int, body: int, ee_index: int) -> Pose:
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
    info = pb.getDynamicsInfo(body, ee_index, physicsClientId=cid)
    inv = quat_conj(info[4])  # inertial frame -> link frame
    x, y, z = quat_rotate(inv, info[3])
    return (-x, -y, -z), inv
