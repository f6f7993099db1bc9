"""Every tuning check of the stability analysis refuses its bad case, naming the bound."""

from __future__ import annotations

import pytest

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import TuningError
from pjm_control.tuning import eta_bound


def test_eq_24_bound_value():
    # ||omega_sat||^2 = 8 * 0.36 = 2.88; 2 (1 + 2.88) / 2.88
    assert eta_bound(1.0, 0.6, 8) == pytest.approx(2.0 * 3.88 / 2.88)


def test_defaults_satisfy_every_bound():
    assert ControllerParams().tuning_violations() == []


@pytest.mark.parametrize('changes, key, equation', [
    ({'eta': (3.0, 0.5, 0.1)}, 'eta[0]', '24'),
    ({'c1': 0.5, 'c2': 0.7}, 'c2', 'A12'),
    ({'c1': 0.5, 'c2': 0.5}, 'c2', 'A12'),
    ({'beta_x': (1.0, 0.75, 0.5, 0.75, 1.2)}, 'beta_x[4]', 'A10'),
    ({'beta_z': (1.0, 2.5, 5.0, 7.5, 9.0)}, 'beta_z[4]', 'A10'),
    ({'sample_time': 0.3}, 'beta_z', 'A14 (discrete form)'),
    ({'omega_0': 0.9}, 'omega_0', 'Sec. 2.2, 4'),
])
def test_violation_refused_with_its_message(changes, key, equation):
    with pytest.raises(TuningError) as info:
        ControllerParams(**changes)
    err = info.value
    assert err.key == key and err.equation == equation
    assert key in str(err) and f'eq. {equation}' in str(err) and 'allow_unsafe_tuning' in str(err)


@pytest.mark.parametrize('changes, key', [
    ({'mu': 0.0}, 'mu'), ({'xi': 1.0}, 'xi'), ({'xi': 0.0}, 'xi'), ({'eta': (0.0, 0.5, 0.1)}, 'eta[0]'),
])
def test_field_bounds_refused(changes, key):
    with pytest.raises(ValueError) as info:
        ControllerParams(**changes)
    assert str(info.value).startswith(f'{key}: value')


def test_override_runs_and_lists_the_violation():
    p = ControllerParams(eta=(3.0, 0.5, 0.1), allow_unsafe_tuning=True)
    assert [v.key for v in p.tuning_violations()] == ['eta[0]']


def test_upper_bound_is_the_home_of_every_bound():
    from pjm_control.tuning import MARGIN, upper_bound

    p = ControllerParams(mu=2.0, c1=0.9)
    assert upper_bound('eta', p) == eta_bound(2.0, p.omega_sat, p.n_joints)
    assert upper_bound('c2', p) == pytest.approx(0.9) and upper_bound('c2', p) < 0.9
    assert upper_bound('beta_x', p) == 1.06 and upper_bound('beta_z', p) == 8.16  # A10; A14 allows 200
    assert upper_bound('beta_z', p.replace(sample_time=0.3, allow_unsafe_tuning=True)) == 2.0 / 0.3 * MARGIN
    assert upper_bound('mu', p) == float('inf')

