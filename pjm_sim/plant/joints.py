"""The robot's movable joints and what the ``pjm_sim`` parameters say about them.

:class:`pjm_sim.run_config.SimParams` checks the values alone (names distinct and non-empty, one
``q0`` value per ``q0_joints`` name); this module checks them against the loaded robot, once: each
named joint is a movable joint of the URDF, and every initial configuration is finite and inside
the position limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pjm_control.controller_params import YOUBOT_JOINT_NAMES
from pjm_sim.plant.errors import InvalidConfigError, ModelError
from pjm_sim.plant.model import pb
from pjm_sim.run_config import SimParams

__all__ = ['YOUBOT_Q0', 'Joint', 'JointSet', 'read_joints']

FloatArray = NDArray[np.float64]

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

_FALLBACK_EFFORT = 100.0  # N or N m, for URDF joints that give no effort (effort <= 0)


@dataclass(frozen=True)
class Joint:
    """One movable joint as PyBullet loaded it.

    Attributes:
        index: PyBullet joint index.
        name: URDF joint name.
        lower, upper: Position limits (``-inf``/``+inf`` for an unlimited joint) [m or rad].
        velocity_limit: Velocity limit (``+inf`` where the URDF gives none) [m/s or rad/s].
        max_force: Force bound of its velocity motor [N or N m].
    """

    index: int
    name: str
    lower: float
    upper: float
    velocity_limit: float
    max_force: float


def read_joints(cid: int, body: int, *, urdf: str, max_force_scale: float) -> tuple[Joint, ...]:
    """The prismatic and revolute joints of ``body``, in PyBullet index order.

    Raises:
        ModelError: the robot has none.
    """
    joints: list[Joint] = []
    scale = float(max_force_scale)
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        info = pb.getJointInfo(body, i, physicsClientId=cid)
        if info[2] not in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
            continue
        lower, upper = float(info[8]), float(info[9])
        if not lower <= upper:  # PyBullet's marker of an unlimited (continuous) joint
            lower, upper = -math.inf, math.inf
        vmax = float(info[11])
        effort = float(info[10])
        joints.append(Joint(index=i, name=info[1].decode(), lower=lower, upper=upper,
                            velocity_limit=vmax if vmax > 0.0 else math.inf,
                            max_force=scale * (effort if effort > 0.0 else _FALLBACK_EFFORT)))
    if not joints:
        raise ModelError(f'{urdf} has no prismatic or revolute joint')
    return tuple(joints)


class JointSet:
    """The movable joints of a loaded robot with the rules the parameters must obey on them.

    Args:
        joints: The movable joints, in PyBullet index order.
        urdf: The robot's URDF (named in errors).

    Attributes:
        names: Joint names, in order.
        lower, upper: Position limits, shape (n,).
    """

    def __init__(self, joints: Sequence[Joint], *, urdf: str) -> None:
        self.names: tuple[str, ...] = tuple(j.name for j in joints)
        self.lower: FloatArray = np.array([j.lower for j in joints])
        self.upper: FloatArray = np.array([j.upper for j in joints])
        self._urdf = urdf

    def known(self, what: str, names: Sequence[str]) -> tuple[str, ...]:
        """``names``, each a movable joint of the robot (:class:`SimParams` checked that none repeats).

        Raises:
            InvalidConfigError: naming ``what[i]``, the joint and the robot's movable joints.
        """
        for i, name in enumerate(names):
            if name not in self.names:
                raise InvalidConfigError(f'{what}[{i}]', f'{name!r} is not a movable joint of '
                                                         f'{Path(self._urdf).name}; its movable joints: '
                                                         f'{list(self.names)}')
        return tuple(names)

    def command_joints(self, params: SimParams) -> tuple[str, ...]:
        """The joints ``params.command_joints`` names (empty: every movable joint, in order)."""
        return self.known('command_joints', params.command_joints) if params.command_joints else self.names

    def default_q0(self, params: SimParams, *, youbot: bool) -> FloatArray:
        """The configuration a reset without ``q0`` uses: ``params.q0`` over every joint, or over the
        ``q0_joints`` it names with the robot default elsewhere (:data:`YOUBOT_Q0` for the bundled
        youBot, ``youbot``; else zeros clipped into the limits).

        Raises:
            InvalidConfigError: an unknown joint name, or a configuration outside the limits.
        """
        if params.q0 and not params.q0_joints:
            return self.check_q0(params.q0, 'q0')
        if youbot and self.names == YOUBOT_JOINT_NAMES:
            q = self.check_q0(YOUBOT_Q0, 'YOUBOT_Q0')
        else:
            q = np.clip(np.zeros(len(self.names)), self.lower, self.upper)
        if not params.q0:
            return q
        q = q.copy()
        for name, value in zip(self.known('q0_joints', params.q0_joints), params.q0):
            q[self.names.index(name)] = value
        return self.check_q0(q, 'q0')

    def check_q0(self, q0: ArrayLike, what: str) -> FloatArray:
        """``q0`` as an array of one finite position per joint, inside the limits.

        Raises:
            InvalidConfigError: naming ``what`` and the offending joint, its index and value.
        """
        n = len(self.names)
        try:
            q = np.array(q0, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InvalidConfigError(what, f'must be {n} numbers, got {q0!r}') from exc
        if q.shape != (n,):
            raise InvalidConfigError(what, f'expected {n} joint positions, got {q.size}')
        for i, (name, v, lo, hi) in enumerate(zip(self.names, q, self.lower, self.upper)):
            if not math.isfinite(v):
                raise InvalidConfigError(what, f'joint {name!r} (index {i}) is {v!r}')
            if not lo <= v <= hi:
                raise InvalidConfigError(
                    what, f'joint {name!r} (index {i}) = {float(v)!r} is outside its limits '
                          f'[{float(lo)!r}, {float(hi)!r}]'
                )
        return q
