"""The plant's read-out: joint states, the end-effector pose and the true Jacobian, as a :class:`SimState`."""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pjm_control.rotation import Pose
from pjm_sim.plant.model import pb

__all__ = ['Readout', 'SimState', 'readonly']

FloatArray = NDArray[np.float64]
_ORIGIN = [0.0, 0.0, 0.0]


def readonly(a: FloatArray | Sequence[float]) -> FloatArray:
    """``a`` as a float array that cannot be written."""
    a = np.asarray(a, dtype=float)
    a.setflags(write=False)
    return a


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

    @classmethod
    def of(cls, time: float, q: FloatArray, dq: FloatArray, ee_position: FloatArray, ee_orientation: FloatArray,
           jacobian_of: Callable[[FloatArray], FloatArray]) -> SimState:
        """The state of these (read-only) arrays, built without the frozen ``__init__``'s per-field
        ``object.__setattr__`` (the plant builds one per step): the same fields, the same object."""
        state = object.__new__(cls)
        object.__setattr__(state, '__dict__', {'time': time, 'q': q, 'dq': dq, 'ee_position': ee_position,
                                               'ee_orientation': ee_orientation, '_jacobian_of': jacobian_of,
                                               '_cache': []})
        return state

    @property
    def jacobian(self) -> FloatArray:
        """True position Jacobian d(ee_position)/dq_c at ``q``, world frame, over the commanded
        joints q_c (:attr:`pjm_sim.plant.Simulator.command_joints`, in their order), shape (3, n_c).

        For diagnostics only (the controller must not use it). Computed on first access (it is
        a function of ``q`` alone, so when does not matter while the simulator is open): a
        step whose Jacobian nobody reads does not pay for it.
        """
        if not self._cache:
            self._cache.append(self._jacobian_of(self.q))
        return self._cache[0]


class Readout:
    """Reads one loaded robot's state out of PyBullet.

    Args:
        cid: Physics client.
        body: The robot's body id (a new read-out after every reload).
        indices: PyBullet index of each movable joint.
        ee_index: PyBullet index of the end-effector link.
        ee_local: The ee link frame in its inertial frame (:func:`pjm_sim.plant.model.ee_local_frame`).
        columns: Positions of the commanded joints among the movable ones; ``None``: every joint,
            in order.
    """

    def __init__(self, *, cid: int, body: int, indices: list[int], ee_index: int, ee_local: Pose,
                 columns: NDArray[np.intp] | None) -> None:
        self._cid, self._body, self._indices, self._ee_index = cid, body, indices, ee_index
        self._ee_local, self._ee_local_orn = ee_local
        self._columns = columns
        self._zeros = [0.0] * len(indices)
        n = len(indices)
        self._q, self._dq, self._position, self._orientation = (slice(0, n), slice(n, 2 * n),
                                                                slice(2 * n, 2 * n + 3), slice(2 * n + 3, 2 * n + 7))
        self._pack = struct.Struct(f'={2 * len(indices) + 7}d').pack  # q, dq, position, orientation
        self.last_q: tuple[float, ...] = ()
        """The joint positions of the last :meth:`state`, as floats (the plant's limit test reads them)."""

    def state(self, time: float, jacobian_of: Callable[[FloatArray], FloatArray],
              states: Sequence[Sequence[Any]] | None = None) -> SimState:
        """The state at ``time`` from the joint states (read now when ``states`` is None)."""
        cid, body = self._cid, self._body
        if states is None:
            states = pb.getJointStates(body, self._indices, physicsClientId=cid)
        link = pb.getLinkState(body, self._ee_index, computeForwardKinematics=True, physicsClientId=cid)
        (px, py, pz), (x, y, z, w) = link[0], link[1]  # the link's inertial frame in the world
        # The ee point: position + quat_rotate(orientation, ee_local), orientation: quat_mul(orientation,
        # ee_local_orn), written out (the same operations in the same order: the same bits) because
        # this runs once per plant step.
        vx, vy, vz = self._ee_local
        tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
        bx, by, bz, bw = self._ee_local_orn
        columns = zip(*states)  # positions, velocities, reaction forces, torques
        q = self.last_q = next(columns)
        # One read-only array holds q, dq, the position and the orientation; the fields are views of it.
        # Packed as doubles into immutable bytes: the array is read-only without a flag to set, and its
        # numbers are PyBullet's floats bit for bit.
        a = np.frombuffer(self._pack(
            *q, *next(columns),
            px + (vx + w * tx + (y * tz - z * ty)), py + (vy + w * ty + (z * tx - x * tz)),
            pz + (vz + w * tz + (x * ty - y * tx)),
            w * bx + bw * x + y * bz - z * by, w * by + bw * y + z * bx - x * bz,
            w * bz + bw * z + x * by - y * bx, w * bw - x * bx - y * by - z * bz))
        return SimState.of(time, a[self._q], a[self._dq], a[self._position], a[self._orientation], jacobian_of)

    def jacobian(self, q: FloatArray) -> FloatArray:
        """The true position Jacobian at ``q`` over the commanded joints (the model is the same after a reset)."""
        jac_t, _ = pb.calculateJacobian(self._body, self._ee_index, _ORIGIN, q.tolist(), self._zeros,
                                        self._zeros, physicsClientId=self._cid)
        J = np.array(jac_t)
        return readonly(J if self._columns is None else J[:, self._columns])

    def pose_jacobian(self, q: FloatArray) -> FloatArray:
        """The true 6 x n_c Jacobian at ``q``: the position rows of :meth:`jacobian` over the world-frame angular
        rows (``calculateJacobian``'s angular part), for task pose."""
        jac_t, jac_r = pb.calculateJacobian(self._body, self._ee_index, _ORIGIN, q.tolist(), self._zeros,
                                            self._zeros, physicsClientId=self._cid)
        J = np.vstack([np.array(jac_t), np.array(jac_r)])
        return readonly(J if self._columns is None else J[:, self._columns])
