"""Rotations and rigid poses as unit quaternions, ROS-free and in plain floats.

Quaternions are ``(x, y, z, w)``, as ROS messages, PyBullet and tf2 order them; a pose is
``(translation, quaternion)``. The functions take any sequence (PyBullet tuples, numpy rows) and
return tuples of Python floats: they run once per plant step and per TF frame, where numpy's
per-call cost would dominate. The plant (:mod:`pjm_sim.plant`) and the viewer transforms
(:mod:`pjm_sim.visualization`) use them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = [
    'IDENTITY',
    'Pose',
    'Quat',
    'Vec3',
    'compose',
    'quat_conj',
    'quat_from_rpy',
    'quat_mul',
    'quat_rotate',
]

Quat = tuple[float, float, float, float]
"""A quaternion ``(x, y, z, w)``."""
Vec3 = tuple[float, float, float]
"""A vector ``(x, y, z)``."""
Pose = tuple[Vec3, Quat]
"""A rigid pose: translation [m] and unit quaternion."""

IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)
"""The identity rotation."""


def quat_conj(q: Sequence[float]) -> Quat:
    """The conjugate of ``q``: the inverse rotation of a unit quaternion."""
    return (-float(q[0]), -float(q[1]), -float(q[2]), float(q[3]))


def quat_mul(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product ``a * b``: the rotation ``b`` followed, in the outer frame, by ``a``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_rotate(q: Sequence[float], v: Sequence[float]) -> Vec3:
    """Rotate ``v`` by the unit quaternion ``q``: ``v + w t + u x t`` with ``t = 2 u x v``."""
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Quat:
    """URDF ``rpy`` angles [rad] (fixed axes x, y, z: ``R = Rz(yaw) Ry(pitch) Rx(roll)``) as a quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def compose(a: Pose, b: Pose) -> Pose:
    """The pose product ``a * b``: ``b`` (given in ``a``'s frame) expressed in ``a``'s parent frame."""
    (ta, qa), (tb, qb) = a, b
    r = quat_rotate(qa, tb)
    return (ta[0] + r[0], ta[1] + r[1], ta[2] + r[2]), quat_mul(qa, qb)
