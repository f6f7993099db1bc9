"""Declarative parameters: one place for description, unit, bounds and validation.

In the spirit of generate_parameter_library: each parameter is a :class:`ParamSpec`; a parameter
set is a frozen dataclass whose fields carry the specs; values are checked on construction, and a
set loads from and saves to a ROS 2 parameter YAML (``<node>: ros__parameters: {...}``). ROS
itself refuses an integer for a double parameter, so the loader does too: write ``1.0``, not ``1``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml

from pjm_control.errors import ParameterError

__all__ = [
    'KINDS',
    'ParamSpec',
    'from_mapping',
    'load_ros_yaml',
    'markdown_table',
    'param',
    'parse_ros_yaml',
    'read_ros_yaml',
    'specs_of',
    'to_mapping',
    'to_ros_yaml',
]

KINDS = ('double', 'integer', 'bool', 'string', 'double_array', 'string_array')
T = TypeVar('T')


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
            ParameterError: naming ``key``, the value and the rule.
        """
        if self.kind.endswith('_array'):
            if not isinstance(value, (list, tuple)):
                raise ParameterError(key, f'expected a list of {self.kind[:-6]} values, got {value!r}')
            if self.length is not None and len(value) != self.length:
                raise ParameterError(key, f'expected {self.length} values, got {len(value)}')
            scalar = ParamSpec(self.kind[:-6], self.description, self.unit, self.low, self.high,
                               self.low_open, self.high_open, self.choices)
            return tuple(scalar.check(f'{key}[{i}]', v) for i, v in enumerate(value))
        if self.kind == 'double':
            if isinstance(value, bool) or not isinstance(value, float):
                hint = f' (write {float(value)!r})' if isinstance(value, int) and not isinstance(value, bool) else ''
                raise ParameterError(key, f'expected a float, got {value!r}{hint}')
            if not math.isfinite(value):
                raise ParameterError(key, f'expected a finite float, got {value!r}')
            self._check_bounds(key, value)
        elif self.kind == 'integer':
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(key, f'expected an integer, got {value!r}')
            self._check_bounds(key, value)
        elif self.kind == 'bool':
            if not isinstance(value, bool):
                raise ParameterError(key, f'expected true or false, got {value!r}')
        elif self.kind == 'string':
            if not isinstance(value, str):
                raise ParameterError(key, f'expected a string, got {value!r}')
            if self.choices and value not in self.choices:
                raise ParameterError(key, f'{value!r} is not one of {", ".join(self.choices)}')
        return value

    def _check_bounds(self, key: str, value: float) -> None:
        low_bad = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        high_bad = self.high is not None and (value >= self.high if self.high_open else value > self.high)
        if low_bad or high_bad:
            eq = f' (eq. {self.equation})' if self.equation else ''
            raise ParameterError(key, f'value {value!r} is outside {self.bound_text()}{eq}')


def param(default: Any, spec: ParamSpec) -> Any:
    """A dataclass field with a default and its :class:`ParamSpec` in the metadata."""
    return dataclasses.field(default=default, metadata={'spec': spec})


def specs_of(cls: type) -> dict[str, ParamSpec]:
    """Field name -> spec of a parameter dataclass."""
    return {f.name: f.metadata['spec'] for f in dataclasses.fields(cls) if 'spec' in f.metadata}


def check_fields(obj: object) -> None:
    """Validate every field of a parameter dataclass instance against its spec (in place)."""
    for name, spec in specs_of(type(obj)).items():
        object.__setattr__(obj, name, spec.check(name, getattr(obj, name)))


def from_mapping(cls: type[T], data: Mapping[str, Any], *, base: T | None = None) -> T:
    """Build ``cls`` from ``data`` over the defaults (or over ``base``).

    Raises:
        ParameterError: an unknown key (with the known ones), a wrong type or an out-of-range value.
    """
    known = specs_of(cls)
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ParameterError(unknown[0], f'unknown parameter; known parameters are: {", ".join(sorted(known))}')
    values = {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items()}
    if base is None:
        return cls(**values)
    return dataclasses.replace(base, **values)


