"""A picture of the robot from a bag: PyBullet's offscreen TinyRenderer, no display needed.

:func:`render_run` loads the recorded /robot_description into a fresh DIRECT PyBullet client, places
it by the recorded /joint_states (the base by ``odom -> root`` composed from the description's base
chain, :class:`pjm_sim.visualization.RobotModel`) and draws it at the first and the last state, each
with that state's goal chi_d (red sphere), side by side in one PNG. Everything comes from the bag,
so ``pjm report`` draws it for any run, whichever engine recorded it.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
from numpy.typing import NDArray

from pjm_sim.plant import pb
from pjm_sim.visualization import RobotModel, compose

__all__ = ['IMAGE_SIZE', 'RenderError', 'render_run', 'render_state']

IMAGE_SIZE = (480, 360)
"""Width and height of each of the two panels [px]."""
_GOAL_RGBA = (0.9, 0.1, 0.1, 1.0)
_GOAL_RADIUS = 0.03  # m
_BACKGROUND = 255


class RenderError(RuntimeError):
    """The description cannot be drawn (PyBullet refuses it)."""


MISSING_MESH_RADIUS = 0.03
"""Radius (m) of the sphere drawn for a mesh that is not on this machine."""


def _drawable(description: str) -> str:
    """The description as PyBullet's loader reads it: ``file://`` mesh URIs as plain paths, and a
    small sphere for a mesh whose file is not here (a bag recorded on another machine)."""
    root = ET.fromstring(description)
    for geometry in root.iter('geometry'):
        for mesh in geometry.findall('mesh'):
            name = mesh.get('filename', '')
            path = Path(unquote(urlparse(name).path)) if name.startswith('file://') else None
            if path is not None and path.is_file():
                mesh.set('filename', str(path))
            elif path is not None or name.startswith('package://'):
                geometry.remove(mesh)
                ET.SubElement(geometry, 'sphere', radius=str(MISSING_MESH_RADIUS))
    return ET.tostring(root, encoding='unicode')


def _camera(points: NDArray[np.float64]) -> list[float]:
    """A view matrix that frames ``points`` (N, 3), from the front left and above."""
    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    spread = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return list(pb.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=centre.tolist(),
                                                     distance=max(1.0, 1.3 * spread), yaw=40.0, pitch=-30.0,
                                                     roll=0.0, upAxisIndex=2))


def render_state(client: int, model: RobotModel, body: int, positions: dict[str, float],
                 goal: Sequence[float], view: Sequence[float]) -> NDArray[np.uint8]:
    """One panel (H, W, 3): the robot ``body`` at ``positions``, a goal sphere at ``goal``, seen by ``view``."""
    pose = model.link_poses(positions)
    inertial = pb.getDynamicsInfo(body, -1, physicsClientId=client)
    com = compose(pose[model.root], (tuple(inertial[3]), tuple(inertial[4])))
    pb.resetBasePositionAndOrientation(body, com[0], com[1], physicsClientId=client)
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        name = pb.getJointInfo(body, j, physicsClientId=client)[1].decode()
        if name in positions:
            pb.resetJointState(body, j, positions[name], 0.0, physicsClientId=client)
    marker = None
    if np.all(np.isfinite(goal)):  # a bag without /pjm/reference has no goal to draw
        sphere = pb.createVisualShape(pb.GEOM_SPHERE, radius=_GOAL_RADIUS, rgbaColor=_GOAL_RGBA,
                                      physicsClientId=client)
        marker = pb.createMultiBody(baseMass=0.0, baseVisualShapeIndex=sphere, basePosition=list(goal),
                                    physicsClientId=client)
    width, height = IMAGE_SIZE
    projection = pb.computeProjectionMatrixFOV(fov=50.0, aspect=width / height, nearVal=0.05, farVal=20.0)
    image = pb.getCameraImage(width, height, viewMatrix=view, projectionMatrix=projection,
                              renderer=pb.ER_TINY_RENDERER, physicsClientId=client)
    if marker is not None:
        pb.removeBody(marker, physicsClientId=client)
    rgba = np.reshape(np.asarray(image[2], dtype=np.uint8), (height, width, 4))
    return rgba[:, :, :3].copy()


def _floor(client: int) -> None:
    """pybullet_data's checkered plane at z = 0 (the floor the youBot's wheels stand on)."""
    import pybullet_data

    pb.loadURDF(str(Path(pybullet_data.getDataPath()) / 'plane.urdf'), useFixedBase=True, physicsClientId=client)


def render_run(description: str, *, frame_id: str, joint_names: Sequence[str], q_start: Sequence[float],
               q_end: Sequence[float], goal_start: Sequence[float], goal_end: Sequence[float],
               out: Path) -> Path:
    """Draw the robot at the start and at the end of a run, side by side, into the PNG ``out``.

    Raises:
        RenderError: PyBullet cannot load the description.
    """
    import matplotlib.image

    model = RobotModel.from_description(description, frame_id=frame_id)
    client = pb.connect(pb.DIRECT)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            urdf = Path(tmp) / 'robot_description.urdf'
            urdf.write_text(_drawable(description), encoding='utf-8')
            try:
                body = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=client)
            except pb.error as exc:
                raise RenderError(f'PyBullet cannot load /robot_description: {exc}') from None
            _floor(client)
        states = [(dict(zip(joint_names, map(float, q))), goal) for q, goal in ((q_start, goal_start),
                                                                                  (q_end, goal_end))]
        points = np.array([p[0] for positions, goal in states for p in model.link_poses(positions).values()]
                          + [list(goal) for _, goal in states if np.all(np.isfinite(goal))])
        view = _camera(points)
        panels = [render_state(client, model, body, positions, goal, view) for positions, goal in states]
    finally:
        pb.disconnect(physicsClientId=client)
    gap = np.full((IMAGE_SIZE[1], 8, 3), _BACKGROUND, dtype=np.uint8)
    out.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(out, np.concatenate([panels[0], gap, panels[1]], axis=1))
    return out
