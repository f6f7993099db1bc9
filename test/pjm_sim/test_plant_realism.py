"""Tests of the plant's realism knobs (issue 22): measurement noise, the delay line, the drive's
acceleration ramp, and what the core engine records and the analysis uses with them on.

The statistical bounds are 5 standard errors of the estimate for the stated n (a false failure has a
chance below 1e-6 per bound).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pjm_control import interface as itf
from pjm_control.errors import ParameterError
from pjm_sim.analysis import analyse
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.plant import InvalidConfigError, Simulator
from pjm_sim.recording import read_bag
from pjm_sim.run_config import RunConfig, SimParams

N_C = 8
TS = 0.01


def _commands(n: int, seed: int = 3) -> np.ndarray:
    """A rough, sign-changing command sequence (small enough to stay clear of the position limits)."""
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (n, N_C))


def _run(params: SimParams, n: int) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """(measured ee, true ee, true dq) of states 0..n under :func:`_commands`."""
    seen, true, dq = [], [], []
    with Simulator(params) as sim:
        state = sim.reset()
        seen.append(state.ee_position), true.append(sim.true_state.ee_position), dq.append(sim.true_state.dq)
        for omega in _commands(n):
            state = sim.step(omega)
            seen.append(state.ee_position), true.append(sim.true_state.ee_position), dq.append(sim.true_state.dq)
    return seen, true, dq


def test_everything_off_returns_the_true_state_itself():
    with Simulator(SimParams()) as sim:
        assert not sim.params.measures
        assert sim.reset() is sim.true_state
        assert sim.step(np.full(N_C, 0.1)) is sim.true_state


def test_ee_noise_has_the_given_std_and_zero_mean_per_axis():
    n = 2000  # states 1..n; sample std within 5 / sqrt(2 n) = 7.9 %, mean within 5 sigma / sqrt(n) = 0.11 mm
    sigma = 0.001
    with Simulator(SimParams(ee_position_noise_std=sigma, noise_seed=7)) as sim:
        sim.reset()
        diff = np.array([sim.step(np.zeros(N_C)).ee_position - sim.true_state.ee_position for _ in range(n)])
    assert np.all(np.abs(diff.std(axis=0) / sigma - 1.0) < 5.0 / math.sqrt(2 * n))
    assert np.all(np.abs(diff.mean(axis=0)) < 5.0 * sigma / math.sqrt(n))
    # Independent across axes and samples: the lag-1 correlation is within 5 / sqrt(n).
    for axis in range(3):
        assert abs(np.corrcoef(diff[:-1, axis], diff[1:, axis])[0, 1]) < 5.0 / math.sqrt(n)


def test_joint_noise_has_the_given_stds():
    n = 1000
    with Simulator(SimParams(joint_position_noise_std=1e-3, joint_velocity_noise_std=2e-3)) as sim:
        sim.reset()
        dq_err, q_err = [], []
        for _ in range(n):
            state = sim.step(np.zeros(N_C))
            q_err.append(state.q - sim.true_state.q)
            dq_err.append(state.dq - sim.true_state.dq)
    bound = 5.0 / math.sqrt(2 * n)
    assert np.all(np.abs(np.std(q_err, axis=0) / 1e-3 - 1.0) < bound)
    assert np.all(np.abs(np.std(dq_err, axis=0) / 2e-3 - 1.0) < bound)


def test_delay_line_gives_the_true_state_two_samples_late():
    n = 60
    seen, true, _ = _run(SimParams(measurement_delay_steps=2), n)
    for k in range(n + 1):
        assert np.array_equal(seen[k], true[max(k - 2, 0)]), k
    assert not np.array_equal(true[10], true[8])  # the robot moves: the check can fail


def test_the_same_seed_gives_the_same_noise_and_another_seed_other_noise():
    params = SimParams(ee_position_noise_std=1e-3, joint_position_noise_std=1e-4, noise_seed=11)
    a, _, _ = _run(params, 30)
    b, _, _ = _run(params, 30)
    c, _, _ = _run(params.replace(noise_seed=12), 30)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not any(np.array_equal(x, z) for x, z in zip(a, c))
    with Simulator(params) as sim:  # a reset restarts the stream
        first = sim.reset().ee_position
        sim.step(np.zeros(N_C))
        assert np.array_equal(sim.reset().ee_position, first)


def test_no_joint_velocity_changes_faster_than_its_acceleration_limit():
    limits = (1.0, 1.0, 1.5, 3.0, 3.0, 3.0, 3.0, 3.0)
    n = 200
    _, _, dq = _run(SimParams(joint_acceleration_limits=limits), n)
    rate = np.abs(np.diff(np.array(dq), axis=0)) / TS  # (n, 8) [unit/s^2]
    # The drive reaches the ramped target within the sample (velocity motors), so the measured
    # velocity follows the ramp to within the physics' residual.
    assert np.all(rate <= np.array(limits) * (1.0 + 1e-3) + 1e-6)
    assert np.all(rate.max(axis=0) >= 0.99 * np.array(limits))  # the ramp did bind on every joint
    _, _, free = _run(SimParams(), n)
    assert np.all((np.abs(np.diff(np.array(free), axis=0)) / TS).max(axis=0) > 10.0)  # unramped: faster


def test_acceleration_limits_are_checked():
    with pytest.raises(ParameterError, match=r'joint_acceleration_limits\[1\]'):
        SimParams(joint_acceleration_limits=(1.0, -1.0))
    with pytest.raises(ParameterError, match='one per commanded joint'):
        SimParams(command_joints=('base_x', 'base_y'), joint_acceleration_limits=(1.0,))
    with pytest.raises(InvalidConfigError, match='joint_acceleration_limits: 2 values for the 8 commanded'):
        Simulator(SimParams(joint_acceleration_limits=(1.0, 1.0)))


def test_the_core_engine_records_the_truth_and_the_analysis_uses_it(tmp_path):
    sections = {'pjm_sim': {'ee_position_noise_std': 0.001, 'noise_seed': 5},
                'pjm_reference': {'duration': 5.0}}
    config = RunConfig.from_sections(sections, scenario='identify')
    bag = tmp_path / 'bag'
    run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'))
    contents = read_bag(bag)
    seen, truth = contents[itf.EE_POSE], contents[itf.TRUE_EE_POSE]
    assert np.array_equal(seen.stamps_ns, truth.stamps_ns) and len(seen) == config.step_count() + 1
    diff = seen['xyz'] - truth['xyz']
    n = len(seen)  # 501: std within 5 / sqrt(2 n) = 16 %, mean within 0.22 mm
    assert np.all(np.abs(diff.std(axis=0) / 0.001 - 1.0) < 5.0 / math.sqrt(2 * n))
    assert np.all(np.abs(diff.mean(axis=0)) < 5.0 * 0.001 / math.sqrt(n))
    _, report = analyse(bag)
    assert report['task_error_source'] == itf.TRUE_EE_POSE
    assert any(itf.TRUE_EE_POSE in note for note in report['notes'])
    # A plant without the knobs records no truth topic and reports against /pjm/error.
    plain = RunConfig.from_sections({'pjm_reference': {'duration': 0.1}}, scenario='identify')
    run_core(plain, tmp_path / 'plain', metadata=metadata_for(plain, engine='core', init='paper'))
    assert itf.TRUE_EE_POSE not in read_bag(tmp_path / 'plain')
    assert analyse(tmp_path / 'plain')[1]['task_error_source'] == itf.ERROR


def test_a_recorder_topics_list_may_name_the_truth_topic_and_a_measuring_plant_adds_it():
    from pjm_sim.run_config import RecorderParams

    assert RecorderParams(topics=('/pjm/true_ee_pose',)).topic_names() == (itf.TRUE_EE_POSE,)
    assert itf.TRUE_EE_POSE not in RunConfig().recorded_topics()
    noisy = RunConfig.from_sections({'pjm_sim': {'measurement_delay_steps': 1}})
    assert noisy.recorded_topics()[-1] == itf.TRUE_EE_POSE
    listed = RunConfig.from_sections({'pjm_sim': {'measurement_delay_steps': 1},
                                      'pjm_recorder': {'topics': ['/ee_pose']}})
    assert listed.recorded_topics() == (itf.EE_POSE,)  # an explicit list is kept as given