def to_mapping(obj: object) -> dict[str, Any]:
    """Field name -> value, arrays as lists (ROS parameter YAML shape)."""
    return {name: (list(v) if isinstance(v, tuple) else v)
            for name, v in ((n, getattr(obj, n)) for n in specs_of(type(obj)))}


def to_ros_yaml(sections: Mapping[str, Mapping[str, Any]]) -> str:
    """A ROS 2 parameter file: ``{node: {ros__parameters: params}}`` for each node.

    Empty arrays are left out: rcl's YAML parser cannot type an empty sequence, and an omitted
    parameter keeps its (empty) default.
    """
    doc = {node: {'ros__parameters': {k: v for k, v in params.items() if v != []}}
           for node, params in sections.items()}
    return yaml.dump(doc, Dumper=_RosDumper, sort_keys=False, default_flow_style=None)


# Words that YAML 1.1 (and rcl's parser) reads as booleans: quote them when they are strings,
# e.g. the joint axis 'y'.
_BOOLISH = frozenset({'y', 'n', 'yes', 'no', 'on', 'off', 'true', 'false'})


class _RosDumper(yaml.SafeDumper):
    """SafeDumper that quotes strings a ROS parameter parser would take for booleans."""


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
    style = "'" if value.lower() in _BOOLISH else None
    return dumper.represent_scalar('tag:yaml.org,2002:str', value, style=style)


_RosDumper.add_representer(str, _represent_str)


def read_ros_yaml(path: str | Path) -> dict[str, dict[str, Any]]:
    """Every node section of a ROS 2 parameter file: node name -> parameters.

    Raises:
        ParameterError: unreadable file or not the ``<node>: ros__parameters:`` shape.
    """
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParameterError(None, f'cannot read parameter file {path}: {exc}') from exc
    return parse_ros_yaml(text, source=str(path))


def parse_ros_yaml(text: str, *, source: str = '<text>') -> dict[str, dict[str, Any]]:
    """Every node section of ROS 2 parameter YAML text (see :func:`read_ros_yaml`)."""
    path = source
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{path}:{mark.line + 1}:{mark.column + 1}' if mark is not None else path
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ParameterError(None, f'{where}: not valid YAML: {problem}') from exc
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ParameterError(None, f'{path}: expected a mapping of node names to ros__parameters')
    out: dict[str, dict[str, Any]] = {}
    for node, section in doc.items():
        if not isinstance(section, dict) or set(section) != {'ros__parameters'} \
                or not isinstance(section['ros__parameters'], dict):
            raise ParameterError(str(node), f'{path}: expected "{node}: ros__parameters: {{...}}"')
        out[str(node).lstrip('/')] = section['ros__parameters']
    return out


def load_ros_yaml(path: str | Path, node: str) -> dict[str, Any]:
    """Parameters of ``node`` in a ROS 2 parameter file (``/**`` wildcard sections merged first)."""
    sections = read_ros_yaml(path)
    merged: dict[str, Any] = dict(sections.get('**', {}))
    merged.update(sections.get(node, {}))
    return merged


def markdown_table(cls: type) -> str:
    """A Markdown table of a parameter dataclass: name, default, unit, bound, equation, description."""
    rows = ['| parameter | default | unit | bound | eq. | description |', '|---|---|---|---|---|---|']
    defaults = cls()
    for name, spec in specs_of(cls).items():
        value = getattr(defaults, name)
        shown = '[' + ', '.join(map(str, value)) + ']' if isinstance(value, tuple) else repr(value)
        rows.append(f'| `{name}` | `{shown}` | {spec.unit} | {spec.bound_text().replace("|", "/")} | '
                    f'{spec.equation} | {spec.description} |')
    return '\n'.join(rows)
