"""ROS 2 parameter files: the hardened reader and the writer, with the limits every file and value obey.

:func:`read_ros_yaml` reads a parameter file that may come from anywhere (a user, a sweep spec, a
bag's metadata through :func:`parse_ros_yaml`) and refuses, in one line naming the file and line,
what :func:`limits_text` rules out; :func:`to_ros_yaml` writes one that rcl reads back. The
parameter mechanism (:mod:`pjm_control.param_spec`) checks the values.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from pjm_control.errors import ParameterError

__all__ = [
    'INT64_MAX',
    'INT64_MIN',
    'MAX_DEPTH',
    'MAX_FILE_BYTES',
    'MAX_ITEMS',
    'MAX_PATH',
    'MAX_QUOTE',
    'MAX_STRING',
    'limits_text',
    'load_limited_yaml',
    'parse_ros_yaml',
    'quote',
    'read_ros_yaml',
    'read_yaml_document',
    'shown_key',
    'to_ros_yaml',
]

# Limits on every parameter file and value (README, "Parameters"; :func:`limits_text`).
MAX_FILE_BYTES = 256 * 1024
"""Largest parameter file read; this package's own files are a few kB."""
MAX_DEPTH = 16
"""Deepest nesting of mappings and sequences in a parameter file."""
MAX_STRING = 256
"""Longest string value, and longest key, in characters (paths: :data:`MAX_PATH`)."""
MAX_PATH = 4096
"""Longest path-valued string (PATH_MAX on Linux)."""
MAX_ITEMS = 1000
"""Most entries of an array parameter."""
INT64_MIN, INT64_MAX = -2 ** 63, 2 ** 63 - 1
"""Range of a ROS integer parameter (int64)."""
MAX_QUOTE = 100
"""Most characters of an offending value quoted in an error message."""


def quote(value: Any) -> str:
    """``repr(value)`` clipped to :data:`MAX_QUOTE` characters, safe for huge integers."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f'an integer of {value.bit_length()} bits'
    text = repr(value)
    return text if len(text) <= MAX_QUOTE else f'{text[:MAX_QUOTE]}... ({len(text)} characters)'


def shown_key(name: str) -> str:
    """A key as it is when short, else quoted and clipped (:func:`quote`)."""
    return name if len(name) <= MAX_QUOTE else quote(name)


def limits_text() -> str:
    """The limits every parameter file and value obey, as one README paragraph."""
    return (f'Every parameter file `pjm run --params` reads is a regular UTF-8 file of at most '
            f'{MAX_FILE_BYTES // 1024} KiB, nested at most {MAX_DEPTH} deep, without anchors or aliases '
            f'(`&`, `*`), duplicate keys or non-string keys; every string is at most {MAX_STRING} '
            f'characters (paths {MAX_PATH}) without NUL, every array at most {MAX_ITEMS} entries, every '
            f'integer within int64 and every float finite (the nodes check the value limits too). Errors '
            f'quote at most {MAX_QUOTE} characters of a value.')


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

    The file must obey :func:`limits_text`: a regular file (no FIFO, device or directory: it is
    opened without blocking and checked before reading), at most :data:`MAX_FILE_BYTES`, UTF-8.

    Raises:
        ParameterError: one line naming the file (and line) and the rule.
    """
    return parse_ros_yaml(_read_text(Path(path)), source=str(path))


def _read_text(path: Path) -> str:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise ParameterError(None, f'cannot read parameter file {path}: {exc.strerror}') from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ParameterError(None, f'{path}: not a regular file (a directory, FIFO or device); '
                                       f'give a YAML parameter file')
        data = os.read(fd, MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ParameterError(None, f'cannot read parameter file {path}: {exc.strerror}') from None
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise ParameterError(None, f'{path}: larger than {MAX_FILE_BYTES // 1024} KiB, the limit of a '
                                   f'parameter file')
    if data.startswith((b'\xff\xfe', b'\xfe\xff')):
        raise ParameterError(None, f'{path}: UTF-16 or UTF-32 text (byte-order mark); save it as UTF-8')
    if b'\0' in data:
        line = data[:data.index(b'\0')].count(b'\n') + 1
        raise ParameterError(None, f'{path}:{line}: a NUL byte: a binary file, not YAML text')
    try:
        return data.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b'\n') + 1
        raise ParameterError(None, f'{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}); '
                                   f'save it as UTF-8') from None


