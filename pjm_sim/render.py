"""A picture of the robot from a bag: PyBullet's offscreen TinyRenderer, no display needed.

:func:`render_run` loads the recorded /robot_description into a fresh DIRECT PyBullet client, places
it by the recorded /joint_states (the base by ``odom -> root`` composed from the description's base
chain, :class:`pjm_sim.visualization.RobotModel`) and draws it at the first and the last state, each
with that state's goal chi_d (red sphere), side by side in one PNG. Over the two pictures matplotlib
draws, projected through the same camera, the end-effector path with its start and end and the
goal as an outlined ring on top (a goal reached sits inside the flange, where the sphere alone is
hidden), and labels each panel with its sim time. Everything comes from the bag, so
``pjm report`` draws it for any run, whichever engine recorded it.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import unquote, urlparse

import numpy as np
from numpy.typing import NDArray

from pjm_sim.plant import pb
from pjm_sim.visualization import RobotModel, compose

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ['IMAGE_SIZE', 'RenderError', 'project', 'render_run', 'render_state']

IMAGE_SIZE = (480, 360)
"""Width and height of each of the two rendered panels [px]."""
_FIGURE_SIZE = (9.8, 4.1)  # in, at _DPI: the two panels, their titles and the legend
_DPI = 100
_FOV = 50.0  # deg
_GOAL_RGBA = (0.9, 0.1, 0.1, 1.0)
_GOAL_COLOUR = 'tab:red'
_GOAL_RADIUS = 0.03  # m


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


def _projection() -> list[float]:
    width, height = IMAGE_SIZE
    return list(pb.computeProjectionMatrixFOV(fov=_FOV, aspect=width / height, nearVal=0.05, farVal=20.0))


def project(points: NDArray[np.float64], view: Sequence[float], projection: Sequence[float]) -> NDArray[np.float64]:
    """Pixel coordinates (N, 2), x right and y down, of world ``points`` (N, 3) in a panel of
    :data:`IMAGE_SIZE` seen by the OpenGL (column-major) ``view`` and ``projection`` matrices;
    NaN for a point behind the camera."""
    width, height = IMAGE_SIZE
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    clip = (np.asarray(projection, dtype=np.float64).reshape(4, 4).T
            @ np.asarray(view, dtype=np.float64).reshape(4, 4).T
            @ np.vstack([pts.T, np.ones(len(pts))]))
    w = clip[3]
    with np.errstate(divide='ignore', invalid='ignore'):
        ndc = clip[:2] / np.where(w > 1e-9, w, np.nan)
    return np.stack([(ndc[0] + 1.0) * 0.5 * width, (1.0 - ndc[1]) * 0.5 * height], axis=1)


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
    image = pb.getCameraImage(width, height, viewMatrix=view, projectionMatrix=_projection(),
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
               out: Path, path: NDArray[np.float64] | None = None,
               times: tuple[float, float] | None = None) -> Path:
    """Draw the robot at the start and at the end of a run, side by side, into the PNG ``out``.

    Args:
        description: The URDF text of /robot_description.
        frame_id: The world frame the base chain hangs from (``odom``).
        joint_names: Names of the ``q_start`` / ``q_end`` entries.
        q_start: Joint positions of the first state.
        q_end: Joint positions of the last state.
        goal_start: chi_d at the first state (NaN: no goal drawn).
        goal_end: chi_d at the last state.
        out: The PNG to write.
        path: (K, 3) end-effector positions over the run, drawn on both panels, or None.
        times: Sim times of the first and the last state [s], for the panel titles, or None.

    Raises:
        RenderError: PyBullet cannot load the description.
    """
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
    overlay = _Overlay(view=view, path=None if path is None else np.asarray(path, dtype=np.float64),
                       goals=(goal_start, goal_end), times=times)
    out.parent.mkdir(parents=True, exist_ok=True)
    overlay.save(panels, out)
    return out


class _Overlay:
    """The two panels as one matplotlib figure: time titles, the projected path, start, end and goal."""

    def __init__(self, *, view: Sequence[float], path: NDArray[np.float64] | None,
                 goals: tuple[Sequence[float], Sequence[float]], times: tuple[float, float] | None) -> None:
        self.view, self.projection = view, _projection()
        self.path = path[np.all(np.isfinite(path), axis=1)] if path is not None else None
        self.goals, self.times = goals, times

    def _at(self, which: int) -> str:
        return '' if self.times is None else f' at {self.times[which]:.3g} s'

    def _title(self, which: int) -> str:
        name = ('start', 'end')[which]
        return name if self.times is None else f'{name}, t = {self.times[which]:.3g} s'

    def _draw(self, ax: Axes, panel: NDArray[np.uint8], which: int) -> None:
        ax.imshow(panel)
        ax.set_axis_off()
        ax.set_title(self._title(which), fontsize=10)
        if self.path is not None and len(self.path):
            xy = project(self.path, self.view, self.projection)
            if which == 0:  # the path still to come, and where it starts
                ax.plot(xy[:, 0], xy[:, 1], '--', color='tab:blue', linewidth=1.2, alpha=0.7,
                        label='end-effector path to come')
            else:
                ax.plot(xy[:, 0], xy[:, 1], color='tab:blue', linewidth=1.6, label='end-effector path')
            ax.plot(*xy[0], 'o', color='tab:green', markersize=7, markeredgecolor='k', zorder=7,
                    label=f'start{self._at(0)}')
            if which == 1:
                ax.plot(*xy[-1], 's', color='tab:blue', markersize=6, markeredgecolor='white', zorder=7,
                        label=f'end{self._at(1)}')
        goal = np.asarray(self.goals[which], dtype=np.float64)
        if np.all(np.isfinite(goal)):
            g = project(goal[None, :], self.view, self.projection)[0]
            ax.plot(*g, 'o', markersize=15, fillstyle='none', markeredgewidth=3.5, color='white', zorder=5)
            ax.plot(*g, 'o', markersize=15, fillstyle='none', markeredgewidth=2.0, color=_GOAL_COLOUR, zorder=6,
                    label=f'goal chi_d{self._at(which)}')
        ax.set_xlim(-0.5, IMAGE_SIZE[0] - 0.5)
        ax.set_ylim(IMAGE_SIZE[1] - 0.5, -0.5)
        ax.legend(loc='lower left', fontsize=7, framealpha=0.85)

    def save(self, panels: Sequence[NDArray[np.uint8]], out: Path) -> None:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        fig, axs = plt.subplots(1, 2, figsize=_FIGURE_SIZE, dpi=_DPI)
        try:
            for which, (ax, panel) in enumerate(zip(axs, panels)):
                self._draw(ax, panel, which)
            fig.tight_layout(pad=0.4)
            fig.savefig(out, dpi=_DPI)
        finally:
            plt.close(fig)
