"""The parameter mechanism: a ParamSet validates on construction and round-trips its YAML."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import pytest

from pjm_control.errors import ParameterError
from pjm_control.param_spec import (
    MAX_ITEMS,
    MAX_QUOTE,
    MAX_STRING,
    ParamSet,
    ParamSpec,
    markdown_table,
    param,
    parse_ros_yaml,
    quote,
    specs_of,
)


@dataclass(frozen=True)
class Demo(ParamSet):
    """A small set with one cross-field rule."""

    node_name: ClassVar[str] = 'demo'

    gain: float = param(1.0, ParamSpec('double', 'A gain', '1/s', low=0.0, low_open=True))
    limits: tuple[float, ...] = param((0.0, 1.0), ParamSpec('double_array', 'low, high', 'm', length=2))
    mode: str = param('a', ParamSpec('string', 'The mode', choices=('a', 'b')))

    def validate(self) -> None:
        if not self.limits[0] < self.limits[1]:
            raise ParameterError('limits', 'need low < high')


def test_fields_are_checked_and_normalised_on_construction():
    assert Demo(limits=[0.0, 2.0]).limits == (0.0, 2.0)
    with pytest.raises(ParameterError, match=r'^gain: expected a float, got 1 \(write 1.0\)'):
        Demo(gain=1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match='^limits: need low < high'):
        Demo(limits=(1.0, 0.0))
    with pytest.raises(ParameterError) as info:
        Demo().replace(mode='c')
    assert info.value.key == 'mode' and info.value.reason.endswith('is not one of a, b')


def test_from_dict_refuses_unknown_keys_and_layers_over_a_base():
    base = Demo(gain=2.0)
    assert Demo.from_dict({'mode': 'b'}, base=base) == Demo(gain=2.0, mode='b')
    with pytest.raises(ParameterError) as info:
        Demo.from_dict({'gian': 1.0})
    assert info.value.key == 'gian' and 'unknown parameter of demo' in str(info.value)
    assert 'gain, limits, mode' in str(info.value)


@pytest.mark.parametrize(('typo', 'guess'), [('mew', 'did you mean mu or omega_0?'), ('etta', 'did you mean eta?'),
                                           ('xyzzy', None)])
def test_a_typo_gets_the_closest_keys(typo, guess):
    from pjm_control.controller_params import ControllerParams

    with pytest.raises(ParameterError) as info:
        ControllerParams.from_dict({typo: 1.0})
    assert info.value.key == typo and 'see doc/parameters.md' in str(info.value)
    if guess:
        assert guess in str(info.value)
    else:
        assert 'did you mean' not in str(info.value)
    with pytest.raises(ParameterError, match='did you mean gain\\? known parameters are: gain, limits, mode'):
        Demo.from_dict({'gian': 1.0})


def test_dump_and_load_round_trip_in_the_node_section(tmp_path):
    demo = Demo(gain=0.5, limits=(-1.0, 1.0), mode='b')
    assert list(parse_ros_yaml(demo.dump())) == ['demo']
    path = tmp_path / 'demo.yaml'
    path.write_text(demo.dump() + '/**:\n  ros__parameters:\n    use_sim_time: true\n')
    assert Demo.load(path) == demo  # rclpy's own use_sim_time is ignored
    assert Demo.load(path, node='other') == Demo()


def test_markdown_table_has_a_row_per_spec():
    table = markdown_table(Demo).splitlines()
    assert len(table) == 2 + len(specs_of(Demo))
    assert table[2] == '| `gain` | `1.0` | 1/s | > 0 |  | A gain |'


def test_values_are_bounded_and_quoted_short():
    with pytest.raises(ParameterError, match='outside the int64 range') as info:
        ParamSpec('integer', 'seed').check('seed', 2 ** 70)
    assert 'an integer of 71 bits' in str(info.value)
    with pytest.raises(ParameterError, match=f'at most {MAX_STRING} characters') as info:
        ParamSpec('string', 'frame').check('frame', 'f' * 10_000)
    assert len(str(info.value)) < 2 * MAX_QUOTE
    with pytest.raises(ParameterError, match=f'at most {MAX_ITEMS} values'):
        ParamSpec('double_array', 'q').check('q', [0.0] * (MAX_ITEMS + 1))
    with pytest.raises(ParameterError, match=r'expected a float, got an integer of \d+ bits$'):
        ParamSpec('double', 'mu').check('mu', 10 ** 400)
    assert quote('x' * 500).endswith('... (502 characters)') and len(quote('x' * 500)) < MAX_QUOTE + 30
