"""`pjm_recorder.topics`: validated before anything runs, honoured by both engines of `pjm run`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_run import run_with_params
from pjm_control import interface as itf
from pjm_control.errors import ParameterError
from pjm_control.param_spec import read_ros_yaml
from pjm_sim.analysis import REQUIRED
from pjm_sim.recording import read_bag
from pjm_sim.run_config import RecorderParams, RunConfig

ROBOTS = Path(__file__).resolve().parents[2] / 'config' / 'robots'
SUBSET = ['/pjm/error', '/velocity_controller/commands', 'joint_states', '/ee_pose', '/pjm/reference', '/clock']


def test_topics_are_interface_topics_given_once():
    assert RecorderParams(topics=('pjm/error', '/clock')).topic_names() == ('/pjm/error', '/clock')
    assert len(RecorderParams().topic_names()) == 16  # 12 experiment topics + 4 viewer topics
    with pytest.raises(ParameterError, match=r"^topics\[1\]: '/pjm/eror' is not an interface topic"):
        RecorderParams(topics=('/pjm/error', '/pjm/eror'))
    with pytest.raises(ParameterError, match=r'^topics\[1\]: /pjm/error is given twice'):
        RecorderParams(topics=('/pjm/error', 'pjm/error'))


@pytest.mark.parametrize('engine', ['core', 'ros'])
@pytest.mark.usefixtures('report_json_only')
def test_both_engines_record_only_the_listed_topics(tmp_path, engine):
    code, out = run_with_params(tmp_path, f'pjm_recorder:\n  ros__parameters:\n    topics: {SUBSET}\n',
                                '--duration', '0.2', engine=engine)
    assert code == 0
    bag = read_bag(out / 'bag')
    assert set(bag.topics) == {'/' + t.lstrip('/') for t in SUBSET}
    assert {len(s) for s in bag.topics.values()} == {21}
    report = json.loads((out / 'report.json').read_text())
    assert report['estimation_error_final'] is None and report['p_deviation_max'] is None
    assert any('/pjm/jacobian' in note for note in report['notes'])


def test_a_subset_without_what_the_report_needs_is_refused_first(tmp_path, capsys):
    code, out = run_with_params(tmp_path, 'pjm_recorder:\n  ros__parameters:\n    topics: [/pjm/error, /clock]\n')
    assert code == 2
    err = capsys.readouterr().err
    assert 'pjm_recorder.topics: the report needs' in err and REQUIRED[1] in err and not out.exists()


def _pose_sections() -> dict[str, dict[str, object]]:
    """youbot_pose.yaml's controller section, its task pose and the rotation axes it needs."""
    return {'pjm_controller': read_ros_yaml(ROBOTS / 'youbot_pose.yaml')['pjm_controller']}


def test_task_pose_records_the_pose_topics_by_default_and_the_position_task_does_not():
    pose = tuple(t.name for t in itf.POSE_TOPICS)
    every = RecorderParams().topic_names()
    assert not set(pose) & set(every)  # the default (position) bags are unchanged
    assert RecorderParams(task='pose').topic_names() == (*every, *pose)
    assert RecorderParams(task='pose', topics=('/pjm/error',)).topic_names() == ('/pjm/error',)  # a list is kept
    assert RunConfig.from_sections({}).recorder.task == 'position'
    config = RunConfig.from_sections(_pose_sections())  # pjm run: the controller's task
    assert config.recorder.task == config.sim.task == 'pose'
    assert config.recorded_topics() == config.recorder.topic_names() == (*every, *pose)


def test_a_recorder_task_other_than_the_controller_s_is_refused_in_one_line():
    with pytest.raises(ParameterError, match=r"^pjm_recorder\.task: 'position' but pjm_controller\.task is 'pose': "
                                             r"make them agree \(or leave it out\)$"):
        RunConfig.from_sections({**_pose_sections(), 'pjm_recorder': {'task': 'position'}})
    with pytest.raises(ParameterError, match=r"^task: 'posse' is not one of"):
        RecorderParams(task='posse')
