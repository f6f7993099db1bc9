"""The in-process node graph (:func:`pjm_sim.engines.ros.run_ros`): closed loop over real topics."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from pjm_control.controller import PJMController
from pjm_control.interface import TOPICS, VIEW_TOPICS
from pjm_sim.engines.common import RunError
from pjm_sim.engines.ros import EXECUTORS, expected_counts, run_ros
from pjm_sim.plant import Simulator
from pjm_sim.recording import BagExistsError, read_bag
from pjm_sim.run_config import RunConfig, SimParams
from pjm_sim.scenarios import make_reference

CONTROLLER_TOPICS = tuple(t.name for t in TOPICS if t.publisher == 'pjm_controller')


def _config(scenario: str = 'regulation', duration: float = 2.0) -> RunConfig:
    base = RunConfig()
    return RunConfig(base.sim, base.controller, base.scenario.replace(scenario=scenario, duration=duration),
                     base.recorder)


def test_regulation_converges_over_topics(tmp_path: Path) -> None:
    config = _config(duration=6.0)  # at 6 s the error is 1.8 % of the initial one (core engine, same bytes)
    n = 600
    fractions: list[float] = []
    result = run_ros(config, tmp_path / 'bag', metadata={'pjm/engine': 'ros'}, progress=fractions.append,
                       timeout_s=120.0)
    assert not result.interrupted and not result.timed_out
    assert result.steps == n and result.sim_time_s == pytest.approx(6.0)
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
    bag = read_bag(tmp_path / 'bag')
    assert set(bag.topics) == {t.name for t in TOPICS}
    counts = {t: len(s) for t, s in bag.topics.items()}
    assert counts == {t.name: n + 1 for t in TOPICS}  # nothing lost, nothing repeated
    for topic in CONTROLLER_TOPICS:
        assert len(bag[topic]) == n + 1
    stamps = bag['/pjm/error'].stamps_ns
    np.testing.assert_array_equal(stamps, np.round(np.arange(n + 1) * 0.01 * 1e9).astype(np.int64))
    error = np.linalg.norm(bag['/pjm/error']['xyz'], axis=1)
    assert error[0] == pytest.approx(np.linalg.norm([0.4, 0.3, 0.1]))
    assert error[-1] < 0.05 * error[0]
    assert error[-100:].max() < 0.1 * error[0]
    assert bag.custom_metadata['pjm/engine'] == 'ros'
    assert bag.custom_metadata['pjm/steps'] == str(n)
    assert bag.custom_metadata['pjm/interrupted'] == 'false'


def _core_loop(config: RunConfig) -> dict[str, np.ndarray]:
    """The reference loop of the ROS-free engine, written out."""
    ts = config.sim.sample_time
    n = config.step_count()
    controller = PJMController(config.controller)
    out: dict[str, list[np.ndarray]] = {'q': [], 'chi': [], 'chi_d': [], 'omega': [], 'J_hat': [], 'error': []}
    with Simulator(SimParams(sample_time=ts, substeps=config.sim.substeps)) as sim:
        state = sim.reset()
        ref = make_reference(config.scenario, state.ee_position, sample_time=ts)
        for k in range(n + 1):
            chi_d, nu_d = ref(k * ts)
            step = controller.step(state.q, state.ee_position, chi_d, nu_d)
            for key, value in (('q', state.q), ('chi', state.ee_position), ('chi_d', chi_d),
                               ('omega', step.omega), ('J_hat', step.J_hat), ('error', step.error)):
                out[key].append(np.array(value))
            if k < n:
                state = sim.step(step.omega)
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize('scenario', ['regulation', 'circle'])
def test_same_trajectory_as_the_core_loop(tmp_path: Path, scenario: str) -> None:
    config = _config(scenario, duration=2.0)
    result = run_ros(config, tmp_path / 'bag', timeout_s=60.0)
    assert result.steps == 200
    bag = read_bag(tmp_path / 'bag')
    core = _core_loop(config)
    got = {
        'q': bag['/joint_states']['position'],
        'chi': bag['/ee_pose']['xyz'],
        'chi_d': bag['/pjm/reference']['xyz'],
        'omega': bag['/velocity_controller/commands']['data'],
        'J_hat': bag['/pjm/jacobian']['data'],
        'error': bag['/pjm/error']['xyz'],
    }
    for key, expected in core.items():
        assert got[key].shape == expected.shape, key
        np.testing.assert_allclose(got[key], expected, rtol=0.0, atol=1e-9, err_msg=key)


def test_stop_event_ends_the_run_with_a_closed_bag(tmp_path: Path) -> None:
    stop = threading.Event()

    def progress(fraction: float) -> None:
        if fraction > 0.0:
            stop.set()

    result = run_ros(_config(duration=30.0), tmp_path / 'bag', progress=progress, stop=stop, timeout_s=60.0)
    assert result.interrupted and 0 < result.steps < 3000
    bag = read_bag(tmp_path / 'bag')
    assert bag.custom_metadata['pjm/interrupted'] == 'true'
    assert len(bag['/pjm/error']) >= 1


def test_refuses_an_existing_bag(tmp_path: Path) -> None:
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagExistsError):
        run_ros(_config(), tmp_path / 'bag')


def test_timeout_ends_the_run(tmp_path: Path) -> None:
    result = run_ros(_config(duration=30.0), tmp_path / 'bag', timeout_s=1.5)
    assert result.timed_out and not result.interrupted and result.steps < 3000
    assert read_bag(tmp_path / 'bag').custom_metadata['pjm/steps'] == str(result.steps)


def test_a_refused_node_parameter_leaves_no_bag(tmp_path: Path) -> None:
    base = _config()
    config = RunConfig(base.sim.replace(q0=(1.0,)), base.controller, base.scenario, base.recorder)
    with pytest.raises(ValueError, match='q0'):
        run_ros(config, tmp_path / 'bag')
    assert not (tmp_path / 'bag').exists()


def _raw_messages(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(bytes(raw))
    return out


def test_both_engines_record_the_same_bytes_viewer_topics_included(tmp_path: Path) -> None:
    from pjm_sim.engines.core import run_core

    config = _config('circle', duration=1.0)
    run_ros(config, tmp_path / 'ros', timeout_s=60.0)
    run_core(config, tmp_path / 'core')
    ros, core = _raw_messages(tmp_path / 'ros'), _raw_messages(tmp_path / 'core')
    assert set(ros) == set(core) == {t.name for t in (*TOPICS, *VIEW_TOPICS)}
    for topic in core:  # /tf derived by the recorder (no tf2_msgs here) or published by pjm_sim
        assert ros[topic] == core[topic], topic
    assert [len(core[t]) for t in ('/robot_description', '/tf_static', '/tf', '/pjm/markers')] == [1, 1, 101, 11]


def test_every_executor_records_the_same_bytes(tmp_path: Path) -> None:
    """The graph is spun with the EventsExecutor by default; the SingleThreadedExecutor must give
    the same bag, message for message (the choice is about speed only)."""
    config = _config(duration=0.5)
    bags = {}
    for kind in EXECUTORS:
        result = run_ros(config, tmp_path / kind, executor_kind=kind, timeout_s=60.0)
        assert result.steps == 50 and not result.timed_out, kind
        bags[kind] = _raw_messages(tmp_path / kind)
    events, single = bags['events'], bags['single']
    assert set(events) == {t.name for t in (*TOPICS, *VIEW_TOPICS)}
    assert {t: len(v) for t, v in events.items()} == expected_counts(config, events)
    assert events == single


def test_refuses_an_unknown_executor(tmp_path: Path) -> None:
    with pytest.raises(RunError, match='executor_kind'):
        run_ros(_config(), tmp_path / 'bag', executor_kind='multi')
    assert not (tmp_path / 'bag').exists()


def test_both_engines_record_the_same_bytes_with_a_realistic_plant(tmp_path: Path) -> None:
    """Noise, delay and the acceleration ramp live in the plant, so the node graph gets them too, and
    records /pjm/true_ee_pose, bit for bit as the core engine."""
    from pjm_control.interface import TRUE_EE_POSE
    from pjm_sim.engines.core import run_core

    config = RunConfig.load(Path(__file__).parents[3] / 'config' / 'plant_realistic.yaml', scenario='identify')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=0.5), config.recorder)
    run_ros(config, tmp_path / 'ros', timeout_s=60.0)
    run_core(config, tmp_path / 'core')
    ros, core = _raw_messages(tmp_path / 'ros'), _raw_messages(tmp_path / 'core')
    assert set(ros) == set(core) == {t.name for t in (*TOPICS, *VIEW_TOPICS)} | {TRUE_EE_POSE}
    for topic in core:
        assert ros[topic] == core[topic], topic
    assert len(core[TRUE_EE_POSE]) == 51 and core[TRUE_EE_POSE] != core['/ee_pose']
