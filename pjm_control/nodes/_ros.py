"""rclpy helpers shared by every pjm node (the controller's and the simulator's).

* Parameters: each field of a parameter dataclass (:mod:`pjm_control.parameters`) is declared
  from its :class:`ParamSpec` with a ``ParameterDescriptor`` (description with unit and
  equation, a range when both bounds exist, the remaining rules as ``additional_constraints``),
  and read back as ONE validated, immutable snapshot. Any error -- a wrong type in a params
  file, an out-of-range value, an unknown key -- becomes a :class:`ParameterError` naming the key.
* QoS: reliable publishers; best-effort state subscriptions (they also match a best-effort
  driver); reliable command/reference subscriptions.
* Messages from numpy, with the ``Float64MultiArray`` layout of
  :mod:`pjm_control.interface` (vector: ``('joints', n, n)``; matrix:
  ``('rows', r, r*c), ('cols', c, c)``, row-major), so that the rclpy nodes and the ROS-free
  engine record the same messages.
* :func:`run_node`: the Jazzy ``main()`` of every node.

This module imports only rclpy, messages, numpy and :mod:`pjm_control` (never :mod:`pjm_sim`).
"""

from __future__ import annotations

import array
import signal
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    ParameterException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from pjm_control.errors import ParameterError
from pjm_control.parameters import ParamSpec, specs_of

__all__ = [
    'COMMAND_QOS',
    'PUBLISH_QOS',
    'RECORD_BEST_EFFORT_QOS',
    'RECORD_QOS',
    'RELIABLE_STATE_QOS',
    'STATE_QOS',
    'check_changes',
    'declare_snapshot',
    'descriptor_of',
    'float_array',
    'matrix_layout',
    'matrix_msg',
    'overrides_of',
    'run_node',
    'stamp_msg',
    'stamp_ns',
    'steady_clock',
    'vector_layout',
    'vector_msg',
]

NS_PER_S = 1_000_000_000


def _qos(depth: int, reliability: ReliabilityPolicy) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)


PUBLISH_QOS = _qos(100, ReliabilityPolicy.RELIABLE)
"""Every publisher: reliable, volatile, keep-last 100."""
STATE_QOS = _qos(100, ReliabilityPolicy.BEST_EFFORT)
"""State subscriptions (/joint_states, /ee_pose): best effort, matches any driver."""
RELIABLE_STATE_QOS = _qos(100, ReliabilityPolicy.RELIABLE)
"""State subscriptions where nothing may be lost (the in-process graph)."""
COMMAND_QOS = _qos(100, ReliabilityPolicy.RELIABLE)
"""Command and reference subscriptions: reliable."""
RECORD_QOS = _qos(1000, ReliabilityPolicy.RELIABLE)
"""Recorder subscriptions: reliable, deep."""
RECORD_BEST_EFFORT_QOS = _qos(1000, ReliabilityPolicy.BEST_EFFORT)
"""Recorder state subscriptions that must match a best-effort driver."""

_TYPES = {
    'double': Parameter.Type.DOUBLE,
    'integer': Parameter.Type.INTEGER,
    'bool': Parameter.Type.BOOL,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}
# Parameters every rclpy node declares itself, and per-topic QoS overrides.
_BUILTIN = frozenset({'use_sim_time', 'start_type_description_service'})


def steady_clock() -> Clock:
    """A wall (steady) clock for timers that must not follow /clock."""
    return Clock(clock_type=ClockType.STEADY_TIME)


# --------------------------------------------------------------------------- parameters

