"""Analysis details: pairing header-less commands with controller steps; bags from before issue 8."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

from pjm_sim.analysis import analyse
from pjm_sim.estimation_metrics import ESTIMATOR_KEYS
from pjm_sim.recording import TopicSeries, read_bag
from pjm_sim.run_data import _common_prefix, _drop_trailing_watchdog_zeros

BEFORE = Path(__file__).parent / 'data' / 'regulation_ros_before_issue8'
"""`pjm run regulation --engine ros --duration 0.1` recorded by the recorder node and writer of before
issue 8 (rclpy bytes), with the report.json that code computed from it."""


def _commands(*rows: list[float]) -> TopicSeries:
    stamps = np.arange(len(rows), dtype=np.int64)
    return TopicSeries('/velocity_controller/commands', stamps, {'data': np.array(rows, dtype=float)})


def test_trailing_watchdog_zero_is_not_paired() -> None:
    notes: list[str] = []
    out = _drop_trailing_watchdog_zeros(notes, _commands([0.2, 0.2], [0.1, -0.1], [0.0, 0.0]), 2)
    assert len(out) == 2 and 'stale-input watchdog' in notes[0]


def test_a_non_zero_extra_command_is_left_for_the_count_check() -> None:
    notes: list[str] = []
    cmd = _commands([0.2, 0.2], [0.1, -0.1], [0.3, 0.0])
    assert _drop_trailing_watchdog_zeros(notes, cmd, 2) is cmd and not notes


def _series(topic: str, n: int) -> TopicSeries:
    return TopicSeries(topic, np.arange(n, dtype=np.int64), {'xyz': np.zeros((n, 3))})


def test_an_interrupted_run_is_cut_to_the_common_prefix() -> None:
    notes: list[str] = []
    err, cmd, jac = _series('/pjm/error', 5), _series('/velocity_controller/commands', 4), _series('/pjm/jacobian', 5)
    (err_c, cmd_c), jac_c = _common_prefix(notes, (err, cmd), jac)
    assert (len(err_c), len(cmd_c)) == (4, 4) and cmd_c is cmd and jac_c is not None and len(jac_c) == 4
    assert notes == ['/pjm/error: 1 message(s) after the interruption dropped to pair it',
                     '/pjm/jacobian: 1 message(s) after the interruption dropped to pair it']
    (js_c,), tj_c = _common_prefix(notes, (_series('/joint_states', 3),), None)
    assert len(js_c) == 3 and tj_c is None and len(notes) == 2


def test_a_bag_recorded_before_issue_8_gives_the_same_report() -> None:
    _, report = analyse(BEFORE / 'bag')
    report = json.loads(json.dumps(report))
    assert report.pop('recovered') is False and report.pop('recovered_until_s') is None  # keys added later
    for key in ('estimation_error_min', 'estimation_error_first_below_0_16_s', 'estimation_error_columns_final',
                'prediction_residual_rms_m_s', 'excitation_window_s', 'rms_error_while_exciting_m'):
        report.pop(key)  # issue 11's keys
    for key in ESTIMATOR_KEYS:
        report.pop(key)  # issue 21's
    assert report.pop('task_error_source') == '/pjm/error'  # issue 22's: an old bag has no /pjm/true_ee_pose
    assert report.pop('excitation_deviation') is None  # nor /pjm/unexcited_ee_pose
    assert report == json.loads((BEFORE / 'report.json').read_text())
    meta = yaml.safe_load((BEFORE / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    contents = read_bag(BEFORE / 'bag')
    assert contents.message_count == counts and contents.custom_metadata == meta['custom_data']
    np.testing.assert_array_equal(contents['/pjm/error'].stamps_ns, np.arange(11) * 10_000_000)
