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
import gc
import importlib
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from pjm_control.errors import ParameterError
from pjm_control.interface import ArrayDim, QosSpec, matrix_layout, ns_to_time, time_to_ns, vector_layout
from pjm_control.param_spec import RCLPY_PARAMETERS, ParamSet, ParamSpec, specs_of
from pjm_control.shutdown_watchdog import Watchdog
from pjm_control.shutdown_watchdog import arm as arm_watchdog

__all__ = [
    'EXECUTOR_KINDS',
    'ArrayMessages',
    'LogThrottle',
    'check_changes',
    'declare_snapshot',
    'descriptor_of',
    'float_array',
    'guard_change_state',
    'layout_msg',
    'make_executor',
    'matrix_msg',
    'message_class',
    'overrides_of',
    'qos_profile',
    'spin_node',
    'spin_nodes',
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


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``msgtype``, ``pkg/msg/Name`` (an interface topic's type)."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)  # type: ignore[no-any-return]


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


class ArrayMessages:
    """``Float64MultiArray`` messages of vectors and matrices, each layout built once per shape.

    The same messages as :func:`vector_msg` and :func:`matrix_msg`, for a node that publishes them
    every step: building the layout's ``MultiArrayDimension`` objects cost more than the data (about
    half of :func:`matrix_msg`). The messages share their layout objects: do not change them.
    """

    def __init__(self) -> None:
        self._layouts: dict[tuple[int, ...], MultiArrayLayout] = {}

    def _layout(self, shape: tuple[int, ...]) -> MultiArrayLayout:
        layout = self._layouts.get(shape)
        if layout is None:
            dims = vector_layout(shape[0]) if len(shape) == 1 else matrix_layout(*shape)
            layout = self._layouts[shape] = layout_msg(dims)
        return layout

    def vector(self, v: Any) -> Float64MultiArray:
        """What :func:`vector_msg` gives."""
        a = np.asarray(v, dtype=np.float64).reshape(-1)
        return Float64MultiArray(layout=self._layout(a.shape), data=float_array(a))

    def matrix(self, m: Any) -> Float64MultiArray:
        """What :func:`matrix_msg` gives."""
        a = np.asarray(m, dtype=np.float64)
        return Float64MultiArray(layout=self._layout(a.shape), data=float_array(a))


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

EXECUTOR_KINDS = ('events', 'single', 'multi')
"""The executors a node's ``main()`` can spin with (:func:`make_executor`): rclpy.experimental's
EventsExecutor, the SingleThreadedExecutor, the MultiThreadedExecutor."""

_SPIN_TIMEOUT_S = 0.1


def make_executor(kind: str, *, context: Context | None = None) -> Executor:
    """A new executor of ``kind`` (one of :data:`EXECUTOR_KINDS`) on ``context`` (default: rclpy's).

    Raises:
        ValueError: an unknown ``kind``.
    """
    if kind == 'events':
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    if kind == 'multi':
        return MultiThreadedExecutor(context=context)
    raise ValueError(f'executor {kind!r}: use one of {", ".join(EXECUTOR_KINDS)}')


def spin_node(factory: Callable[[], Node], args: list[str] | None,
              config_errors: tuple[type[BaseException], ...]) -> int:
    """The Jazzy ``main()`` of one pjm node: :func:`spin_nodes` with one node, on rclpy.experimental's
    EventsExecutor (spun with ``spin_once``; measured against the SingleThreadedExecutor in
    doc/performance.md: it answers a state much sooner, the wait set is not rebuilt per message).

    Returns:
        The process exit code.
    """
    return spin_nodes(lambda: [factory()], args, config_errors, executor='events')


def _process_name() -> str:
    return os.path.basename(sys.argv[0]) or 'pjm node'


def spin_nodes(factory: Callable[[], Sequence[Node]], args: list[str] | None,
               config_errors: tuple[type[BaseException], ...], *, executor: str = 'single') -> int:
    """The Jazzy ``main()`` of pjm nodes: init, build, spin until Ctrl-C, SIGTERM or shutdown.

    rclpy's signal handlers (SIGINT and SIGTERM) shut the context down, so the spin loop
    (``spin_once`` with a 0.1 s timeout while the context is ok; rclpy.experimental's
    EventsExecutor was seen never to return from ``spin()`` on shutdown) ends between callbacks and
    the nodes are destroyed in order, last built first (the recorder closes its bag); exit code
    0, also when the signal lands while the nodes are being built (whatever rclpy call then fails is
    a consequence of the shutdown). rclpy chains SIGINT to Python's handler, whose
    KeyboardInterrupt would land inside whatever runs -- in a message take it surfaces as a pybind
    ``RuntimeError`` and kills the node with a traceback -- so while spinning the chained handler
    does nothing. Once built, the nodes' objects are frozen out of the garbage collector
    (``gc.freeze``), so that a full collection never stalls the loop. A construction error of type
    ``config_errors`` (a bad parameter file, a bag that exists) is one line on stderr and exit code
    1; ``factory`` destroys the nodes it built before it raises. (``with rclpy.init():`` is not
    used: Jazzy's rclpy 7.1.6 returns None from ``init``.) From the SIGINT (or the end of the loop)
    on, the way out is bounded by :mod:`pjm_control.shutdown_watchdog`: a process still not ended
    after its deadline writes its threads' stacks to stderr and exits with code 3 (a recipe node was
    once seen still running 20 s after SIGINT).

    Args:
        factory: Builds the nodes (on rclpy's default context).
        args: The command line (None: ``sys.argv``).
        config_errors: Construction errors that are the user's input.
        executor: A key of :data:`EXECUTOR_KINDS`.

    Returns:
        The process exit code.
    """
    spinning = False
    watchdogs: list[Watchdog] = []

    def bound_the_way_out() -> None:  # from the first signal or the end of the loop (pjm_control.shutdown_watchdog)
        if not watchdogs:
            watchdogs.append(arm_watchdog(_process_name()))

    def on_sigint(signum: int, frame: object) -> None:
        if not spinning:
            raise KeyboardInterrupt
        bound_the_way_out()

    previous = signal.signal(signal.SIGINT, on_sigint)  # before init: rclpy chains to it
    try:
        rclpy.init(args=args)
        try:
            nodes = list(factory())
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
        # What the nodes built is never garbage-collected again: a full collection then scans only
        # what came since (with the four nodes of pjm_graph, ~60k objects, it took ~0.1 s: periods lost).
        gc.freeze()
        spinner: Executor | None = None
        try:
            spinning = True
            spinner = make_executor(executor)
            for node in nodes:
                spinner.add_node(node)
            while rclpy.ok():
                spinner.spin_once(timeout_sec=_SPIN_TIMEOUT_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # rclpy 7.1.6's executor can race a signal's shutdown ("failed to initialize wait set:
            # the given context is not valid"): that is the shutdown; anything else is a real error.
            if rclpy.ok():
                raise
        finally:
            spinning = False
            bound_the_way_out()
            if spinner is not None:
                spinner.shutdown()
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
            watchdogs[0].disarm()
        return 0
    finally:
        signal.signal(signal.SIGINT, previous)
