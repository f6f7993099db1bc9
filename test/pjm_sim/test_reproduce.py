"""`pjm run` precedence (defaults < --params < typed flags) and reproduction from a run's params.yaml."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_run import run_with_params
from pjm_sim.cli import main
from pjm_sim.engines import INIT_CHOICES
from pjm_sim.recording import read_bag
from pjm_sim.run_config import RunConfig

# disturbance_time inside a 0.3 s run, so that the disturbance scenario moves its goal too
SHORT = 'pjm_reference:\n  ros__parameters:\n    disturbance_time: 0.1\n'
VOLATILE = ('wall_time_s', 'real_time_factor')


def _report(out: Path) -> dict[str, object]:
    report = json.loads((out / 'report.json').read_text())
    for key in VOLATILE:
        report.pop(key)
    return report


def _first_run(tmp_path: Path, scenario: str, init: str, engine: str) -> Path:
    base = tmp_path / 'short.yaml'
    base.write_text(SHORT)
    out = tmp_path / 'first'
    seed = ['--seed', '7'] if init == 'random' else []
    assert main(['run', scenario, '--engine', engine, '--init', init, *seed, '--duration', '0.3',
                 '--params', str(base), '--out', str(out)]) == 0
    return out


CASES = [(s, i, 'core') for s in ('regulation', 'disturbance', 'circle') for i in INIT_CHOICES]
CASES += [('circle', 'true', 'ros'), ('disturbance', 'random', 'ros')]


@pytest.mark.parametrize('scenario, init, engine', CASES)
def test_params_yaml_reproduces_the_report(tmp_path, report_json_only, scenario, init, engine):
    first = _first_run(tmp_path, scenario, init, engine)
    again = tmp_path / 'again'
    assert main(['run', scenario, '--engine', engine, '--params', str(first / 'params.yaml'),
                 '--out', str(again)]) == 0
    assert _report(again) == _report(first)
    assert _report(first)['init'] == init


def test_file_init_method_is_not_overridden_by_an_untyped_flag(tmp_path, report_json_only):
    text = 'pjm_controller:\n  ros__parameters:\n    init_method: zero\n    init_seed: 4\n'
    code, out = run_with_params(tmp_path, text, '--duration', '0.1')
    assert code == 0
    config = RunConfig.load(out / 'params.yaml')
    assert (config.controller.init_method, config.controller.init_seed) == ('zero', 4)
    assert _report(out)['init'] == 'zero'
    code, typed = run_with_params(tmp_path, text, '--duration', '0.1', '--init', 'random', '--seed', '9',
                                  out='typed')
    assert code == 0
    config = RunConfig.load(typed / 'params.yaml')
    assert (config.controller.init_method, config.controller.init_seed) == ('random', 9)


def test_init_method_matrix_from_a_file(tmp_path, report_json_only):
    matrix = [1.0 if c == r else 0.01 for r in range(3) for c in range(8)]
    code, out = run_with_params(tmp_path, 'pjm_controller:\n  ros__parameters:\n    init_method: matrix\n'
                                          f'    init_matrix: {matrix}\n', '--duration', '0.1')
    assert code == 0
    assert _report(out)['init'] == 'matrix'
    J_hat0 = read_bag(out / 'bag')['/pjm/jacobian'].arrays['data'][0]
    assert J_hat0.reshape(-1).tolist() == matrix


def test_scenario_of_the_file_against_the_positional_one(tmp_path, capsys):
    code, out = run_with_params(tmp_path, 'pjm_reference:\n  ros__parameters:\n    scenario: regulation\n',
                                scenario='circle')
    assert code == 2
    err = capsys.readouterr().err
    assert "'regulation'" in err and "'circle'" in err and err.count('\n') == 1 and not out.exists()
    code, out = run_with_params(tmp_path, 'pjm_reference:\n  ros__parameters:\n    scenario: spiral\n')
    assert code == 2
    assert "scenario: 'spiral' is not one of regulation" in capsys.readouterr().err and not out.exists()


def test_duration_flag_overrides_the_file(tmp_path, report_json_only):
    code, out = run_with_params(tmp_path, 'pjm_reference:\n  ros__parameters:\n    duration: 0.5\n',
                                '--duration', '0.2')
    assert code == 0
    assert RunConfig.load(out / 'params.yaml').scenario.duration == 0.2
