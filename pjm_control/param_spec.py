"""The one parameter mechanism of the package (in the spirit of generate_parameter_library).

A :class:`ParamSpec` describes one parameter; a :class:`ParamSet` is one node's parameters, a
frozen dataclass whose fields carry their specs. Every node's set derives from it (see README,
"Parameters"); the rclpy side is :mod:`pjm_control.nodes.ros_adapters`. Parameter files are read and
written by :mod:`pjm_control.param_file`, whose names (the reader, the writer, the limits) this
module re-exports.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from pjm_control.errors import ParameterError
from pjm_control.param_file import (
    INT64_MAX,
    INT64_MIN,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_ITEMS,
    MAX_PATH,
    MAX_QUOTE,
    MAX_STRING,
    limits_text,
    parse_ros_yaml,
    quote,
    read_ros_yaml,
    shown_key,
    to_ros_yaml,
)

__all__ = [
    'INT64_MAX',
    'INT64_MIN',
    'KINDS',
    'MAX_DEPTH',
    'MAX_FILE_BYTES',
    'MAX_DURATION_S',
    'MAX_ITEMS',
    'MAX_PATH',
    'MAX_QUOTE',
    'MAX_STRING',
    'MIN_SAMPLE_TIME_S',
    'RCLPY_PARAMETERS',
    'ParamSet',
    'ParamSpec',
    'markdown_table',
    'limits_text',
    'param',
    'parse_ros_yaml',
    'quote',
    'read_ros_yaml',
    'specs_of',
    'to_ros_yaml',
]

KINDS = ('double', 'integer', 'bool', 'string', 'double_array', 'string_array')
RCLPY_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})
"""Parameters rclpy declares on every node itself: a parameter file may set them, no set has them."""
P = TypeVar('P', bound='ParamSet')

MIN_SAMPLE_TIME_S = 1e-4
"""Smallest sample time of the plant and the controller (10 kHz)."""
MAX_DURATION_S = 3600.0
"""Longest run, in sim time."""


@dataclass(frozen=True)
class ParamSpec:
    """Description, unit and bounds of one parameter.

    Attributes:
        kind: One of :data:`KINDS` (the ROS parameter type).
        description: One sentence for users (shown in ParameterDescriptor and the README).
        unit: SI unit, '' when dimensionless.
        low, high: Bounds on the value (each element for arrays); ``None`` means unbounded.
        low_open, high_open: Whether the bound itself is excluded.
        choices: Allowed strings for ``string`` parameters.
        length: Required array length, or ``None``.
        equation: Paper equation or table the parameter comes from.
        max_length: Longest string (each element for arrays), in characters.
    """

    kind: str
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    equation: str = ''
    max_length: int = MAX_STRING

    def bound_text(self) -> str:
        """The bound as text, e.g. ``'(0, 1)'`` or ``'> 0'``."""
        if self.choices:
            return ' | '.join(self.choices)
        if self.low is not None and self.high is not None:
            return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return ''

    def check(self, key: str, value: Any) -> Any:
        """Validate ``value`` and return it normalised (tuples for arrays).

        Raises:
            ParameterError: naming ``key``, the value (:func:`quote`) and the rule.
        """
        if self.kind.endswith('_array'):
            return self._check_array(key, value)
        if self.kind == 'double':
            if isinstance(value, bool) or not isinstance(value, float):
                raise ParameterError(key, f'expected a float, got {quote(value)}{_float_hint(value)}')
            if not math.isfinite(value):
                raise ParameterError(key, f'expected a finite float, got {value!r}')
            self._check_bounds(key, value)
        elif self.kind == 'integer':
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(key, f'expected an integer, got {quote(value)}')
            if not INT64_MIN <= value <= INT64_MAX:
                raise ParameterError(key, f'{quote(value)} is outside the int64 range of a ROS integer')
            self._check_bounds(key, value)
        elif self.kind == 'bool':
            if not isinstance(value, bool):
                raise ParameterError(key, f'expected true or false, got {quote(value)}')
        elif self.kind == 'string':
            self._check_string(key, value)
        return value

    def _check_array(self, key: str, value: Any) -> tuple[Any, ...]:
        if not isinstance(value, (list, tuple)):
            raise ParameterError(key, f'expected a list of {self.kind[:-6]} values, got {quote(value)}')
        if len(value) > MAX_ITEMS:
            raise ParameterError(key, f'expected at most {MAX_ITEMS} values, got {len(value)}')
        if self.length is not None and len(value) != self.length:
            raise ParameterError(key, f'expected {self.length} values, got {len(value)}')
        scalar = dataclasses.replace(self, kind=self.kind[:-6], length=None)
        return tuple(scalar.check(f'{key}[{i}]', v) for i, v in enumerate(value))

    def _check_string(self, key: str, value: Any) -> None:
        if not isinstance(value, str):
            raise ParameterError(key, f'expected a string, got {quote(value)}')
        if len(value) > self.max_length:
            raise ParameterError(key, f'expected at most {self.max_length} characters, got {len(value)}: '
                                      f'{quote(value)}')
        if '\0' in value:
            raise ParameterError(key, f'{quote(value)} contains a NUL character')
        if self.choices and value not in self.choices:
            raise ParameterError(key, f'{quote(value)} is not one of {", ".join(self.choices)}')

    def _check_bounds(self, key: str, value: float) -> None:
        low_bad = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        high_bad = self.high is not None and (value >= self.high if self.high_open else value > self.high)
        if low_bad or high_bad:
            eq = f' (eq. {self.equation})' if self.equation else ''
            raise ParameterError(key, f'value {value!r} is outside {self.bound_text()}{eq}')


def _float_hint(value: Any) -> str:
    """How to write ``value`` as a float, when it was meant as one: an integer, or text that
    YAML 1.1 does not read as a float (``1e9``, ``1.0e9``: the exponent needs a sign)."""
    if isinstance(value, str) and len(value) <= MAX_QUOTE:
        try:
            number = float(value)
        except ValueError:
            return ''
        return f' (YAML reads it as text; write {number!r})' if math.isfinite(number) else ''
    if isinstance(value, bool) or not isinstance(value, int) or not INT64_MIN <= value <= INT64_MAX:
        return ''
    return f' (write {float(value)!r})'


def _unknown_key(key: str, node: str, known: list[str]) -> ParameterError:
    """The error for a key no spec of ``node`` has: the closest known keys, and all of them if few."""
    score = {k: difflib.SequenceMatcher(None, key, k).ratio() for k in known}
    close = sorted((k for k in known if score[k] >= 0.4), key=lambda k: (-score[k], abs(len(k) - len(key)), k))
    close = [k for k in close[:2] if score[k] > score[close[0]] - 0.1]
    guess = f'did you mean {" or ".join(close)}? ' if close else ''
    listed = ', '.join(sorted(known))
    listed = 'see doc/parameters.md' if len(listed) > MAX_QUOTE else f'known parameters are: {listed}'
    return ParameterError(shown_key(key), f'unknown parameter of {node}; {guess}{listed}')


def param(default: Any, spec: ParamSpec) -> Any:
    """A dataclass field with a default and its :class:`ParamSpec` in the metadata."""
    return dataclasses.field(default=default, metadata={'spec': spec})


def specs_of(cls: type) -> dict[str, ParamSpec]:
    """Field name -> spec of a parameter set (a :class:`ParamSet` subclass)."""
    return {f.name: f.metadata['spec'] for f in dataclasses.fields(cls) if 'spec' in f.metadata}


@dataclass(frozen=True)
class ParamSet:
    """Base of every parameter set: a frozen dataclass whose fields are :func:`param` fields.

    Construction checks each field against its spec (arrays become tuples), then
    :meth:`validate` checks the rules between fields. Subclasses set :attr:`node_name`.

    Attributes:
        node_name: The ROS node whose parameters these are (its section in a parameter file).
    """

    node_name: ClassVar[str] = ''

    def __post_init__(self) -> None:
        for name, spec in specs_of(type(self)).items():
            object.__setattr__(self, name, spec.check(name, getattr(self, name)))
        self.validate()

    def validate(self) -> None:
        """Rules between fields; the base has none.

        Raises:
            ParameterError: naming the offending key.
        """

    @classmethod
    def from_dict(cls: type[P], data: Mapping[str, Any], *, base: P | None = None) -> P:
        """Validated parameters from a ``ros__parameters`` mapping, over the defaults or ``base``.

        Raises:
            ParameterError: an unknown key (with the known ones), a wrong type or an out-of-range value.
        """
        known = specs_of(cls)
        unknown = sorted((k for k in data if k not in known), key=str)
        if unknown:
            raise _unknown_key(str(unknown[0]), cls.node_name, list(known))
        values = {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items()}
        if base is None:
            return cls(**values)
        return dataclasses.replace(base, **values)

    def to_dict(self) -> dict[str, Any]:
        """The ``ros__parameters`` mapping (arrays as lists)."""
        return {name: (list(v) if isinstance(v, tuple) else v)
                for name, v in ((n, getattr(self, n)) for n in specs_of(type(self)))}

    def replace(self: P, **changes: Any) -> P:
        """A validated copy with some values changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def load(cls: type[P], path: str | Path, *, node: str | None = None) -> P:
        """The ``node`` section (default :attr:`node_name`) of a ROS 2 parameter file over the
        defaults; a ``/**`` section is merged first and rclpy's own parameters are ignored."""
        sections = read_ros_yaml(path)
        merged: dict[str, Any] = {**sections.get('**', {}), **sections.get(node or cls.node_name, {})}
        return cls.from_dict({k: v for k, v in merged.items() if k not in RCLPY_PARAMETERS})

    def dump(self, *, node: str | None = None) -> str:
        """This snapshot as a ROS 2 parameter file (loadable with ``--params-file``)."""
        return to_ros_yaml({node or self.node_name: self.to_dict()})


def markdown_table(cls: type[ParamSet]) -> str:
    """A Markdown table of a parameter set: name, default, unit, bound, equation, description."""
    rows = ['| parameter | default | unit | bound | eq. | description |', '|---|---|---|---|---|---|']
    defaults = cls()
    for name, spec in specs_of(cls).items():
        value = getattr(defaults, name)
        shown = '[' + ', '.join(map(str, value)) + ']' if isinstance(value, tuple) else repr(value)
        rows.append(f'| `{name}` | `{shown}` | {spec.unit} | {spec.bound_text().replace("|", "/")} | '
                    f'{spec.equation} | {spec.description} |')
    return '\n'.join(rows)
