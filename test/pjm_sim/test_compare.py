"""``pjm compare``: the spec expands robot by robot, the table says what the rows say (issue 21)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pjm_control.estimators import ESTIMATORS
from pjm_sim.extras import sweep_extra_hint

if (_MISSING := sweep_extra_hint('test_compare.py')) is not None:
    pytest.skip(_MISSING, allow_module_level=True)
import pandas as pd  # only once the sweep extra is known to be there

from pjm_sim.sweep.compare import TABLE_COLUMNS, build_table, load_compare, markdown_table, panels
from pjm_sim.sweep.spec import SpecError

SPEC = Path(__file__).resolve().parents[2] / 'config' / 'sweeps' / 'estimators.yaml'


def test_the_shipped_spec_is_every_estimator_on_every_robot_scenario_and_excitation() -> None:
    name, tasks = load_compare(SPEC)
    assert name == 'estimators' and len(tasks) == 3 * 3 * 10
    assert len({t.id for t in tasks}) == len(tasks) and [t.index for t in tasks] == list(range(len(tasks)))
    combos = {(dict(t.tags)['robot'], t.scenario, dict(t.assignments)['estimator'], dict(t.assignments)['excitation'])
              for t in tasks}
    assert combos >= {(r, s, e, x) for r in ('youbot', 'iiwa', 'panda') for s in ('identify', 'regulation', 'circle')
                      for e in ESTIMATORS for x in ('none', 'nullspace')}
    assert all(t.keep_bag for t in tasks)
    iiwa = next(t for t in tasks if dict(t.tags)['robot'] == 'iiwa')
    assert iiwa.base['pjm_sim']['urdf_path'] == 'kuka_iiwa/model.urdf'
    assert panels(tasks)['pjm eta_z 0.5726 + exc'] == ('estimator=pjm, eta[2]=0.5726', 'nullspace')


def test_the_realistic_spec_merges_each_arm_with_its_plant_overlay() -> None:
    name, tasks = load_compare(SPEC.with_name('estimators_realistic.yaml'))
    assert name == 'estimators-realistic' and len(tasks) == 6 * 2 * 4
    bases = {dict(t.tags)['robot']: t.base for t in tasks}
    iiwa = bases['iiwa-realistic']['pjm_sim']
    assert iiwa['urdf_path'] == 'kuka_iiwa/model.urdf' and len(iiwa['joint_acceleration_limits']) == 7
    assert 'joint_acceleration_limits' not in bases['iiwa']['pjm_sim']
    assert bases['youbot-realistic']['pjm_sim']['measurement_delay_steps'] == 1 and bases['youbot'] == {}
    assert all(dict(t.assignments)['unexcited_twin'] is True for t in tasks)


@pytest.mark.parametrize(('text', 'key'), [
    ('robots: {youbot: [missing.yaml]}\n', 'base[0]'),
    ('scenarios: [identify]\n', 'robots'),
    ('robots: {youbot: ""}\nbase: x.yaml\n', 'base'),
    ('robots: {youbot: ""}\ncases: [{estimator: newton}]\n', 'estimator'),
])
def test_a_bad_compare_spec_is_refused_in_one_line(tmp_path: Path, text: str, key: str) -> None:
    spec = tmp_path / 'bad.yaml'
    spec.write_text(text)
    with pytest.raises(SpecError) as info:
        load_compare(spec)
    assert key in str(info.value) and '\n' not in str(info.value)


def _results() -> pd.DataFrame:
    row = {'robot': 'youbot', 'scenario': 'regulation', 'case': 'rls', 'error': None,
           'estimation_error_final': 0.5, 'relative_estimation_error_final': 0.3,
           'estimation_error_first_below_0_16_s': None, 'estimation_error_first_below_0_143_s': None,
           'held_out_prediction_error.relative': 0.1, 'excitation_eigenvalue_min.median': 0.0,
           'saturated_fraction': 0.0}
    row.update({f'settling_time_s.{a}': v for a, v in zip('xyz', (5.0, 5.2, 0.4))})
    row.update({f'final_abs_error_m.{a}': v for a, v in zip('xyz', (1e-8, -3e-8, 2e-9))})
    row.update({f'rms_error_while_exciting_m.{a}': None for a in 'xyz'})
    unsettled = dict(row, case='pjm', **{'settling_time_s.z': None})
    row.update({'id': 'a', 'excitation_deviation.rms_m': {'x': 1e-4, 'y': 3e-4, 'z': 2e-4},
                'excitation_deviation.peak_m': {'x': 1e-3, 'y': None, 'z': 2e-3}})
    return pd.DataFrame([row, dict(unsettled, id='b')])


def test_the_table_takes_the_worst_axis_and_marks_what_never_happened() -> None:
    series = pd.DataFrame({'id': ['a'] * 3 + ['b'], 't': [1.9, 2.0, 2.1, 0.0],
                           'estimation_error': [0.4, 0.3, 0.2, 0.9]})
    table = build_table(_results(), series)
    assert list(table.columns) == ['robot', 'scenario', 'case', *TABLE_COLUMNS, 'error']
    assert table.loc[0, 'estimation_error_at_2_s'] == 0.3 and table.loc[1, 'estimation_error_at_2_s'] == 0.9
    assert table.loc[0, 'excitation_deviation_rms_max_m'] == 3e-4  # the worst axis
    assert np.isnan(table.loc[0, 'excitation_deviation_peak_max_m'])  # an axis unknown: no max
    assert np.isnan(table.loc[1, 'excitation_deviation_rms_max_m'])  # no twin
    assert table.loc[0, 'settling_max_s'] == 5.2 and np.isnan(table.loc[1, 'settling_max_s'])
    assert table.loc[0, 'final_error_max_m'] == 1e-8
    assert np.isnan(table.loc[0, 'rms_error_while_exciting_norm_m'])
    text = markdown_table(table, command='pjm compare x.yaml')
    assert '(2 runs)' in text and '`pjm compare x.yaml`' in text
    body = [line for line in text.splitlines() if line.startswith('| youbot')]
    assert len(body) == 2 and all(line.count('|') == len(TABLE_COLUMNS) + 4 for line in body)
    assert '| 5.2 |' in body[0] and '| - |' in body[1]
