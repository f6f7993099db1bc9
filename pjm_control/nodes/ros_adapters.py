"""rclpy adapters shared by every pjm node: parameters, QoS, messages and ``main()``.

Everything here turns a ROS-free fact into its rclpy form: a node's
:class:`~pjm_control.param_spec.ParamSet` into declarations and one validated snapshot (the node
is created with ``automatically_declare_parameters_from_overrides=True``, so what it was given is
what it has declared: public rclpy API only), interface QoS and array layouts
(:mod:`pjm_control.interface`) into ``QoSProfile`` and ``Float64MultiArray``.
It imports rclpy, messages, numpy and :mod:`pjm_control`, never :mod:`pjm_sim`.
"""

from __future__ import annotations

import array
import math
import signal
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from pjm_control.errors import ParameterError
from pjm_control.interface import ArrayDim, QosSpec, matrix_layout, ns_to_time, time_to_ns, vector_layout
from pjm_control.param_spec import RCLPY_PARAMETERS, ParamSet, ParamSpec, specs_of

__all__ = [
    'LogThrottle',
    'check_changes',
    'declare_snapshot',
    'descriptor_of',
    'float_array',
    'guard_change_state',
    'layout_msg',
    'matrix_msg',
    'overrides_of',
    'qos_profile',
    'spin_node',
    'stamp_msg',
    'stamp_ns',
    'steady_clock',
    'tf_message_class',
    'vector3',
    'vector_msg',
]


def qos_profile(spec: QosSpec) -> QoSProfile:
    """The rclpy profile of an interface QoS (keep-last; volatile or transient local)."""
    reliability = ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT
    durability = DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=spec.depth, reliability=reliability,
                      durability=durability)


_TYPES = {
    'double': Parameter.Type.DOUBLE,
    'integer': Parameter.Type.INTEGER,
    'bool': Parameter.Type.BOOL,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}
_QOS_OVERRIDES = 'qos_overrides.'  # prefix of rclpy's per-topic QoS override parameters
P = TypeVar('P', bound=ParamSet)


