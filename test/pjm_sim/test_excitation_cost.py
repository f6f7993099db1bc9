"""The excitation's cost (issue 22): the deviation of the end effector from the run's unexcited twin,
on synthetic series and end to end (the twin recorded by the core engine, the metric from the bag)."""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pytest

from pjm_control import interface as itf
from pjm_control.param_file import read_ros_yaml
from pjm_sim.analysis import analyse
from pjm_sim.engines import RunError, metadata_for, run
from pjm_sim.engines.core import run_core
from pjm_sim.excitation_cost import COST_KEY, deviation_from_twin
from pjm_sim.recording import read_bag
from pjm_sim.run_config import RunConfig


def test_rms_and_peak_of_a_sine_over_whole_periods_of_the_exciting_window():
    t = np.arange(0, 3001) * 0.01  # 30 s
    twin = np.tile([0.5, -0.2, 0.3], (t.size, 1)) + 1e-3 * t[:, None]  # the twin moves too: only chi - twin counts
    active = (t >= 5.0) & (t < 25.0)  # 20 s: 50 periods of 2.5 Hz, 60 of 3 Hz (peaks on samples)
    chi = twin.copy()
    chi[:, 0] += np.where(active, 2e-3 * np.sin(2 * math.pi * 2.5 * t), 0.0)
    chi[:, 1] += np.where(active, -1e-3 * np.cos(2 * math.pi * 3.0 * t), 0.0)
    chi[:, 2] += 7e-3 * (t > 28.0)  # after the window: not counted
    cost = deviation_from_twin(t, chi, twin, active)
    assert cost['window_s'] == [5.0, pytest.approx(24.99)] and cost['steps'] == 2000
    assert cost['rms_m']['x'] == pytest.approx(2e-3 / math.sqrt(2), rel=1e-9)
    assert cost['rms_m']['y'] == pytest.approx(1e-3 / math.sqrt(2), rel=1e-9)
    assert cost['rms_m']['z'] == 0.0 and cost['peak_m']['z'] == 0.0
    assert cost['peak_m']['x'] == pytest.approx(2e-3, rel=1e-9) and cost['peak_m']['y'] == pytest.approx(1e-3)


def test_no_exciting_step_gives_no_cost():
    t = np.arange(10) * 0.01
    assert deviation_from_twin(t, np.zeros((10, 3)), np.ones((10, 3)), np.zeros(10, bool)) == {}


def test_the_twin_of_an_unexcited_run_is_the_run_and_an_excited_run_deviates_from_it(tmp_path):
    recorder = {'unexcited_twin': True}
    noisy = {'ee_position_noise_std': 1e-4, 'joint_position_noise_std': 1e-4, 'measurement_delay_steps': 1}
    plain = RunConfig.from_sections({'pjm_reference': {'duration': 0.5}, 'pjm_recorder': recorder,
                                     'pjm_sim': noisy}, scenario='regulation')
    run_core(plain, tmp_path / 'plain', metadata=metadata_for(plain, engine='core', init='paper'))
    contents = read_bag(tmp_path / 'plain')
    twin, truth = contents[itf.UNEXCITED_EE_POSE], contents[itf.TRUE_EE_POSE]
    assert np.array_equal(twin.stamps_ns, truth.stamps_ns) and len(twin) == plain.step_count() + 1
    # The same run, bit for bit: the twin's plant draws the same noise.
    np.testing.assert_array_equal(twin['xyz'], truth['xyz'])
    assert np.any(twin['xyz'][1:] != contents[itf.EE_POSE]['xyz'][1:])  # and it is the truth, not the measurement
    assert analyse(tmp_path / 'plain')[1][COST_KEY] is None  # no excitation acted
    excited = RunConfig.from_sections({'pjm_reference': {'duration': 1.0}, 'pjm_recorder': recorder},
                                      scenario='identify')
    run_core(excited, tmp_path / 'excited', metadata=metadata_for(excited, engine='core', init='paper'))
    cost = analyse(tmp_path / 'excited')[1][COST_KEY]
    assert cost['against'] == itf.UNEXCITED_EE_POSE and cost['pose'] == itf.EE_POSE  # ideal plant: no truth topic
    assert cost['window_s'] == [0.01, 1.0] and cost['steps'] == 100
    assert all(0.0 < cost['rms_m'][a] <= cost['peak_m'][a] < 0.02 for a in 'xyz')


def test_without_the_twin_no_topic_and_no_cost(tmp_path):
    config = RunConfig.from_sections({'pjm_reference': {'duration': 0.2}}, scenario='identify')
    assert itf.UNEXCITED_EE_POSE not in config.recorded_topics()
    run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'))
    assert itf.UNEXCITED_EE_POSE not in read_bag(tmp_path / 'bag')
    assert analyse(tmp_path / 'bag')[1][COST_KEY] is None


def test_a_stop_during_the_twin_ends_the_run_as_interrupted(tmp_path):
    config = RunConfig.from_sections({'pjm_reference': {'duration': 1.0}, 'pjm_recorder': {'unexcited_twin': True}},
                                     scenario='identify')
    stop = threading.Event()
    stop.set()
    result = run_core(config, tmp_path / 'bag', stop=stop)
    assert result.interrupted and result.steps == 0


def test_the_ros_engine_refuses_the_twin_in_one_line(tmp_path):
    config = RunConfig.from_sections({'pjm_recorder': {'unexcited_twin': True}}, scenario='identify')
    with pytest.raises(RunError, match='unexcited_twin') as info:
        run('ros', config, tmp_path / 'bag')
    assert '\n' not in str(info.value) and not (tmp_path / 'bag').exists()


def test_the_shipped_budget_file_is_the_realistic_plant_with_its_own_ramps_as_the_budget():
    config = Path(__file__).resolve().parents[2] / 'config'
    budget = read_ros_yaml(config / 'plant_realistic_budget.yaml')
    assert budget['pjm_sim'] == read_ros_yaml(config / 'plant_realistic.yaml')['pjm_sim']
    run_config = RunConfig.load(config / 'plant_realistic_budget.yaml', scenario='identify')
    assert run_config.controller.joint_acceleration_limits == run_config.sim.joint_acceleration_limits
    assert run_config.controller.excitation_budget() is not None and run_config.recorder.unexcited_twin
    assert itf.UNEXCITED_EE_POSE in run_config.recorded_topics()
