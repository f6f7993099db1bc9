"""The plant's read-out: joint states, the end-effector pose and the true Jacobian, as a :class:`SimState`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pjm_control.rotation import Pose, quat_mul, quat_rotate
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

    def state(self, time: float, jacobian_of: Callable[[FloatArray], FloatArray],
              states: Sequence[Sequence[Any]] | None = None) -> SimState:
        """The state at ``time`` from the joint states (read now when ``states`` is None)."""
        cid, body = self._cid, self._body
        if states is None:
            states = pb.getJointStates(body, self._indices, physicsClientId=cid)
        link = pb.getLinkState(body, self._ee_index, computeForwardKinematics=True, physicsClientId=cid)
        (px, py, pz), com_orn = link[0], link[1]
        rx, ry, rz = quat_rotate(com_orn, self._ee_local)
        # One read-only array holds q, dq, the position and the orientation; the fields are views of it.
        values = [s[0] for s in states]
        values += [s[1] for s in states]
        values += (px + rx, py + ry, pz + rz)
        values += quat_mul(com_orn, self._ee_local_orn)
        n = len(states)
        a = readonly(values)
        return SimState(time=time, q=a[:n], dq=a[n:2 * n], ee_position=a[2 * n:2 * n + 3], ee_orientation=a[2 * n + 3:],
                        _jacobian_of=jacobian_of)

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
