"""Independent check of a task-pose run from its bag: numpy quaternions only, none of the package's maths.

    .venv/bin/python test/pose_check.py RUN_DIR [RUN_DIR ...]

Reads /ee_pose with rosbags and the goal offsets from the run's params.yaml with PyYAML, builds the
goal orientation q_goal = q(r) * q_0 (world frame, R_goal = Exp(r) R_0; after a disturbance
q(r2) * q_goal; q_0 itself for the circle) and prints, per run, the final position error per axis (m)
against chi(0) + goal_offset (+ disturbance_offset; NaN for the circle, whose goal moves) and the angle
(deg) between q_goal and the final orientation, plus its per-axis rotation-vector components (deg).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def qexp(r: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation vector."""
    theta = float(np.linalg.norm(r))
    if theta == 0.0:
        return np.array([0.0, 0.0, 0.0, 1.0])
    return np.concatenate([np.sin(theta / 2) * r / theta, [np.cos(theta / 2)]])


def qlog(q: np.ndarray) -> np.ndarray:
    """Rotation vector of a unit quaternion (shortest: w >= 0)."""
    q = q / np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    s = float(np.linalg.norm(q[:3]))
    return np.zeros(3) if s == 0.0 else 2.0 * np.arctan2(s, q[3]) * q[:3] / s


def ee_poses(run: Path) -> tuple[np.ndarray, np.ndarray]:
    """Positions (K, 3) and quaternions (K, 4) of /ee_pose, in stamp order."""
    rows = []
    with AnyReader([run / 'bag']) as reader:
        conns = [c for c in reader.connections if c.topic == '/ee_pose']
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            p, o = m.pose.position, m.pose.orientation
            rows.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, p.x, p.y, p.z, o.x, o.y, o.z, o.w))
    a = np.array(sorted(rows))
    return a[:, 1:4], a[:, 4:8]


def check(run: Path) -> dict[str, object]:
    """Final position error (m, per axis) and orientation error (deg: angle and per-axis components)."""
    params = yaml.safe_load((run / 'params.yaml').read_text())
    ref = params['pjm_reference']['ros__parameters']
    pos, quat = ee_poses(run)
    scenario = ref.get('scenario', 'regulation')
    r = np.array(ref.get('goal_orientation_offset', [0.0, 0.0, 0.0]), dtype=float)
    offset = np.array(ref.get('goal_offset', [0.4, 0.3, -0.1]), dtype=float)
    q_goal = qmul(qexp(r), quat[0])
    if scenario == 'disturbance':  # the goal as it is after the step
        offset = offset + np.array(ref.get('disturbance_offset', [-0.2, 0.2, 0.05]), dtype=float)
        q_goal = qmul(qexp(np.array(ref.get('disturbance_orientation_offset', [0.0, 0.0, 0.0]), dtype=float)), q_goal)
    if scenario in ('circle', 'identify'):  # the orientation is held at R_0; the position goal moves or is chi(0)
        q_goal = quat[0]
        offset = np.full(3, np.nan) if scenario == 'circle' else np.zeros(3)
    # Error rotation q * q_goal^-1 (world frame), its vector the per-axis error.
    conj = q_goal * np.array([-1.0, -1.0, -1.0, 1.0])
    e_o = qlog(qmul(quat[-1], conj))
    return {'run': str(run), 'final_position_error_m': (pos[-1] - (pos[0] + offset)).tolist(),
            'final_angle_deg': float(np.degrees(np.linalg.norm(e_o))),
            'final_orientation_error_deg': np.degrees(e_o).tolist()}


if __name__ == '__main__':
    for arg in sys.argv[1:]:
        print(check(Path(arg)))
