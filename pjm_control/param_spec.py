"""The one parameter mechanism of the package (in the spirit of generate_parameter_library).

A :class:`ParamSpec` describes one parameter; a :class:`ParamSet` is one node's parameters, a
frozen dataclass whose fields carry their specs. Every node's set derives from it (see README,
"Parameters"); the rclpy side is :mod:`pjm_control.nodes._ros`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import yaml

from pjm_control.errors import ParameterError

__all__ = [
    'KINDS',
    'RCLPY_PARAMETERS',
    'ParamSet',
    'ParamSpec',
    'markdown_table',
    'param',
    'parse_ros_yaml',
    'read_ros_yaml',
    'specs_of',
    'to_ros_yaml',
]

KINDS = ('double', 'integer', 'bool', 'string', 'double_array', 'string_array')
RCLPY_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})
"""Parameters rclpy declares on every node itself: a parameter file may set them, no set has them."""
P = TypeVar('P', bound='ParamSet')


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
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ParameterError(unknown[0], f'unknown parameter of {cls.node_name}; known parameters are: '
                                             f'{", ".join(sorted(known))}')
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
