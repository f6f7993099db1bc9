"""A bag that lacks steps of its run is named in the report, and what it cannot tell is null."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader

from pjm_sim import cli
from pjm_sim.analysis import analyse, coverage
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.recording import BagWriter
from pjm_sim.run_config import RunConfig

DURATION = 0.5
STEPS = 51  # k = 0..50
RUN_WIDE = ('settling_time_s', 'rms_error_m', 'settling_time_after_step_s')


@pytest.fixture(scope='module')
def complete(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = RunConfig.from_sections({'pjm_reference': {'duration': DURATION}})
    bag = tmp_path_factory.mktemp('run') / 'bag'
    run_core(config, bag, metadata=metadata_for(config, engine='core', init='paper'))
    return bag


def _copy(src: Path, dst: Path, keep: Callable[[str, int], bool]) -> Path:
    """The bag ``src`` with only the messages ``keep(topic, index on that topic)`` selects."""
    seen: Counter[str] = Counter()
    with Reader(src) as reader:
        meta = dict(reader.storage.metadata.custom or {})
        with BagWriter(dst, topics=[c.topic for c in reader.connections], custom_metadata=meta) as writer:
            for conn, stamp, raw in reader.messages():
                if keep(conn.topic, seen[conn.topic]):
                    writer.write_raw(conn.topic, stamp, raw)
                seen[conn.topic] += 1
    return dst


def _assert_run_wide_null(report: dict) -> None:
    for key in RUN_WIDE:
        assert set(report[key].values()) == {None}, key
    assert set(report['max_abs_joint_velocity'].values()) == {None}
    assert report['saturated_fraction'] is None
    assert report['estimation_error_max'] is None and report['p_deviation_max'] is None


def test_a_complete_run_has_no_coverage_note(complete: Path) -> None:
    _, report = analyse(complete)
    assert report['steps'] == STEPS and report['notes'] == []
    assert None not in report['rms_error_m'].values() and report['p_deviation_max'] is not None


def test_a_bag_cut_at_its_start_is_flagged(complete: Path, tmp_path: Path) -> None:
    bag = _copy(complete, tmp_path / 'cut', lambda topic, i: i >= 20)
    _, report = analyse(bag)
    notes = '\n'.join(report['notes'])
    assert "does not start at the run's first step" in notes and '20 step(s) are missing' in notes
    _assert_run_wide_null(report)
    full = analyse(complete)[1]
    assert report['final_abs_error_m'] == full['final_abs_error_m']  # the end is there
    assert report['estimation_error_final'] == full['estimation_error_final']


def test_a_bag_with_a_gap_is_flagged(complete: Path, tmp_path: Path) -> None:
    bag = _copy(complete, tmp_path / 'gap', lambda topic, i: not 10 <= i < 15)
    _, report = analyse(bag)
    notes = '\n'.join(report['notes'])
    assert '/pjm/error lacks 5 of the run' in notes and 't = 0.1-0.14 s' in notes
    _assert_run_wide_null(report)
    assert None not in report['final_abs_error_m'].values()


def test_a_topic_shorter_than_the_others_is_flagged(complete: Path, tmp_path: Path) -> None:
    bag = _copy(complete, tmp_path / 'short', lambda topic, i: topic != '/pjm/reference' or i < STEPS - 8)
    _, report = analyse(bag)
    notes = '\n'.join(report['notes'])
    assert '/pjm/reference lacks 8 of the run' in notes and 'final values are null' in notes
    _assert_run_wide_null(report)
    assert set(report['final_abs_error_m'].values()) == {None} and report['estimation_error_final'] is None


@pytest.mark.usefixtures('no_figure_files')
def test_pjm_report_names_it_on_stderr(complete: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bag = _copy(complete, tmp_path / 'cut', lambda topic, i: i >= 5)
    assert cli.main(['report', str(bag), '--out', str(tmp_path / 'out')]) == 0
    err = capsys.readouterr().err
    assert "pjm: note: the bag does not start at the run's first step" in err


def test_stamps_off_the_step_grid_are_only_compared() -> None:
    """A driver's wall-clock stamps: the start cannot be checked, the topics still are."""
    wall = [1_700_000_000_123_000_000 + 10_000_000 * k for k in range(5)]
    assert coverage({'a': wall, 'b': wall}, sample_time=0.01).notes == ()
    short = coverage({'a': wall, 'b': wall[:-1]}, sample_time=0.01)
    assert not short.whole and not short.final and 'b lacks 1' in short.notes[0]
