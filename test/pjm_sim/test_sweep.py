"""`pjm sweep`, `pjm init-study`, `pjm tune`: the spec parser, one run, Dask end to end, resume, tuning."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pjm_control.controller_params import ControllerParams
from pjm_control.tuning import eta_bound
from pjm_sim.cli import main
from pjm_sim.extras import sweep_extra_hint
from pjm_sim.sweep.runner import NONDETERMINISTIC, run_task
from pjm_sim.sweep.spec import SpecError, expand, parse_spec, sample_points

if (_MISSING := sweep_extra_hint('test_sweep.py')) is not None:
    pytest.skip(_MISSING, allow_module_level=True)
import pandas as pd  # only once the sweep extra is known to be there

PJM = [sys.executable, '-m', 'pjm_sim.cli']
SMALL = {'duration': 0.5, 'grid': {'eta[2]': [0.1, 0.5, 3.0]}, 'cases': [{'init': 'paper'}, {'init': 'zero'}]}
"""6 runs of 0.5 s; eta[2] = 3.0 violates eq. (24)."""


def _write(path: Path, doc: dict) -> Path:
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize('doc, words', [
    ({'grid': {'etta': [0.1]}}, "etta: unknown parameter"),
    ({'grid': {'init_d0[9]': [0.1]}}, 'init_d0[9]: index 9 is out of range'),
    ({'grid': {'mu': {'range': [1.0, 1.0, 3]}}}, 'grid.mu: empty range'),
    ({'grid': {'mu': []}}, 'grid.mu: empty'),
    ({'grid': {'mu': [1]}}, 'mu: expected a float, got 1 (write 1.0)'),
    ({'grid': {'xi': [2.0]}}, 'xi: value 2.0 is outside (0, 1)'),
    ({'cases': [{'init': 'magic'}]}, "cases[0].init: 'magic' is not one of"),
    ({'scenarios': ['spiral']}, "scenarios: unknown scenario 'spiral'"),
    ({'sample': {'n': 3, 'axes': {'mu': [2.0, 1.0]}}}, 'sample.axes.mu: empty range'),
    ({'sample': {'n': 3, 'axes': {'fren_shape': [0.0, 1.0]}}}, 'sampling needs a numeric parameter'),
    ({'grids': {}}, 'grids: unknown spec key'),
    ({'grid': {'scenario': ['circle']}}, 'list it under scenarios'),
])
def test_bad_specs_are_refused_naming_the_key(doc, words):
    with pytest.raises(SpecError) as info:
        parse_spec(doc)
    assert words in str(info.value) and '\n' not in str(info.value)


@pytest.mark.parametrize('path', sorted((Path(__file__).resolve().parents[2] / 'config' / 'sweeps').glob('*.yaml')),
                         ids=lambda p: p.name)
def test_example_specs_are_valid(path):
    if path.name.startswith('tune'):
        from pjm_sim.sweep.tune import load_tune_spec

        assert load_tune_spec(path).dims
    elif path.name.startswith('estimators'):  # `pjm compare` specs: a sweep spec with robots
        from pjm_sim.sweep.compare import load_compare

        assert load_compare(path)[1]
    else:
        from pjm_sim.sweep.spec import load_spec

        assert expand(load_spec(path)[0])


def test_bad_spec_exits_2_with_one_line_before_anything_runs(tmp_path, capsys):
    spec = _write(tmp_path / 'bad.yaml', {'grid': {'etta': [0.1]}})
    out = tmp_path / 'out'
    assert main(['sweep', str(spec), '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pjm: error: etta: unknown parameter')
    assert not out.exists()


def test_expansion_ids_and_latin_hypercube():
    spec = parse_spec({'scenarios': ['regulation', 'circle'], 'grid': {'mu': {'range': [0.5, 1.5, 3]}},
                       'sample': {'method': 'lhs', 'n': 4, 'seed': 3, 'axes': {'goal_offset[0]': [-0.4, 0.4]}}})
    tasks = expand(spec)
    assert len(tasks) == 2 * 3 * 4 and [t.index for t in tasks] == list(range(24))
    assert len({t.id for t in tasks}) == 24 and [t.id for t in expand(spec)] == [t.id for t in tasks]
    drawn = sorted(v for ((_, v),) in sample_points(spec.sample))
    assert [int((v + 0.4) / 0.2) for v in drawn] == [0, 1, 2, 3]  # one point per stratum


def test_one_run_applies_entries_and_turns_refusals_into_rows():
    spec = parse_spec({'duration': 0.3, 'grid': {'init_d0[4]': [-0.07], 'eta[2]': [0.2, 3.0]}})
    ok, refused = (run_task(t) for t in expand(spec))
    assert ok['error'] is None and ok['steps'] == 31 and ok['init_d0[4]'] == -0.07 and ok['cor1.iii']
    assert refused['refused_by'] == 'eq. 24' and 'eta[2]' in refused['error'] and not refused['success']
    unsafe = run_task(expand(parse_spec({'duration': 0.3, 'allow_unsafe_tuning': True,
                                         'grid': {'eta[2]': [3.0]}}))[0])
    assert unsafe['error'] is None and unsafe['tuning_violations'] == 'eq. 24'
    broken = run_task(expand(parse_spec({'duration': 0.3, 'cases': [{'init_d0': [0.0] * 8}]}))[0])
    assert broken['error'].startswith('RankDeficientError') and broken['refused_by'] is None


def _table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / 'results.parquet')


@pytest.fixture(scope='module')
def local_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp('sweep')
    spec = _write(root / 'small.yaml', SMALL)
    assert main(['sweep', str(spec), '--out', str(root / 'local'), '--workers', '2']) == 0
    return spec, root / 'local'


def test_small_sweep_on_a_local_cluster(local_sweep):
    _, out = local_sweep
    table = _table(out)
    assert len(table) == 6 and table['id'].is_unique and list(table['index']) == list(range(6))
    assert (table['refused_by'] == 'eq. 24').sum() == 2 and table['worker'].nunique() == 2
    assert {'settling_time_s.x', 'estimation_error_final', 'iae_m_s', 'p_deviation_max'} <= set(table.columns)
    assert (out / 'summary.md').exists() and (out / 'figures' / 'eta_2.png').exists()


def _wait_for(path: Path, deadline_s: float = 60.0) -> None:
    deadline = time.monotonic() + deadline_s
    while not path.exists():
        assert time.monotonic() < deadline, f'{path} never appeared'
        time.sleep(0.1)


def test_existing_scheduler_gives_the_same_rows(local_sweep, tmp_path):
    spec, local = local_sweep
    file = tmp_path / 'scheduler.json'
    dask = [str(Path(sys.executable).parent / 'dask')]
    procs = [subprocess.Popen([*dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                               '--scheduler-file', str(file)], start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for(file)
        for _ in range(2):
            procs.append(subprocess.Popen([*dask, 'worker', '--scheduler-file', str(file), '--nthreads', '1',
                                           '--host', '127.0.0.1', '--no-dashboard'], start_new_session=True,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = json.loads(file.read_text())['address']
        assert address.startswith('tcp://127.0.0.1:')
        out = tmp_path / 'remote'
        assert main(['sweep', str(spec), '--out', str(out), '--scheduler', address]) == 0
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            proc.wait(timeout=30)
    a, b = (_table(p).drop(columns=list(NONDETERMINISTIC)) for p in (local, out))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.parametrize('sig', [signal.SIGKILL, signal.SIGINT])
def test_interrupted_sweep_resumes_without_loss_or_duplicates(tmp_path, sig):
    # runs of 1 s: the first part file is written after a few rows, and under load the workers must not
    # be able to finish all 24 before the signal lands (with 0.2 s runs they sometimes did)
    spec = _write(tmp_path / 'resume.yaml', {'duration': 1.0, 'grid': {'mu': {'range': [0.5, 2.0, 24]}}})
    out = tmp_path / 'out'
    proc = subprocess.Popen([*PJM, 'sweep', str(spec), '--out', str(out), '--workers', '2'], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while not list((out / 'results').glob('part-*.parquet')):
            assert time.monotonic() < deadline and proc.poll() is None, 'no part file written'
            time.sleep(0.05)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    finally:
        try:  # a SIGKILLed command leaves its own worker processes behind: end them too
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == (-9 if sig == signal.SIGKILL else 130), stderr
    first = pd.concat([pd.read_parquet(p) for p in (out / 'results').glob('part-*.parquet')])
    assert 0 < len(first) < 24
    assert main(['sweep', str(spec), '--out', str(out), '--workers', '2']) == 0
    table = _table(out)
    parts = pd.concat([pd.read_parquet(p) for p in (out / 'results').glob('part-*.parquet')])
    assert len(table) == 24 and table['id'].is_unique and len(parts) == 24
    assert set(first['id']) <= set(table['id'])
    assert set(table['id']) == {t.id for t in expand(parse_spec(yaml.safe_load(spec.read_text())))}


def test_out_folder_of_another_sweep_is_refused(local_sweep, tmp_path, capsys):
    _, out = local_sweep
    other = _write(tmp_path / 'other.yaml', {'duration': 0.5, 'grid': {'mu': [2.0]}})
    assert main(['sweep', str(other), '--out', str(out)]) == 2
    assert 'holds a different sweep' in capsys.readouterr().err


def test_tune_proposes_only_admissible_configurations(tmp_path):
    import optuna

    from pjm_sim.sweep.tune import Dim, suggest

    base = ControllerParams()
    dims = (Dim('mu', 0.5, 2.0), Dim('eta[0]', 0.1, 10.0), Dim('c1', 0.5, 1.0), Dim('c2', 0.1, 5.0),
            Dim('beta_z', 0.5, 100.0, scale=True))
    trial = optuna.trial.FixedTrial({d.key: 1.0 for d in dims})
    values = dict(suggest(trial, dims, base))
    assert values['eta[0]'] <= eta_bound(2.0, base.omega_sat, base.n_joints) and values['c2'] < values['c1']
    assert max(values['beta_z']) <= base.beta_bound[2]
    assert not ControllerParams().replace(eta=(values['eta[0]'], 0.5, 0.1), c1=values['c1'], c2=values['c2'],
                                          mu=values['mu'], beta_z=values['beta_z']).tuning_violations()


def test_tune_a_few_trials(tmp_path, capsys):
    spec = _write(tmp_path / 'tune.yaml', {
        'duration': 0.5, 'scenarios': ['regulation'],
        'held_out': {'method': 'lhs', 'n': 1, 'seed': 9, 'axes': {'goal_offset[0]': [-0.2, 0.2]}},
        'search': {'mu': {'low': 0.5, 'high': 2.0, 'log': True}, 'eta[0]': [0.1, 5.0], 'c1': [0.5, 1.0],
                   'c2': [0.1, 1.0]},
        'trials': 3, 'startup_trials': 2})
    out = tmp_path / 'tune'
    assert main(['tune', str(spec), '--out', str(out), '--workers', '2']) == 0
    trials = pd.read_parquet(out / 'trials.parquet')
    assert len(trials) == 3 and set(trials['state']) == {'complete'}
    summary = (out / 'summary.md').read_text()
    name = 'best_params.yaml' if 'has the lower mean objective' in summary else 'best_trial_not_better.yaml'
    best = ControllerParams.load(out / name)  # named by whether it beat the defaults on the held-out goals
    assert not best.tuning_violations() and 'Not enough trials to conclude: 3 completed' in summary
    assert (out / 'figures' / 'optimisation_history.png').exists()
    assert 'Held-out goals' in (out / 'summary.md').read_text() and 'held-out' in capsys.readouterr().out


def test_init_study_smoke(tmp_path):
    out = tmp_path / 'study'
    assert main(['init-study', '--size', 'smoke', '--out', str(out), '--workers', '2']) == 0
    for name in ('summary.md', 'figures/d0_map.png', 'figures/bounds.png', 'methods/results.parquet',
                 'd0_map/results.parquet', 'bounds/results.parquet'):
        assert (out / name).exists(), name
    assert len(pd.read_parquet(out / 'd0_map' / 'results.parquet')) == 9
    summary = (out / 'summary.md').read_text()
    assert 'proves nothing' in summary and '| (ii) full rank | 9 |' in summary
