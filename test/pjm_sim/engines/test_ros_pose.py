"""Task pose on the node graph (doc/pose.md): the ros engine's bag equals the core engine's, every message's
bytes, the pose topics, the 6 x n Jacobians and the goal frame on /tf included."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from pjm_control import interface as itf
from pjm_sim.engines.core import run_core
from pjm_sim.engines.ros import expected_counts, run_ros
from pjm_sim.recording import read_bag
from pjm_sim.run_config import RunConfig

ROBOTS = Path(__file__).resolve().parents[3] / 'config' / 'robots'


def _raw_messages(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(bytes(raw))
    return out


def _config(robot: str, scenario: str, **scenario_params: object) -> RunConfig:
    config = RunConfig.load(ROBOTS / f'{robot}_pose.yaml', scenario=scenario)
    return RunConfig(config.sim, config.controller, config.scenario.replace(**scenario_params), config.recorder)


@pytest.mark.parametrize(('robot', 'scenario', 'params'), [
    ('youbot', 'regulation', {'duration': 0.6}),
    ('franka_panda', 'disturbance', {'duration': 0.6, 'disturbance_time': 0.3,
                                     'disturbance_orientation_offset': (0.0, 0.1, -0.1)}),
])
def test_both_engines_record_the_same_bytes_under_task_pose(tmp_path: Path, robot: str, scenario: str,
                                                            params: dict[str, object]) -> None:
    config = _config(robot, scenario, **params)
    assert config.controller.task == 'pose' and config.sim.task == 'pose'
    result = run_ros(config, tmp_path / 'ros', timeout_s=120.0)
    assert not result.timed_out and result.steps == config.step_count()
    run_core(config, tmp_path / 'core')
    ros, core = _raw_messages(tmp_path / 'ros'), _raw_messages(tmp_path / 'core')
    pose_topics = {t.name for t in itf.POSE_TOPICS}
    assert set(ros) == set(core) == {t.name for t in (*itf.TOPICS, *itf.VIEW_TOPICS)} | pose_topics
    assert {t: len(v) for t, v in ros.items()} == expected_counts(config, ros)
    for topic in core:
        assert ros[topic] == core[topic], topic
    contents = read_bag(tmp_path / 'ros')
    n = len(config.controller.joint_names)
    assert contents[itf.JACOBIAN]['data'].shape[1:] == contents[itf.TRUE_JACOBIAN]['data'].shape[1:] == (6, n)
    goal = contents[itf.REFERENCE_POSE]['xyzw']
    assert np.all(np.abs(contents[itf.ORIENTATION_ERROR]['xyz'][0]) > 0.0)  # the goal turned from R_0
    if scenario == 'disturbance':  # the goal turns again at the disturbance
        t = contents[itf.REFERENCE_POSE].stamps_ns / 1e9
        assert not np.array_equal(goal[t < 0.3][-1], goal[t >= 0.3][0])
