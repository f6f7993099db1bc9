"""Sweep specs that must be refused before anything runs: collisions, repeated points, the run cap,
per-run bounds, escaping names, and hostile files (issue 19, part 1). No run is started here."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
import yaml

from pjm_sim.cli import main
from pjm_sim.extras import sweep_extra_hint
from pjm_sim.sweep.runner import check_tasks
from pjm_sim.sweep.spec import SpecError, expand, load_spec, parse_spec


def _refused(doc: dict, **kwargs) -> str:
    with pytest.raises(SpecError) as info:
        expand(parse_spec(doc, **kwargs))
    text = str(info.value)
    assert '\n' not in text and len(text) < 400, text
    return text


@pytest.mark.parametrize('doc, first, second', [
    ({'cases': [{'label': 'a', 'mu': 1.0}, {'label': 'b', 'mu': 2.0}], 'grid': {'mu': [3.0]}},
     'grid.mu', 'cases[0].mu'),
    ({'grid': {'mu': [1.0]}, 'sample': {'n': 2, 'axes': {'mu': [0.5, 2.0]}}}, 'sample.axes.mu', 'grid.mu'),
    ({'grid': {'mu': [1.0], 'pjm_controller.mu': [2.0]}}, 'grid.pjm_controller.mu', 'grid.mu'),
    ({'grid': {'eta': [[0.1, 0.1, 0.1]], 'eta[2]': [0.2]}}, 'grid.eta[2]', 'grid.eta'),
    ({'cases': [{'mu': 1.0, 'pjm_controller.mu': 2.0}]}, 'cases[0].pjm_controller.mu', 'cases[0].mu'),
    ({'duration': 1.0, 'grid': {'duration': [2.0]}}, 'grid.duration', 'duration'),
    ({'cases': [{'init': 'zero'}], 'grid': {'init_method': ['paper']}}, 'grid.init_method', 'cases[0].init'),
])
def test_a_parameter_set_in_two_places_is_refused_naming_both(doc, first, second):
    text = _refused(doc)
    assert text.startswith(f'{first}: sets ') and f'which {second} sets too' in text


def test_each_case_may_set_the_same_key_and_entries_of_one_list_are_distinct():
    spec = parse_spec({'cases': [{'mu': 1.0}, {'mu': 2.0}], 'grid': {'eta[0]': [0.1], 'eta[1]': [0.2]}})
    assert len(expand(spec)) == 2


@pytest.mark.parametrize('doc, words', [
    ({'grid': {'mu': [1.0, 1.0]}}, 'grid.mu: 1.0 is listed twice (entries 0 and 1)'),
    ({'grid': {'mu': {'values': [2.0, 1.0, 2.0]}}}, 'grid.mu: 2.0 is listed twice'),
    ({'scenarios': ['regulation', 'regulation']}, "scenarios: 'regulation' is listed twice"),
    ({'cases': [{'label': 'a', 'mu': 1.0}, {'label': 'a', 'mu': 2.0}]}, "cases[1].label: 'a' is also the label"),
    ({'cases': [{'mu': 1.0}, {'mu': 1.0}]}, 'runs 0 and run 1 (regulation, case mu=1.0, mu=1.0) are the same'),
    ({'sample': {'method': 'random', 'n': 6, 'axes': {'substeps': [1, 2]}}}, 'are the same run'),
    ({'cases': [{'label': 7, 'mu': 1.0}]}, 'cases[0].label: expected a string, got 7 (quote it)'),
])
def test_repeated_points_are_refused(doc, words):
    assert words in _refused(doc)


def test_the_case_label_is_part_of_the_run_identity():
    tasks = expand(parse_spec({'cases': [{'label': 'a', 'mu': 1.0}, {'label': 'b', 'mu': 1.0}]}))
    assert [t.case for t in tasks] == ['a', 'b'] and tasks[0].id != tasks[1].id
    unlabelled = expand(parse_spec({'grid': {'mu': [1.0]}}))[0]
    assert unlabelled.id == expand(parse_spec({'cases': [{'mu': 1.0}]}))[0].id  # no label: ids as before


@pytest.mark.parametrize('doc, runs', [
    ({'grid': {'mu': {'range': [0.5, 2.0, 10 ** 7]}}}, '10,000,000 runs'),
    ({'grid': {'mu': {'range': [0.5, 2.0, 3400]}, 'xi': {'range': [0.1, 0.9, 4000]}}}, '13,600,000 runs'),
    ({'sample': {'n': 100_000_000, 'axes': {'mu': [0.5, 2.0]}}}, '100,000,000 runs'),
    ({'scenarios': ['regulation', 'circle'], 'cases': [{'mu': 1.0}, {'mu': 2.0}],
      'sample': {'n': 50_001, 'axes': {'xi': [0.1, 0.9]}}}, '200,004 runs (2 scenario(s) x 2 case(s)'),
])
def test_the_run_count_is_capped_before_anything_is_expanded(doc, runs):
    text = _refused(doc)
    assert text.startswith(runs) and 'more than the cap of 100,000' in text and '--max-runs' in text
    assert 'more than the cap of 10' in _refused(doc, max_runs=10)


def test_max_runs_lifts_the_cap():
    doc = {'grid': {'mu': {'range': [0.5, 2.0, 12]}}}
    _refused(doc, max_runs=11)
    assert len(expand(parse_spec(doc, max_runs=12))) == 12


@pytest.mark.parametrize('doc, words', [
    ({'duration': 1.0e6}, 'duration: value 1000000.0 is outside (0, 3600], like pjm run --duration'),
    ({'grid': {'duration': [1.0e6]}}, 'duration: value 1000000.0 is outside [0, 3600]'),
    ({'grid': {'sample_time': [1.0e-6]}}, 'sample_time: value 1e-06 is outside [0.0001, 1]'),
    ({'name': 'x/../../../escaped'}, "name: 'x/../../../escaped' is not a folder name"),
    ({'name': 'a\0b'}, "name: 'a\\x00b' is not a folder name"),
    ({'name': '..'}, 'is not a folder name'),
])
def test_per_run_bounds_and_names_are_refused_at_parse(doc, words):
    assert words in _refused(doc)


@pytest.mark.parametrize('doc, words', [
    ({'grid': {'pjm_sim.sample_time': [0.02]}}, 'run 0 (regulation, pjm_sim.sample_time=0.02): pjm_controller '
                                                'sample_time 0.01 differs from pjm_sim sample_time 0.02'),
    ({'grid': {'duration': [0.0]}}, 'run 0 (regulation, duration=0.0): duration: value 0.0 is outside (0, 3600]'),
    ({'grid': {'mu': [1.0, 2.0], 'pjm_reference.duration': [5.0, 20.0]},
      'cases': [{'disturbance_time': 10.0}], 'scenarios': ['disturbance']}, 'run 0 ('),
])
def test_every_run_is_checked_like_pjm_run_before_the_first_runs(doc, words):
    with pytest.raises(SpecError) as info:
        check_tasks(expand(parse_spec(doc)))
    assert words in str(info.value) and '\n' not in str(info.value)


def test_tuning_bounds_are_found_before_the_first_run():
    tasks = expand(parse_spec({'grid': {'eta[2]': [0.1, 3.0, 5.0]}}))
    assert [t.index for t in check_tasks(tasks)] == [1, 2]
    assert check_tasks(expand(parse_spec({'allow_unsafe_tuning': True, 'grid': {'eta[2]': [3.0]}}))) == []


@pytest.mark.parametrize('content, words', [
    (b'grid:\n  mu: [1.0, 2.0]\n  mu: [3.0]\n', ':3:3: duplicate key \'mu\' (first on line 2)'),
    (b'duration: 1.0\nduration: 2.0\n', ":2:1: duplicate key 'duration'"),
    (b'name: a\x00b\n', ':1: a NUL byte'),
    (b'name: caf\xe9\n', ':1: not UTF-8 text (byte 0xe9)'),
    (b'grid: ' + b'[' * 40 + b']' * 40 + b'\n', 'nested deeper than 16 levels'),
    (b'x: &a [1.0]\ngrid: {mu: *a}\n', 'anchors and aliases'),
    (b'grid: {mu: [1.0}\n', 'not valid YAML'),
    (b'# big\n' + b'#' * (300 * 1024) + b'\n', 'larger than 256 KiB, the limit of a sweep spec'),
])
def test_hostile_spec_files_get_one_line(tmp_path, capsys, content, words):
    if (missing := sweep_extra_hint('pjm sweep')) is not None:  # it refuses before it reads the spec
        pytest.skip(missing)
    spec = tmp_path / 'hostile.yaml'
    spec.write_bytes(content)
    out = tmp_path / 'out'
    assert main(['sweep', str(spec), '--out', str(out), '--workers', '1']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pjm: error: ') and words in err[0], err
    assert not out.exists()


def _refused_within(path: Path, deadline_s: float = 30.0) -> str:
    """load_spec(path)'s refusal, run in a thread so that a blocking read fails the test instead of hanging it."""
    result: list[BaseException] = []
    thread = threading.Thread(target=lambda: _capture(path, result), daemon=True)
    thread.start()
    thread.join(deadline_s)
    assert not thread.is_alive(), f'reading {path} blocked for {deadline_s} s'
    assert len(result) == 1 and isinstance(result[0], SpecError), result
    return str(result[0])


def _capture(path: Path, result: list[BaseException]) -> None:
    try:
        load_spec(path)
    except BaseException as exc:
        result.append(exc)


def test_a_fifo_a_device_and_a_folder_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / 'spec.yaml'
    os.mkfifo(fifo)
    assert 'not a regular file' in _refused_within(fifo)
    assert 'not a regular file' in _refused_within(Path('/dev/zero'))
    assert 'not a regular file' in _refused_within(tmp_path)
    assert 'cannot read sweep spec' in _refused_within(tmp_path / 'missing.yaml')


def test_the_example_specs_still_read(tmp_path):
    root = Path(__file__).resolve().parents[2] / 'config' / 'sweeps'
    for name in ('d0_slice.yaml', 'init_methods.yaml'):
        spec, _ = load_spec(root / name)
        assert check_tasks(expand(spec)) == []
    spec = tmp_path / 'ok.yaml'
    spec.write_text(yaml.safe_dump({'grid': {'mu': [1.0, 2.0]}}))
    assert load_spec(spec)[0].name == 'ok'
