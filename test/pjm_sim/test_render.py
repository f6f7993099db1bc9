"""The report's rendered picture: drawn from the bag alone, not blank."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pybullet_data
import pytest

from cli_run import no_figures
from pjm_sim import report as report_module
from pjm_sim.engines import apply_init, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.render import IMAGE_SIZE, MISSING_MESH_RADIUS, _camera, _drawable, _projection, project, render_run
from pjm_sim.report import picture_name, write_report
from pjm_sim.run_config import RunConfig
from pjm_sim.visualization import RobotModel


@pytest.fixture
def picture_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """write_report draws the picture but none of the figures (these tests look at the picture alone)."""
    monkeypatch.setattr(report_module, 'write_figures', no_figures)


@pytest.mark.usefixtures('picture_only')
def test_report_links_a_rendered_picture_of_start_and_end(tmp_path: Path) -> None:
    config = apply_init(RunConfig.from_sections({'pjm_reference': {'duration': 1.0}}, scenario='regulation'),
                        'paper')
    run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'))
    report = write_report(tmp_path / 'bag', tmp_path / 'out')
    name = picture_name(report)
    image = matplotlib.image.imread(tmp_path / 'out' / name)
    assert image.shape[1] >= 2 * IMAGE_SIZE[0] and image.shape[0] >= IMAGE_SIZE[1]
    half = image.shape[1] // 2
    left, right = image[:, :half, :3], image[:, half:, :3]
    assert left.std() > 0.05 and right.std() > 0.05  # not blank
    assert not np.array_equal(left, right)  # the robot moved in 1 s
    assert f']({name})' in (tmp_path / 'out' / 'report.md').read_text()


def test_the_picture_labels_its_times_and_draws_path_and_goal_on_top(tmp_path: Path, monkeypatch) -> None:
    """The overlay: panel titles with the sim time, the projected path, start/end, the goal ring above all."""
    import matplotlib.figure

    drawn: list[matplotlib.figure.Figure] = []
    monkeypatch.setattr(matplotlib.figure.Figure, 'savefig', lambda fig, *a, **k: drawn.append(fig))
    model = RobotModel.from_urdf(Path(pybullet_data.getDataPath()) / 'kuka_iiwa' / 'model.urdf')
    names = list(model.joint_names)
    path = np.array([[0.5, 0.0, 0.8], [0.55, 0.05, 0.9], [0.6, 0.1, 1.0]])
    render_run(model.description, frame_id='odom', joint_names=names, q_start=[0.0] * len(names),
               q_end=[0.3] * len(names), goal_start=[0.6, 0.1, 1.0], goal_end=[0.6, 0.1, 1.0],
               out=tmp_path / 'robot.png', path=path, times=(0.0, 30.0))
    start, end = drawn[0].axes
    assert start.get_title() == 'start, t = 0 s' and end.get_title() == 'end, t = 30 s'
    labels = {line.get_label(): line for line in end.get_lines()}
    assert {'end-effector path', 'start at 0 s', 'end at 30 s', 'goal chi_d at 30 s'} <= set(labels)
    assert 'end at 0 s' not in {line.get_label() for line in start.get_lines()}
    goal = labels['goal chi_d at 30 s']
    assert goal.get_fillstyle() == 'none' and goal.get_zorder() > labels['end-effector path'].get_zorder()
    assert len(labels['end-effector path'].get_xydata()) == len(path)


def test_projection_puts_the_camera_target_in_the_middle() -> None:
    points = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    view = _camera(points)
    centre = project(np.array([[0.5, 0.5, 0.5]]), view, _projection())[0]
    np.testing.assert_allclose(centre, [IMAGE_SIZE[0] / 2, IMAGE_SIZE[1] / 2], atol=1e-6)
    eye = np.linalg.inv(np.asarray(view).reshape(4, 4).T)[:3, 3]  # the camera position
    behind = eye + (eye - np.array([0.5, 0.5, 0.5]))
    assert np.all(np.isnan(project(behind[None, :], view, _projection())))


@pytest.mark.usefixtures('picture_only')
def test_a_bag_without_description_says_why_there_is_no_picture(tmp_path: Path) -> None:
    config = RunConfig.from_sections({'pjm_reference': {'duration': 0.5}, 'pjm_recorder': {'topics': [
        '/joint_states', '/ee_pose', '/velocity_controller/commands', '/pjm/jacobian', '/pjm/error',
        '/pjm/gains', '/pjm/fren_input', '/pjm/reference', '/pjm/reference_velocity']}}, scenario='regulation')
    run_core(config, tmp_path / 'bag')
    write_report(tmp_path / 'bag', tmp_path / 'out')
    assert 'not drawn (the bag has no /robot_description)' in (tmp_path / 'out' / 'report.md').read_text()
    assert not list((tmp_path / 'out').glob('robot_*.png'))


@pytest.mark.usefixtures('picture_only')
def test_a_robot_with_pybullet_style_package_meshes_is_drawn(tmp_path: Path) -> None:
    """pybullet_data's Panda writes package://meshes/... relative to its URDF: resolved, drawn."""
    config = RunConfig.load(Path(__file__).parents[2] / 'config' / 'robots' / 'franka_panda.yaml',
                            scenario='regulation')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=0.3), config.recorder)
    run_core(config, tmp_path / 'bag')
    report = write_report(tmp_path / 'bag', tmp_path / 'out')
    image = matplotlib.image.imread(tmp_path / 'out' / picture_name(report))
    assert image[:, :480, :3].std() > 0.05


def test_a_mesh_missing_on_this_machine_is_drawn_as_a_sphere(tmp_path: Path) -> None:
    model = RobotModel.from_urdf(Path(pybullet_data.getDataPath()) / 'kuka_iiwa' / 'model.urdf')
    gone = model.description.replace('file://' + pybullet_data.getDataPath(), 'file:///nonexistent/pybullet_data')
    assert 'file:///nonexistent/' in gone
    drawable = _drawable(gone)
    assert '/nonexistent/' not in drawable and f'radius="{MISSING_MESH_RADIUS}"' in drawable
    names = list(model.joint_names)
    out = render_run(gone, frame_id='odom', joint_names=names, q_start=[0.0] * len(names),
                     q_end=[0.5] * len(names), goal_start=[0.5, 0.0, 1.0], goal_end=[0.5, 0.0, 1.0],
                     out=tmp_path / 'robot.png')
    assert matplotlib.image.imread(out)[:, :, :3].std() > 0.05
