"""Task pose on the core engine (issue 24): the goal pose is reached on the youBot, the iiwa and the Panda,
confirmed from the bag by test/pose_check.py (numpy quaternions, none of the package's maths), and the
6-row eq. (4) holds exactly on every recorded step."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pose_check import check, qlog, qmul

from cli_run import no_figures
from pjm_control import interface as itf
from pjm_sim import report as report_module
from pjm_sim.analysis import analyse
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.engines.pose_task import GOAL_FRAME
from pjm_sim.recording import BagContents, read_bag
from pjm_sim.report import write_report
from pjm_sim.run_config import RunConfig

ROBOTS = Path(__file__).resolve().parents[2] / 'config' / 'robots'
CONFIGS = {'youbot': 'youbot_pose.yaml', 'iiwa': 'kuka_iiwa_pose.yaml', 'panda': 'franka_panda_pose.yaml'}


def run_pose(out: Path, robot: str, scenario: str = 'regulation') -> tuple[Path, RunConfig]:
    config = RunConfig.load(ROBOTS / CONFIGS[robot], scenario=scenario)
    out.mkdir(parents=True)
    (out / 'params.yaml').write_text(config.dump())
    run_core(config, out / 'bag', metadata=metadata_for(config, engine='core', init=config.controller.init_method))
    return out, config


@pytest.fixture(scope='module')
def youbot_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, RunConfig]:
    return run_pose(tmp_path_factory.mktemp('pose') / 'youbot', 'youbot')


@pytest.fixture(scope='module')
def youbot_bag(youbot_run: tuple[Path, RunConfig]) -> BagContents:
    """The youBot run's bag, read once for the tests that only read it."""
    return read_bag(youbot_run[0] / 'bag')


@pytest.fixture(scope='module')
def youbot_report(youbot_run: tuple[Path, RunConfig]) -> dict[str, Any]:
    """The youBot run's report at the default tolerances, analysed once."""
    return analyse(youbot_run[0] / 'bag')[1]


@pytest.mark.parametrize('robot', ['iiwa', 'panda'])
def test_goal_pose_is_reached_on_the_arms(tmp_path: Path, robot: str) -> None:
    run, _ = run_pose(tmp_path / robot, robot)
    _assert_goal_reached(run, analyse(run / 'bag')[1])


def test_goal_pose_is_reached_on_the_youbot(youbot_run: tuple[Path, RunConfig], youbot_report: dict[str, Any]) -> None:
    _assert_goal_reached(youbot_run[0], youbot_report)


def _assert_goal_reached(run: Path, report: dict[str, Any]) -> None:
    """The bag of ``run``, checked independently, and its ``report`` agree that the goal pose is reached."""
    independent = check(run)
    assert all(abs(v) <= 1e-3 for v in independent['final_position_error_m'])  # type: ignore[attr-defined]
    assert independent['final_angle_deg'] <= 0.5  # type: ignore[operator]
    for i, axis in enumerate('xyz'):
        ours = report['final_abs_orientation_error_rad'][axis]
        theirs = abs(math.radians(independent['final_orientation_error_deg'][i]))  # type: ignore[index]
        assert ours == pytest.approx(theirs, abs=1e-9)
        assert report['orientation_settling_time_s'][axis] is not None
        assert report['settling_time_s'][axis] is not None
    assert set(report['pose_estimation_error_final']) == {'all', 'position', 'orientation'}


def test_six_row_eq4_is_exact_on_every_recorded_step(youbot_run: tuple[Path, RunConfig],
                                                     youbot_bag: BagContents) -> None:
    config, bag = youbot_run[1], youbot_bag
    c = config.controller
    J = bag[itf.JACOBIAN]['data']
    q = bag[itf.JOINT_STATES]['position']
    pos, quat = bag[itf.EE_POSE]['xyz'], bag[itf.EE_POSE]['xyzw']
    assert J.shape[1:] == (6, len(c.joint_names)) and len(J) == len(q) == len(pos)
    eta = np.array(c.eta + c.eta_orientation)
    ts = c.sample_time
    worst = 0.0
    for k in range(1, len(J)):
        omega = (q[k] - q[k - 1]) / ts
        turn = qlog(qmul(quat[k], quat[k - 1] * np.array([-1.0, -1.0, -1.0, 1.0])))
        nu = np.concatenate([pos[k] - pos[k - 1], turn]) / ts
        expected = J[k - 1] + np.outer(eta * (nu - J[k - 1] @ omega), omega) / (c.mu + omega @ omega)
        worst = max(worst, float(np.max(np.abs(J[k] - expected))))
    assert worst < 1e-9
    assert np.any(J[-1][3:] != J[0][3:])  # the orientation rows did learn