def descriptor_of(name: str, spec: ParamSpec, *, read_only: bool = False) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of one spec."""
    text = spec.description
    if spec.unit:
        text += f' [{spec.unit}]'
    if spec.equation:
        text += f' (eq. {spec.equation})'
    constraints = []
    scalar = not spec.kind.endswith('_array')
    bounded = spec.low is not None and spec.high is not None
    bound = spec.bound_text()
    if spec.choices:
        constraints.append(f'one of: {bound}')
    elif bound and (not scalar or not bounded or spec.low_open or spec.high_open):
        constraints.append(('each value ' if not scalar else 'value ') + bound)
    if spec.length is not None:
        constraints.append(f'exactly {spec.length} values')
    desc = ParameterDescriptor(name=name, type=_TYPES[spec.kind].value, description=text,
                               additional_constraints='; '.join(constraints), read_only=read_only)
    if scalar and bounded:
        if spec.kind == 'double':
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        elif spec.kind == 'integer':
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return desc


def _python_value(value: Any) -> Any:
    """An rclpy parameter value as the plain Python value the dataclasses take."""
    if isinstance(value, (array.array, list, tuple)):
        return list(value)
    return value


def _type_error_text(exc: Exception, spec: ParamSpec) -> str:
    text = str(exc).rsplit(':', 1)[0]
    if spec.kind == 'double':
        text += ' (write a float, e.g. 1.0, not 1)'
    elif spec.kind == 'double_array':
        text += ' (write floats, e.g. [1.0, 0.0], not [1, 0])'
    return text


def declare_snapshot(node: Node, cls: type | None, extra: Mapping[str, tuple[Any, ParamSpec]] | None = None,
                     *, read_only: bool = False) -> tuple[Any, dict[str, Any]]:
    """Declare every parameter of ``cls`` (and ``extra``) and read one validated snapshot.

    Args:
        node: The node.
        cls: Parameter dataclass (its defaults are the parameters' defaults), or None.
        extra: Node-only parameters, name -> (default, spec); validated by their spec.
        read_only: Declare them read-only (the node never re-reads them).

    Returns:
        ``(cls instance, {extra name: value})``.

    Raises:
        ParameterError: naming the key (wrong type, out of range, refused by the dataclass,
            or a parameter given for this node that it does not have).
    """
    specs: dict[str, tuple[Any, ParamSpec]] = {}
    if cls is not None:
        defaults = cls()
        specs.update({name: (getattr(defaults, name), spec) for name, spec in specs_of(cls).items()})
    specs.update(extra or {})
    values: dict[str, Any] = {}
    for name, (default, spec) in specs.items():
        value = _python_value(default)
        desc = descriptor_of(name, spec)
        try:
            if value == [] or value is None:
                node.declare_parameter(name, _TYPES[spec.kind], desc)
            else:
                node.declare_parameter(name, value, desc)
            try:
                param = node.get_parameter(name)
            except ParameterUninitializedException:  # typed, empty default and no override
                node.set_parameters([Parameter(name, _TYPES[spec.kind], value)])
                param = None
            if read_only:
                node.set_descriptor(name, descriptor_of(name, spec, read_only=True))
        except InvalidParameterTypeException as exc:
            raise ParameterError(name, _type_error_text(exc, spec)) from None
        except ParameterException as exc:
            raise ParameterError(name, str(exc).rsplit(':', 1)[0]) from None
        if param is not None and param.type_ != Parameter.Type.NOT_SET:
            value = _python_value(param.value)
        values[name] = value
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(k for k in overrides if k not in specs and k not in _BUILTIN
                     and not k.startswith('qos_overrides.'))
    if unknown:
        raise ParameterError(unknown[0], f'unknown parameter of {node.get_name()}; known parameters are: '
                                         f'{", ".join(sorted(specs))}')
    snapshot = None
    if cls is not None:
        snapshot = cls.from_dict({k: values[k] for k in specs_of(cls)})
    extras = {}
    for name, (_default, spec) in (extra or {}).items():
        extras[name] = spec.check(name, values[name])
    return snapshot, extras


def overrides_of(obj: Any = None, extra: Mapping[str, Any] | None = None,
                 specs: Mapping[str, ParamSpec] | None = None) -> list[Parameter]:
    """``parameter_overrides`` for a node: every field of a parameter dataclass instance, then
    ``extra`` (name -> value; types from ``specs`` where given, else inferred).

    Empty lists are left out, like in a parameter file: rclpy re-infers an override's type from
    its value when declaring, and ``[]`` would become a byte array. The nodes declare those
    parameters with an empty default, so leaving them out gives the same value.
    """
    out: list[Parameter] = []
    if obj is not None:
        for name, spec in specs_of(type(obj)).items():
            value = _python_value(getattr(obj, name))
            if value != []:
                out.append(Parameter(name, _TYPES[spec.kind], value))
    for name, value in (extra or {}).items():
        spec = (specs or {}).get(name)
        value = _python_value(value)
        if value == []:
            continue
        if spec is not None:
            out.append(Parameter(name, _TYPES[spec.kind], value))
        else:
            out.append(Parameter(name, value=value))
    return out


def check_changes(cls: type, current: Any, params: Iterable[Parameter],
                  extra: Mapping[str, ParamSpec] | None = None) -> tuple[Any, dict[str, Any]]:
    """The snapshot after a parameter change, validated over ``current``.

    Returns:
        ``(new snapshot, {extra name: value})`` for the changed parameters.

    Raises:
        ParameterError: naming the key.
    """
    fields = specs_of(cls)
    changes: dict[str, Any] = {}
    extras: dict[str, Any] = {}
    for p in params:
        value = _python_value(p.value)
        if p.name in fields:
            changes[p.name] = value
        elif extra and p.name in extra:
            extras[p.name] = extra[p.name].check(p.name, value)
    new = cls.from_dict(changes, base=current) if changes else current
    return new, extras


# --------------------------------------------------------------------------- messages

def stamp_msg(ns: int) -> Time:
    """``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def float_array(values: Any) -> array.array:
    """float64 values as the ``array('d')`` rclpy stores in ``float64[]`` fields (no copy loop)."""
    return array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def vector_layout(n: int) -> MultiArrayLayout:
    """Layout of a vector of ``n``: one dimension ``('joints', n, n)``."""
    return MultiArrayLayout(dim=[MultiArrayDimension(label='joints', size=n, stride=n)], data_offset=0)


def matrix_layout(rows: int, cols: int) -> MultiArrayLayout:
    """Layout of a row-major ``rows x cols`` matrix: ``('rows', rows, rows*cols), ('cols', cols, cols)``."""
    return MultiArrayLayout(dim=[MultiArrayDimension(label='rows', size=rows, stride=rows * cols),
                                 MultiArrayDimension(label='cols', size=cols, stride=cols)], data_offset=0)


def vector_msg(v: Any) -> Float64MultiArray:
    """A ``Float64MultiArray`` holding a vector (e.g. joint velocities)."""
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    return Float64MultiArray(layout=vector_layout(a.shape[0]), data=float_array(a))


def matrix_msg(m: Any) -> Float64MultiArray:
    """A ``Float64MultiArray`` holding a matrix (e.g. a 3 x n Jacobian), row-major."""
    a = np.asarray(m, dtype=np.float64)
    rows, cols = a.shape
    return Float64MultiArray(layout=matrix_layout(rows, cols), data=float_array(a))



# --------------------------------------------------------------------------- main()

def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None,
             config_errors: tuple[type[BaseException], ...] = (ValueError,)) -> int:
    """The Jazzy ``main()`` of a node: init, build, spin until Ctrl-C or shutdown, clean up.

    A construction error of type ``config_errors`` (a bad parameter file, a bag that exists)
    ends the process with one line on stderr naming the problem and exit code 1.

    Ctrl-C (SIGINT) and SIGTERM while spinning are left to rclpy's signal handler, which shuts
    the context down so that ``spin`` returns between callbacks: no ``KeyboardInterrupt`` is
    raised in the middle of a callback (a half-written bag record). Before spinning, Ctrl-C
    interrupts the construction as usual.

    Returns:
        The process exit code.
    """
    spinning = False

    def on_sigint(signum: int, frame: Any) -> None:
        if not spinning:
            raise KeyboardInterrupt

    # rclpy's handler (installed by init) shuts the context down, then chains to this one.
    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        rclpy.init(args=args)
        try:
            node = factory()
        except config_errors as exc:
            print(f'[FATAL] [{name}]: {exc}', file=sys.stderr, flush=True)
            return 1
        except (KeyboardInterrupt, ExternalShutdownException):
            return 0
        try:
            spinning = True
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # rclpy's executor races with a shutdown from the signal handler (RCLError "context
            # is not valid" creating the wait set): a shutdown then, a real error otherwise.
            if rclpy.ok():
                raise
        finally:
            spinning = False
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
        signal.signal(signal.SIGINT, previous)
    return 0
