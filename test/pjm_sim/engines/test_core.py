"""The ROS-free engine: the paper's three scenarios converge, baselines compare, Ctrl-C is safe."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from pjm_sim.analysis import analyse
from pjm_sim.engines import RunError, apply_init, metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.run_config import RunConfig


def run(tmp_path, scenario, init='paper', **changes):
    config = apply_init(RunConfig.from_sections({}, scenario=scenario), init)
    if changes:
        config = RunConfig(config.sim, config.controller, config.scenario.replace(**changes), config.recorder)
    bag = tmp_path / f'{scenario}-{init}'
    result = run_core(config, bag, metadata=metadata_for(config, engine='core', init=init))
    return result, *analyse(bag)


@pytest.mark.parametrize('scenario', ['regulation', 'disturbance', 'circle'])
def test_scenarios_converge_with_paper_init(tmp_path, scenario):
    result, data, report = run(tmp_path, scenario)
    assert not result.interrupted and report['steps'] == result.steps + 1
    for axis in 'xyz':
        settle = report['settling_time_s'][axis]
        assert settle is not None, f'{axis} never settles'
        assert report['final_abs_error_m'][axis] < 0.01
    after = data.t >= max(report['settling_time_s'].values())
    assert np.all(np.abs(data.error[after]) <= 0.01)
    assert max(report['max_abs_joint_velocity'].values()) <= 0.6 + 1e-12
    if scenario == 'disturbance':
        assert all(v < 10.0 for v in report['settling_time_after_step_s'].values())


def test_zero_initialization_is_measurably_worse(tmp_path):
    _, _, paper = run(tmp_path, 'regulation')
    _, _, zero = run(tmp_path, 'regulation', init='zero')
    worst = max(zero['final_abs_error_m'].values())
    assert worst > 100 * max(paper['final_abs_error_m'].values())
    assert zero['estimation_error_final'] > paper['estimation_error_final']


def test_true_init_starts_with_zero_estimation_error(tmp_path):
    _, data, report = run(tmp_path, 'regulation', init='true', duration=2.0)
    assert np.linalg.norm(data.J_true[0] - data.J_hat[0]) < 1e-12
    assert report['init'] == 'true'


def test_stop_event_ends_early_and_leaves_a_readable_bag(tmp_path):
    config = RunConfig()
    stop = threading.Event()
    calls = []

    def progress(fraction):
        calls.append(fraction)
        if len(calls) == 3:
            stop.set()

    result = run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'),
                      progress=progress, stop=stop)
    assert result.interrupted and result.steps < 3000
    _, report = analyse(tmp_path / 'bag')
    assert report['interrupted'] and report['steps'] == result.steps + 1


def test_mismatched_sample_times_refused(tmp_path):
    config = RunConfig()
    config = RunConfig(config.sim.replace(sample_time=0.02), config.controller, config.scenario, config.recorder)
    with pytest.raises(RunError, match='sample_time'):
        run_core(config, tmp_path / 'bag')
    assert not (tmp_path / 'bag').exists()


def test_worked_example_kuka_iiwa_regulates(tmp_path):
    from pathlib import Path

    params = Path(__file__).resolve().parents[3] / 'config' / 'robots' / 'kuka_iiwa.yaml'
    config = apply_init(RunConfig.load(params, scenario='regulation'), 'paper')
    assert config.controller.n_joints == 7
    bag = tmp_path / 'iiwa'
    run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'))
    data, report = analyse(bag)
    assert data.omega.shape[1] == 7 and data.J_true.shape[1:] == (3, 7)
    assert all(report['settling_time_s'][a] is not None for a in 'xyz')
    assert max(report['final_abs_error_m'].values()) < 0.01


def test_worked_example_franka_panda_regulates_with_the_fingers_held(tmp_path):
    """config/robots/franka_panda.yaml: 7 arm joints commanded, 2 fingers held (6 s of sim, ~1 s)."""
    from pathlib import Path

    params = Path(__file__).resolve().parents[3] / 'config' / 'robots' / 'franka_panda.yaml'
    config = apply_init(RunConfig.load(params, scenario='regulation'), 'paper')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=6.0), config.recorder)
    bag = tmp_path / 'panda'
    run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'))
    data, report = analyse(bag)
    arm = tuple(f'panda_joint{i}' for i in range(1, 8))
    assert data.joint_names == arm and data.state_joint_names == arm + ('panda_finger_joint1', 'panda_finger_joint2')
    assert data.omega.shape[1] == 7 and data.J_true.shape[1:] == (3, 7) and data.q.shape[1] == 9
    assert tuple(report['max_abs_joint_velocity']) == arm
    assert all(report['settling_time_s'][a] is not None for a in 'xyz')
    assert max(report['final_abs_error_m'].values()) < 0.01
    np.testing.assert_allclose(data.q[:, 7:], 0.02, rtol=0.0, atol=1e-12)  # fingers held half open
    np.testing.assert_allclose(data.dq[:, 7:], 0.0, atol=1e-12)


def test_wildcard_keys_go_to_the_nodes_that_declare_them(tmp_path):
    from pjm_control.errors import ParameterError

    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    sample_time: 0.02\n    frame_id: map\n')
    config = RunConfig.load(path)
    assert config.sim.sample_time == config.controller.sample_time == 0.02
    assert config.sim.frame_id == config.scenario.frame_id == 'map'
    path.write_text('/**:\n  ros__parameters:\n    sampel_time: 0.02\n')
    with pytest.raises(ParameterError, match=r'^/\*\*: sampel_time: no pjm node declares'):
        RunConfig.load(path)


def test_bag_without_parameters_finds_its_reference_step(tmp_path):
    config = apply_init(RunConfig.from_sections({}, scenario='disturbance'), 'paper')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=17.0), config.recorder)
    run_core(config, tmp_path / 'bag', metadata={})  # recorded "elsewhere": no pjm metadata
    _, report = analyse(tmp_path / 'bag')
    assert report['scenario'] == 'unknown' and report['init'] == 'unknown'
    assert report['reference_step_time_s'] == pytest.approx(15.0)
    assert any('no pjm/params.yaml' in n for n in report['notes'])


def test_wrong_joint_names_refused_before_the_bag_exists(tmp_path):
    config = RunConfig()
    iiwa = config.sim.replace(urdf_path='kuka_iiwa/model.urdf', ee_link='lbr_iiwa_link_7')
    with pytest.raises(RunError, match='joint_names'):
        run_core(RunConfig(iiwa, config.controller, config.scenario, config.recorder), tmp_path / 'bag')
    assert not (tmp_path / 'bag').exists()


def test_paper_literal_init_converges_and_only_its_p_deviation_differs(tmp_path):
    """README, Results: eq. (6) as printed fails criterion (i) yet converges; max ||I - P_k|| is 4.24."""
    _, _, literal = run(tmp_path, 'regulation', init='paper_literal', duration=10.0)
    assert all(literal['settling_time_s'][a] is not None for a in 'xyz')
    assert max(literal['final_abs_error_m'].values()) < 2e-3  # still shrinking at 10 s
    assert literal['p_deviation_max'] == pytest.approx(4.239, abs=1e-3)


@pytest.mark.parametrize('excitation', ['none', 'nullspace'])
def test_the_bag_satisfies_eq_4_step_by_step(tmp_path, excitation):
    """Only omega changes with excitation: J_hat(k) is still eq. (4) of the recorded J_hat(k-1),
    the measured joint and end-effector displacements, exactly."""
    from pjm_control.estimator import pjm_update

    config = RunConfig.from_sections({'pjm_controller': {'excitation': excitation}}, scenario='identify')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=1.0), config.recorder)
    run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'))
    data, report = analyse(tmp_path / 'bag')
    p, ts = config.controller, config.sim.sample_time
    for k in range(1, data.t.size):
        J = pjm_update(data.J_hat[k - 1], (data.q[k] - data.q[k - 1]) / ts, (data.ee[k] - data.ee[k - 1]) / ts,
                       eta=np.array(p.eta), mu=p.mu)
        np.testing.assert_allclose(data.J_hat[k], J, rtol=0.0, atol=1e-15, err_msg=f'k = {k}')
    assert data.excitation is not None and data.excitation.shape == data.omega.shape
    assert np.abs(data.omega).max() <= p.omega_sat
    if excitation == 'none':
        assert not data.excitation.any() and report['excitation_window_s'] is None
    else:
        assert data.excitation[1:].any() and not data.excitation[0].any()
        start, end = report['excitation_window_s']
        assert 0.0 < start < end <= 1.0
        assert all(v is not None and v < 0.01 for v in report['rms_error_while_exciting_m'].values())
    assert report['estimation_error_min'] <= report['estimation_error_final']
    assert set(report['estimation_error_columns_final']) == set(data.joint_names)
    assert report['prediction_residual_rms_m_s'] >= 0.0


def test_identify_reaches_the_papers_level(tmp_path):
    """Issue 11's done-means: identify brings ||epsilon|| to eq. (41)'s 0.143 within 20 s of sim time."""
    config = RunConfig.from_sections({}, scenario='identify')
    run_core(config, tmp_path / 'bag', metadata=metadata_for(config, engine='core', init='paper'))
    data, report = analyse(tmp_path / 'bag')
    assert report['estimation_error_min'] <= 0.143 and report['estimation_error_final'] <= 0.143
    assert report['estimation_error_first_below_0_16_s'] < 20.0
    assert max(report['final_abs_error_m'].values()) < 1e-3