def test_true_jacobian_carries_six_rows(youbot_bag: BagContents) -> None:
    bag = youbot_bag
    J_true = bag[itf.TRUE_JACOBIAN]['data']
    assert J_true.shape[1:] == (6, 8)
    assert np.allclose(J_true[0][3:, 2], (0.0, 0.0, 1.0))  # base yaw turns the gripper about the vertical
    for name in (itf.REFERENCE_POSE, itf.ORIENTATION_ERROR, itf.ORIENTATION_GAINS, itf.ORIENTATION_FREN_INPUT):
        assert len(bag[name]) == len(J_true)


def test_the_position_task_records_no_pose_topic() -> None:
    names = RunConfig().recorded_topics()
    assert not {t.name for t in itf.POSE_TOPICS} & set(names)


def test_report_shows_the_orientation_and_draws_its_figures(youbot_run: tuple[Path, RunConfig], tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(report_module, 'write_figures', no_figures)  # the position task's: not looked at here
    report = write_report(youbot_run[0] / 'bag', tmp_path)
    text = (tmp_path / 'report.md').read_text()
    assert '## Orientation (task pose)' in text and 'rank 6 of 6' in text
    for stem in ('orientation_errors', 'pose_estimation'):
        assert (tmp_path / 'figures' / f"{stem}_regulation_{report['init']}.png").stat().st_size > 0


def test_goal_frame_rides_on_tf(youbot_run: tuple[Path, RunConfig]) -> None:
    from rosbags.highlevel import AnyReader

    with AnyReader([youbot_run[0] / 'bag']) as reader:
        conns = [c for c in reader.connections if c.topic == itf.TF]
        first = [(c, raw) for c, t, raw in reader.messages(connections=conns) if t == 0]
        frames = [[t.child_frame_id for t in reader.deserialize(raw, c.msgtype).transforms] for c, raw in first]
    assert len(frames) == 2 and frames[1] == [GOAL_FRAME] and GOAL_FRAME not in frames[0]  # its own message


@pytest.mark.usefixtures('no_figure_files')
def test_the_orientation_tolerance_is_a_report_option(youbot_run: tuple[Path, RunConfig], tmp_path: Path,
                                                      youbot_report: dict[str, Any],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from pjm_sim.cli import main

    assert main(['report', str(youbot_run[0]), '--out', str(tmp_path / 'wide'), '--orientation-tolerance', '0.05']) == 0
    wide = json.loads((tmp_path / 'wide' / 'report.json').read_text())
    narrow = youbot_report
    assert wide['orientation_tolerance_rad'] == 0.05 and narrow['orientation_tolerance_rad'] == math.radians(1.0)
    for axis in 'xyz':  # a wider band is entered no later
        assert wide['orientation_settling_time_s'][axis] <= narrow['orientation_settling_time_s'][axis]
    assert any(wide['orientation_settling_time_s'][a] < narrow['orientation_settling_time_s'][a] for a in 'xyz')
    assert main(['report', str(youbot_run[0]), '--out', str(tmp_path / 'bad'), '--orientation-tolerance', '0']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith('pjm: error: --orientation-tolerance 0.0:') and not (tmp_path / 'bad').exists()


def test_a_position_run_refuses_the_pose_topics_in_one_line() -> None:
    from pjm_sim.engines import RunError
    from pjm_sim.engines.common import check_topics

    config = RunConfig.from_sections({'pjm_recorder': {'topics': [t.name for t in itf.TOPICS]
                                                       + [itf.ORIENTATION_ERROR]}})
    with pytest.raises(RunError, match='carry task pose only') as info:
        check_topics(config)
    assert '\n' not in str(info.value) and itf.ORIENTATION_ERROR in str(info.value)
    pose = RunConfig.load(ROBOTS / CONFIGS['youbot'])
    check_topics(RunConfig(pose.sim, pose.controller, pose.scenario, config.recorder))