class _LimitedLoader(yaml.SafeLoader):
    """SafeLoader that refuses what :func:`limits_text` rules out, at the offending line: anchors
    and aliases (never expanded), nesting deeper than :data:`MAX_DEPTH`, duplicate, non-string or
    over-long keys, and integers outside int64 (before converting their digits)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.depth = 0

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node | None:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, 'anchor', None) is not None:
            raise _refusal(event.start_mark, 'anchors and aliases (&, *) are not allowed in parameter files')
        if self.depth >= MAX_DEPTH:
            raise _refusal(event.start_mark, f'nested deeper than {MAX_DEPTH} levels')
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        first: dict[str, int] = {}
        for key_node, _ in node.value:
            mark = key_node.start_mark
            if not isinstance(key_node, yaml.ScalarNode):
                raise _refusal(mark, f'a {key_node.id} as a key; keys are parameter or node names')
            if key_node.tag != 'tag:yaml.org,2002:str':
                raise _refusal(mark, f'key {quote(key_node.value)} is not a string; keys are parameter or '
                                     f'node names (quote it if it is one)')
            key = key_node.value
            if len(key) > MAX_STRING:
                raise _refusal(mark, f'key of {len(key)} characters, more than {MAX_STRING}: {quote(key)}')
            if key in first:
                raise _refusal(mark, f'duplicate key {quote(key)} (first on line {first[key]}); give each '
                                     f'key once')
            first[key] = mark.line + 1
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        digits = len(node.value.lstrip('+-0').replace('_', ''))
        value = super().construct_yaml_int(node) if digits <= 40 else None
        if value is None or not INT64_MIN <= value <= INT64_MAX:
            raise _refusal(node.start_mark, f'integer {quote(node.value)} is outside int64, the range of a '
                                            f'ROS integer (write a float, e.g. 1.0e30, if one is meant)')
        return value


_LimitedLoader.add_constructor('tag:yaml.org,2002:int', _LimitedLoader.construct_yaml_int)


class _Refused(yaml.MarkedYAMLError):
    """Valid YAML that a parameter file must not contain (:func:`limits_text`)."""


def _refusal(mark: yaml.Mark, problem: str) -> _Refused:
    return _Refused(problem=problem, problem_mark=mark)


def read_yaml_document(path: str | Path) -> Any:
    """The YAML document of any file read under the limits of :func:`limits_text` (the reader of
    parameter files without the ``ros__parameters`` layout: sweep and tuning specs use it).

    Raises:
        ParameterError: one line naming the file (and line) and the rule.
    """
    return load_limited_yaml(_read_text(Path(path)), source=str(path))


def load_limited_yaml(text: str, *, source: str = '<text>') -> Any:
    """YAML text parsed with the limits of :func:`limits_text` (the caller bounds its size).

    Raises:
        ParameterError: one line naming ``source`` (and line) and the rule.
    """
    try:
        return yaml.load(text, Loader=_LimitedLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{source}:{mark.line + 1}:{mark.column + 1}' if mark is not None else source
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        kind = '' if isinstance(exc, _Refused) else 'not valid YAML: '
        raise ParameterError(None, f'{where}: {kind}{problem[:2 * MAX_QUOTE]}') from None


def parse_ros_yaml(text: str, *, source: str = '<text>') -> dict[str, dict[str, Any]]:
    """Every node section of ROS 2 parameter YAML text (see :func:`read_ros_yaml`), read with the
    limits of :func:`limits_text` (the caller bounds the text's size)."""
    path = source
    doc = load_limited_yaml(text, source=source)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ParameterError(None, f'{path}: expected a mapping of node names to ros__parameters')
    out: dict[str, dict[str, Any]] = {}
    for node, section in doc.items():
        if not isinstance(section, dict) or set(section) != {'ros__parameters'} \
                or not isinstance(section['ros__parameters'], dict):
            raise ParameterError(shown_key(node), f'{path}: expected "<node>: ros__parameters: {{...}}"')
        out[node.lstrip('/')] = section['ros__parameters']
    return out
