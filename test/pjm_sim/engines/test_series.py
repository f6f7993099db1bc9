"""The in-memory series of a core run equal what the reader gives of its bag, to the last bit."""

from __future__ import annotations

import dataclasses
import json
import threading
from pathlib import Path

import numpy as np
import pytest

from pjm_control import interface as itf
from pjm_sim.analysis import load_run, metrics
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.excitation_cost import COST_KEY
from pjm_sim.recording import BagContents, read_bag
from pjm_sim.run_config import META_PARAMS, RunConfig

ROBOTS = Path(__file__).resolve().parents[3] / 'config' / 'robots'
CONFIG = Path(__file__).resolve().parents[3] / 'config'

SCENARIOS = {
    'regulation': {'duration': 6.0},
    'disturbance': {'duration': 6.0, 'disturbance_time': 3.0},
    'circle': {'duration': 6.0},
    'identify': {'duration': 6.0},
}


def _config(scenario: str) -> RunConfig:
    if scenario.startswith('pose-'):  # task pose (doc/pose.md): 6 x n Jacobians and the orientation topics
        scenario = scenario.removeprefix('pose-')
        config = RunConfig.load(ROBOTS / 'youbot_pose.yaml', scenario=scenario)
    else:
        config = RunConfig.from_sections({}, scenario=scenario)
    return RunConfig(config.sim, config.controller, config.scenario.replace(**SCENARIOS[scenario]), config.recorder)


def _twin_config(scenario: str) -> RunConfig:
    """The realistic plant with its budgeted excitation and the unexcited twin (issue 22), 2 s."""
    config = RunConfig.load(CONFIG / 'plant_realistic_budget.yaml', scenario=scenario)
    assert config.recorder.unexcited_twin
    return RunConfig(config.sim, config.controller, config.scenario.replace(duration=2.0), config.recorder)


def _assert_series_equal_the_bag(config: RunConfig, bag: Path, *, stop: threading.Event | None = None) -> BagContents:
    result = run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'), keep_series=True,
                      stop=stop)
    assert result.series is not None
    from_bag, in_memory = read_bag(bag), result.series
    assert list(in_memory.topics) == [t for t in from_bag.topics if t in in_memory.topics] == list(from_bag.topics)
    assert in_memory.joint_names == from_bag.joint_names and in_memory.custom_metadata == from_bag.custom_metadata
    for name, series in from_bag.topics.items():
        memory = in_memory[name]
        assert memory.stamps_ns.dtype == series.stamps_ns.dtype and np.array_equal(memory.stamps_ns, series.stamps_ns)
        assert list(memory.arrays) == list(series.arrays), name
        for key, values in series.arrays.items():
            assert memory[key].dtype == values.dtype and memory[key].shape == values.shape, (name, key)
            assert memory[key].tobytes() == values.tobytes(), (name, key)  # every bit, NaN and -0.0 too
    report_bag = metrics(load_run(from_bag))
    # as a sweep run without a bag analyses its series: the parameters given, none in the metadata
    as_swept = dataclasses.replace(in_memory, custom_metadata={k: v for k, v in in_memory.custom_metadata.items()
                                                               if k != META_PARAMS})
    for report_memory in (metrics(load_run(in_memory)), metrics(load_run(as_swept, config=config))):
        assert list(report_memory) == list(report_bag)
        for key in report_bag:  # key by key, to the last digit (json: NaN and None compare as text)
            assert json.dumps(report_memory[key]) == json.dumps(report_bag[key]), key
    return from_bag


@pytest.mark.parametrize('scenario', [*sorted(SCENARIOS), 'pose-disturbance', 'pose-circle'])
def test_series_equal_the_bag_and_give_the_same_report(tmp_path, scenario):
    config = _config(scenario)
    from_bag = _assert_series_equal_the_bag(config, tmp_path / 'bag')
    report = metrics(load_run(from_bag))
    assert report['steps'] == config.step_count() + 1
    if config.controller.task == 'pose':
        assert {'/pjm/reference_pose', '/pjm/orientation_error'} <= set(from_bag.topics)
        assert from_bag['/pjm/jacobian']['data'].shape[1:] == (6, len(config.controller.joint_names))
        assert 'final_abs_orientation_error_rad' in report


@pytest.mark.parametrize('scenario', ['identify', 'circle'])
def test_with_the_unexcited_twin_the_series_equal_the_bag(tmp_path, scenario):
    config = _twin_config(scenario)
    from_bag = _assert_series_equal_the_bag(config, tmp_path / 'bag')
    twin = from_bag[itf.UNEXCITED_EE_POSE]
    assert len(twin) == config.step_count() + 1
    cost = metrics(load_run(from_bag))[COST_KEY]
    assert (cost is not None) == (config.controller.excitation != 'none')  # circle: no excitation, no cost


def test_a_twin_interrupted_before_the_run_leaves_its_topic_empty_on_both_paths(tmp_path):
    stop = threading.Event()
    stop.set()
    from_bag = _assert_series_equal_the_bag(_twin_config('identify'), tmp_path / 'bag', stop=stop)
    assert len(from_bag[itf.UNEXCITED_EE_POSE]) == 0 and len(from_bag[itf.EE_POSE]) == 1


def test_a_run_without_a_bag_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = _config('regulation')
    config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=0.5), config.recorder)
    result = run_core(config, None, metadata=metadata_for(config, engine='core', init='paper'), keep_series=True)
    assert result.series is not None and len(result.series['/pjm/error']) == config.step_count() + 1
    assert list(tmp_path.iterdir()) == []


def test_the_stacked_p_deviation_has_the_bits_of_the_per_step_one():
    from pjm_control.estimator import p_deviation
    from pjm_control.law import damped_pinv
    from pjm_sim.analysis import estimation_series

    config = _config('identify')
    result = run_core(config, None, metadata=metadata_for(config, engine='core', init='paper'), keep_series=True)
    assert result.series is not None
    data = load_run(result.series)
    est = estimation_series(data)
    assert est is not None and data.J_true is not None and data.J_hat is not None
    xi = config.controller.xi
    per_step = np.array([p_deviation(Jt, damped_pinv(Jh, xi)) for Jt, Jh in zip(data.J_true, data.J_hat)])
    assert est[1].tobytes() == per_step.tobytes()