def tf_message_class() -> type | None:
    """``tf2_msgs.msg.TFMessage`` where it is importable (a ROS install), else None (PyPI has no wheel)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage  # type: ignore[no-any-return]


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
    """An rclpy parameter value as the plain Python value the parameter sets take."""
    if isinstance(value, (array.array, list, tuple)):
        return list(value)
    return value


def _type_hint(spec: ParamSpec) -> str:
    if spec.kind == 'double':
        return ' (write a float, e.g. 1.0, not 1)'
    if spec.kind == 'double_array':
        return ' (write floats, e.g. [1.0, 0.0], not [1, 0])'
    return ''


def declare_snapshot(node: Node, cls: type[P], *, read_only: bool = False) -> P:
    """Declare every parameter of ``cls`` on ``node`` and read it as one validated snapshot.

    ``node`` must have been created with ``automatically_declare_parameters_from_overrides=True``,
    so that every parameter it was given (params file, ``-p``, ``parameter_overrides``) is declared
    before this call and a key ``cls`` does not have is seen and refused.

    Args:
        node: The node.
        cls: The node's parameter set; its defaults are the parameters' defaults.
        read_only: Declare them read-only (the node never re-reads them).

    Raises:
        ParameterError: naming the key (unknown to ``cls``, wrong type, out of range, or refused
            by the set's rules).
    """
    specs = specs_of(cls)
    given = node.list_parameters([], 0).names
    unknown = sorted(k for k in given if k not in specs and k not in RCLPY_PARAMETERS
                     and not k.startswith(_QOS_OVERRIDES))
    if unknown:
        raise ParameterError(unknown[0], f'unknown parameter of {node.get_name()}; known parameters are: '
                                         f'{", ".join(sorted(specs))}')
    defaults = cls()
    values = {name: _declare(node, name, spec, getattr(defaults, name), read_only=read_only)
              for name, spec in specs.items()}
    return cls.from_dict(values)


def _declare(node: Node, name: str, spec: ParamSpec, default: Any, *, read_only: bool) -> Any:
    """Declare one parameter with its descriptor (it may be declared already, from an override)."""
    kind = _TYPES[spec.kind]
    desc = descriptor_of(name, spec, read_only=read_only)
    if node.has_parameter(name):
        param = node.get_parameter(name)
        value = _python_value(param.value)
        if param.type_ != kind:
            raise ParameterError(name, f'{value!r} is of type {param.type_.name.lower()}, the parameter '
                                       f'is {spec.kind}{_type_hint(spec)}')
        spec.check(name, value)  # the descriptor's bounds, with this package's message
        node.set_descriptor(name, desc)
        return value
    value = _python_value(default)
    if value != []:
        node.declare_parameter(name, value, desc)
        return value
    # rclpy cannot type an empty list by its value: declare the type, then set it, then seal it.
    node.declare_parameter(name, kind, descriptor_of(name, spec))
    node.set_parameters([Parameter(name, kind, value)])
    if read_only:
        node.set_descriptor(name, desc)
    return value


def overrides_of(params: ParamSet, *, use_sim_time: bool | None = None) -> list[Parameter]:
    """``parameter_overrides`` for a node: every field of ``params`` (typed by its spec), and
    rclpy's ``use_sim_time`` when given.

    Empty lists are left out, like in a parameter file: the node declares those parameters with
    an empty default, so leaving them out gives the same value.
    """
    out = [Parameter(name, _TYPES[spec.kind], value)
           for name, spec in specs_of(type(params)).items()
           if (value := _python_value(getattr(params, name))) != []]
    if use_sim_time is not None:
        out.append(Parameter('use_sim_time', Parameter.Type.BOOL, use_sim_time))
    return out


def check_changes(cls: type[P], current: P, params: Iterable[Parameter]) -> P:
    """The snapshot after a parameter change, validated over ``current`` as a whole.

    Parameters that are not fields of ``cls`` (rclpy's own) are left out.

    Raises:
        ParameterError: naming the key.
    """
    fields = specs_of(cls)
    changes = {p.name: _python_value(p.value) for p in params if p.name in fields}
    return cls.from_dict(changes, base=current) if changes else current


# --------------------------------------------------------------------------- messages

def stamp_msg(ns: int) -> Time:
    """``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    sec, nanosec = ns_to_time(ns)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return time_to_ns(stamp.sec, stamp.nanosec)


def float_array(values: Any) -> array.array:
    """float64 values as the ``array('d')`` rclpy stores in ``float64[]`` fields (no copy loop)."""
    return array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def layout_msg(dims: Iterable[ArrayDim]) -> MultiArrayLayout:
    """The ``std_msgs/MultiArrayLayout`` of an interface layout."""
    return MultiArrayLayout(dim=[MultiArrayDimension(label=d.label, size=d.size, stride=d.stride) for d in dims],
                            data_offset=0)


def vector_msg(v: Any) -> Float64MultiArray:
    """A ``Float64MultiArray`` holding a vector (e.g. joint velocities)."""
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    return Float64MultiArray(layout=layout_msg(vector_layout(a.shape[0])), data=float_array(a))


def matrix_msg(m: Any) -> Float64MultiArray:
    """A ``Float64MultiArray`` holding a matrix (e.g. a 3 x n Jacobian), row-major."""
    a = np.asarray(m, dtype=np.float64)
    return Float64MultiArray(layout=layout_msg(matrix_layout(*a.shape)), data=float_array(a))


def vector3(v: Any) -> Vector3:
    """A ``geometry_msgs/Vector3`` of three floats."""
    x, y, z = np.asarray(v, dtype=np.float64).tolist()
    return Vector3(x=x, y=y, z=z)


# --------------------------------------------------------------------------- lifecycle

def guard_change_state(node: Any) -> None:
    """Make a lifecycle node refuse a ``change_state`` request its current state has no transition for.

    rclpy 7.1.6 (Jazzy's wheel; fixed upstream later) refuses an unavailable transition given by
    label, but one given by id (activate before configure, configure twice, anything after
    shutdown, id 99) raises ``RCLError: Transition is not registered`` out of the service callback,
    which ends the node. The guard answers ``success = False`` with a warning instead. It reaches
    into rclpy 7.1.6's ``LifecycleNode._service_change_state`` and ``_state_machine``; where those
    are missing (another rclpy) the node is left as it is.

    Args:
        node: An :class:`rclpy.lifecycle.LifecycleNode`.
    """
    service, machine = getattr(node, '_service_change_state', None), getattr(node, '_state_machine', None)
    if service is None or machine is None:
        return
    handle = service.callback

    def guarded(request: Any, response: Any) -> Any:
        wanted = request.transition.label or request.transition.id
        available = machine.available_transitions  # (id, label, start id, start label, goal id, goal label)
        if not any(t[1] == wanted if request.transition.label else t[0] == wanted for t in available):
            node.get_logger().warn(
                f'change_state {wanted!r} refused: state {machine.current_state[1]!r} has no such transition '
                f'(available: {", ".join(f"{t[1]} ({t[0]})" for t in available) or "none"})')
            response.success = False
            return response
        return handle(request, response)

    service.callback = guarded


class LogThrottle:
    """Whether a throttled log line is due: at most one per ``period_s`` wall seconds.

    rclpy's own ``throttle_duration_sec`` finds the caller's frame and its source file on every call,
    also when it then logs nothing (milliseconds a call on a loaded machine): too slow for a line
    that a flood asks for once per message. Ask :meth:`due` first, then log without throttling.
    """

    def __init__(self, period_s: float, *, clock: Callable[[], float] = time.monotonic) -> None:
        self._period, self._next, self._clock = period_s, -math.inf, clock

    def due(self) -> bool:
        """True at most once per period (the first call is due)."""
        now = self._clock()
        if now < self._next:
            return False
        self._next = now + self._period
        return True


# --------------------------------------------------------------------------- main()

def spin_node(factory: Callable[[], Node], args: list[str] | None,
              config_errors: tuple[type[BaseException], ...]) -> int:
    """The Jazzy ``main()`` of a pjm node: init, build, spin until Ctrl-C, SIGTERM or shutdown.

    rclpy's signal handlers (SIGINT and SIGTERM) shut the context down, so ``spin`` returns
    between callbacks and the node is destroyed in order (the recorder closes its bag); exit code
    0, also when the signal lands while the node is being built (whatever rclpy call then fails is
    a consequence of the shutdown). rclpy chains SIGINT to Python's handler, whose
    KeyboardInterrupt would land inside whatever runs -- in a message take it surfaces as a pybind
    ``RuntimeError`` and kills the node with a traceback -- so while spinning the chained handler
    does nothing. A construction error of type ``config_errors`` (a bad parameter file, a bag
    that exists) is one line on stderr and exit code 1. (``with rclpy.init():`` is not used:
    Jazzy's rclpy 7.1.6 returns None from ``init``.)

    Returns:
        The process exit code.
    """
    spinning = False

    def on_sigint(signum: int, frame: object) -> None:
        if not spinning:
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, on_sigint)  # before init: rclpy chains to it
    try:
        rclpy.init(args=args)
        try:
            node = factory()
        except (KeyboardInterrupt, ExternalShutdownException):
            rclpy.try_shutdown()
            return 0
        except Exception as exc:
            signalled = not rclpy.ok()  # the handler shut the context down mid-construction
            rclpy.try_shutdown()
            if signalled:
                return 0
            if isinstance(exc, config_errors):
                print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
                return 1
            raise
        try:
            spinning = True
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # rclpy 7.1.6's executor can race a signal's shutdown ("failed to initialize wait set:
            # the given context is not valid"): that is the shutdown; anything else is a real error.
            if rclpy.ok():
                raise
        finally:
            spinning = False
            node.destroy_node()
            rclpy.try_shutdown()
        return 0
    finally:
        signal.signal(signal.SIGINT, previous)
