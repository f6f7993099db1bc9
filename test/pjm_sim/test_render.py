"""The report's rendered picture: drawn from the bag alone, not blank."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pybullet_data

from pjm_sim.engines import apply_init, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.render import MISSING_MESH_RADIUS, _drawable, render_run
from pjm_sim.report import picture_name, write_report
from pjm_sim.run_config import RunConfig
from pjm_sim.visualization import RobotModel


def test_report_links_a_rendered_picture_of_start_and_end(tmp_path: Path) -> None:
    config = apply_init(RunConfig.from_sections({'pjm_reference': {'duration': 1.0}}, scenario='regulation'),
                        'paper')
    run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'))
    report = write_report(tmp_path / 'bag', tmp_path / 'out')
    name = picture_name(report)
    image = matplotlib.image.imread(tmp_path / 'out' / name)
    assert image.shape[0] == 360 and image.shape[1] == 2 * 480 + 8
    left, right = image[:, :480, :3], image[:, -480:, :3]
    assert left.std() > 0.05 and right.std() > 0.05  # not blank
    assert not np.array_equal(left, right)  # the robot moved in 1 s
    assert f']({name})' in (tmp_path / 'out' / 'report.md').read_text()


def test_a_bag_without_description_says_why_there_is_no_picture(tmp_path: Path) -> None:
    config = RunConfig.from_sections({'pjm_reference': {'duration': 0.5}, 'pjm_recorder': {'topics': [
        '/joint_states', '/ee_pose', '/velocity_controller/commands', '/pjm/jacobian', '/pjm/error',
        '/pjm/gains', '/pjm/fren_input', '/pjm/reference', '/pjm/reference_velocity']}}, scenario='regulation')
    run_core(config, tmp_path / 'bag')
    write_report(tmp_path / 'bag', tmp_path / 'out')
    assert 'not drawn (the bag has no /robot_description)' in (tmp_path / 'out' / 'report.md').read_text()
    assert not list((tmp_path / 'out').glob('robot_*.png'))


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
