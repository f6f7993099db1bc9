"""The ROS engine of ``pjm run``: the four real nodes in one process, over real topics.

:func:`run_ros` creates a fresh rclpy :class:`~rclpy.context.Context` (the global default
context is never touched, no signal handlers are installed: Ctrl-C arrives as
``KeyboardInterrupt``), builds ``pjm_controller``, ``pjm_reference``, ``pjm_sim`` and
``pjm_recorder`` in it with ``parameter_overrides`` from the :class:`RunConfig`, and spins them with
one rclpy.experimental EventsExecutor (``spin_once(timeout_sec=0.1)`` in a loop; 3x faster than
the SingleThreadedExecutor here, whose wait-set rebuild dominated a step: README, Performance)
until the recorder holds
N + 1 /pjm/error messages (states k = 0..N, N = round(duration / Ts) plant steps; the
controller's step count if /pjm/error is not recorded), then lets the other topics catch up.

Set for the graph, whatever the config says: the simulator in lockstep with ``duration`` = N Ts
and no re-publication, ``use_sim_time`` true for the other three nodes, the controller's
``state_timeout`` 30 s (CPU load never inserts zero commands) and its lifecycle configured and
activated, reliable state subscriptions, and the reference's ``sample_time`` = the simulator's.
The simulator, a lifecycle node, is activated (publishes t = 0) only when every publisher and
subscription of the graph has matched, so nothing is lost and each topic carries exactly N + 1
messages.

Same trajectory as :func:`pjm_sim.engines.core.run_core`, bit for bit: the stamp rule of
:mod:`pjm_control.interface`, float64 all the way, one controller step per stamp.

No cross-talk: a publisher on an interface topic that is not one of the graph's own (another run
or any node on the same DDS domain) ends the run with :class:`RunError` -- before t = 0 if it is
there already, else at the next check (every ``_FOREIGN_CHECK_S`` and after the last step) -- so
mixed messages never give a run that looks complete.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node

from pjm_control import interface as itf
from pjm_control.interface import ERROR, QOS_STATE, TOPICS
from pjm_control.nodes.controller import ControllerNode
from pjm_control.nodes.ros_adapters import overrides_of, qos_profile
from pjm_sim.engines.common import RunError, RunResult, check_joint_names, check_sample_times
from pjm_sim.nodes.recorder import RecorderNode
from pjm_sim.nodes.reference import ReferenceNode
from pjm_sim.nodes.sim import SimNode
from pjm_sim.recording import BagExistsError
from pjm_sim.run_config import META_INTERRUPTED, META_STEPS, META_WALL, RunConfig
from pjm_sim.visualization import marker_every

__all__ = ['EXECUTORS', 'expected_counts', 'graph_overrides', 'run_ros']

STATE_TIMEOUT_S = 30.0
_MATCH_TIMEOUT_S = 20.0
_DRAIN_TIMEOUT_S = 5.0
_PROGRESS_PERIOD_S = 0.25
_FOREIGN_CHECK_S = 0.2
EXECUTORS: dict[str, Callable[..., Executor]] = {'single': SingleThreadedExecutor, 'events': EventsExecutor}
"""The executors the graph can be spun with (``run_ros(executor=...)``; benchmarks/bench_engines.py)."""


def graph_overrides(config: RunConfig, bag_path: Path) -> dict[str, list[rclpy.parameter.Parameter]]:
    """``parameter_overrides`` of each node of the graph (keys: 'sim', 'controller',
    'reference', 'recorder')."""
    ts = config.sim.sample_time
    n = config.step_count()
    return {
        'sim': overrides_of(config.sim.replace(mode='lockstep', duration=n * ts, task=config.controller.task)),
        'controller': overrides_of(config.controller.replace(state_timeout=STATE_TIMEOUT_S, autostart=False),
                                   use_sim_time=True),
        'reference': overrides_of(config.scenario.replace(sample_time=ts), use_sim_time=True),
        'recorder': overrides_of(config.recorder.replace(bag_path=str(bag_path), tf_frame_id=config.sim.frame_id,
                                                         topics=_recorder_topics(config)), use_sim_time=True),
    }


def _recorder_topics(config: RunConfig) -> tuple[str, ...]:
    """The recorder's ``topics``: as configured, or every one with /pjm/true_ee_pose for a measuring plant
    and the :data:`~pjm_control.interface.POSE_TOPICS` for task pose."""
    if (config.sim.measures or config.controller.task == 'pose') and not config.recorder.topics:
        return config.recorded_topics()
    return config.recorder.topics


def expected_counts(config: RunConfig, topics: Iterable[str]) -> dict[str, int]:
    """Messages each recorded topic carries in a complete run: N + 1 per state topic and /tf, one
    /robot_description and /tf_static, one /pjm/markers every ``marker_period``; with task pose two /tf
    per state (the robot's and the goal frame's)."""
    topics = tuple(topics)
    n = config.step_count()
    every = marker_every(config.scenario.marker_period, config.sim.sample_time)
    special = {itf.ROBOT_DESCRIPTION: 1, itf.TF_STATIC: 1, itf.MARKERS: n // every + 1 if every else 0}
    if config.controller.task == 'pose' and itf.REFERENCE_POSE in topics:  # and the goal frame's (doc/pose.md)
        special[itf.TF] = 2 * (n + 1)
    return {t: special.get(t, n + 1) for t in topics}


def run_ros(config: RunConfig, bag_path: Path, *, metadata: dict[str, str] | None = None,
            progress: Callable[[float], None] | None = None, stop: threading.Event | None = None,
            timeout_s: float | None = None, executor_kind: str = 'events') -> RunResult:
    """Run the scenario on the node graph in this process and record it to ``bag_path``.

    Args:
        config: The run's parameters.
        bag_path: Bag directory to create (must not exist).
        metadata: Custom metadata for the bag (e.g. ``pjm/params.yaml``).
        progress: Called with the fraction done (0..1), a few times a second and 1.0 at the end.
        stop: Set it to end the run early (``interrupted``).
        timeout_s: Wall-time limit of the whole run (``timed_out``).
        executor_kind: A key of :data:`EXECUTORS` (both give the same bag, bit for bit).

    Raises:
        BagExistsError: ``bag_path`` exists.
        RunError: sample times, or the controller's joint names and the simulator's commanded
            joints, disagree, or an unknown ``executor_kind``.
        ParameterError: a parameter is refused by a node.
    """
    bag_path = Path(bag_path)
    check_sample_times(config)
    if executor_kind not in EXECUTORS:
        raise RunError(f'executor_kind {executor_kind!r}: use one of {", ".join(EXECUTORS)}')
    if bag_path.exists():
        raise BagExistsError.at(bag_path)
    n = config.step_count()
    overrides = graph_overrides(config, bag_path)
    deadline = math.inf if timeout_s is None else time.monotonic() + timeout_s
    context = Context()
    rclpy.init(args=[], context=context)
    nodes: list[Node] = []
    executor: Executor | None = None
    interrupted = timed_out = False
    wall = 0.0
    sim: SimNode | None = None
    reliable_state = qos_profile(QOS_STATE.reliable_copy())
    try:
        controller = ControllerNode(context=context, parameter_overrides=overrides['controller'],
                                    state_qos=reliable_state, resend_on_repeat=False)
        nodes.append(controller)
        nodes.append(ReferenceNode(context=context, parameter_overrides=overrides['reference'],
                                   state_qos=reliable_state))
        sim = SimNode(context=context, parameter_overrides=overrides['sim'], autostart=False,
                      republish_period=None)
        nodes.append(sim)
        check_joint_names(config, sim.command_joints)
        # Last, so that a refused parameter of another node leaves no bag behind.
        recorder = RecorderNode(context=context, parameter_overrides=overrides['recorder'],
                                announce_ready=False)
        nodes.append(recorder)
        for key, value in (metadata or {}).items():
            recorder.set_custom_metadata(key, value)
        if controller.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise RunError('pjm_controller did not configure (see its log); pjm run checks J_hat(0) first')
        controller.trigger_activate()
        if ERROR in recorder.message_count:
            def steps_done() -> int:
                return recorder.message_count[ERROR]
        else:  # not recorded: count the controller's steps
            def steps_done() -> int:
                return controller.controller.k if controller.controller is not None else 0
        executor = EXECUTORS[executor_kind](context=context)
        for node in nodes:
            executor.add_node(node)

        def spin() -> bool:
            """One spin; False when the run must end (stop event or timeout)."""
            nonlocal interrupted, timed_out
            if stop is not None and stop.is_set():
                interrupted = True
                return False
            if time.monotonic() > deadline:
                timed_out = True
                return False
            executor.spin_once(timeout_sec=0.1)
            return True

        t0 = time.perf_counter()
        try:
            match_deadline = time.monotonic() + _MATCH_TIMEOUT_S
            while not _matched(nodes):
                if time.monotonic() > match_deadline:
                    raise RunError(f'the node graph did not discover itself within {_MATCH_TIMEOUT_S:g} s')
                if not spin():
                    break
            _refuse_foreign(nodes)
            t0 = time.perf_counter()
            if not (interrupted or timed_out):
                sim.trigger_activate()
            next_report = next_check = 0.0
            while not (interrupted or timed_out):
                done = steps_done()
                if done >= n + 1:
                    break
                now = time.monotonic()
                if progress is not None and now >= next_report:
                    progress(min(done / (n + 1), 1.0))
                    next_report = now + _PROGRESS_PERIOD_S
                if now >= next_check:
                    _refuse_foreign(nodes)
                    next_check = now + _FOREIGN_CHECK_S
                spin()
            wall = time.perf_counter() - t0
            drain_deadline = time.monotonic() + _DRAIN_TIMEOUT_S
            expected = expected_counts(config, recorder.message_count)
            while not (interrupted or timed_out) and time.monotonic() < drain_deadline \
                    and any(c < expected[t] for t, c in recorder.message_count.items()):
                spin()
            _refuse_foreign(nodes)
            if not (interrupted or timed_out):
                _refuse_extra_messages(recorder.message_count, expected, context.get_domain_id())
        except (KeyboardInterrupt, ExternalShutdownException):
            interrupted = True
            wall = time.perf_counter() - t0
        recorder.set_custom_metadata(META_WALL, repr(wall))
        recorder.set_custom_metadata(META_STEPS, str(sim.steps))
        recorder.set_custom_metadata(META_INTERRUPTED, 'true' if interrupted else 'false')
    finally:
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        context.try_shutdown()
    if progress is not None:
        progress(1.0)
    return RunResult(sim.steps, sim.sim_time, wall, interrupted, timed_out)


def _refuse_extra_messages(counts: dict[str, int], expected: int | dict[str, int], domain: int) -> None:
    """Raise if a topic carried more messages than the run has states: another graph published
    into this one before discovery could show its publishers (:func:`_refuse_foreign`).

    Raises:
        RunError: naming the topic, the counts and the fix.
    """
    limit = expected if isinstance(expected, dict) else dict.fromkeys(counts, expected)
    extra = {topic: count for topic, count in counts.items() if count > limit[topic]}
    if extra:
        topic, count = sorted(extra.items())[0]
        raise RunError(f'{topic} carried {count} messages for the run\'s {limit[topic]} states in DDS domain {domain}: '
                       f'another run or node published into this one; unset ROS_DOMAIN_ID (pjm then picks a free '
                       f'domain) or set one nobody uses')


def _refuse_foreign(nodes: list[Node]) -> None:
    """Raise if the DDS domain shows more publishers on an interface topic than the graph has.

    Raises:
        RunError: naming the topic, the domain and the fix.
    """
    own = Counter(p.topic_name for node in nodes for p in node.publishers)
    probe = nodes[0]
    for spec in TOPICS:
        count = probe.count_publishers(spec.name)
        if count > own[spec.name]:
            others = sorted({f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                             for i in probe.get_publishers_info_by_topic(spec.name)})
            domain = probe.context.get_domain_id()
            raise RunError(f'{count - own[spec.name]} foreign publisher(s) on {spec.name} in DDS domain {domain} '
                           f'(publishers: {", ".join(others)}): another run or node would mix its messages into '
                           f'this one; unset ROS_DOMAIN_ID (pjm then picks a free domain) or set one nobody uses')


def _matched(nodes: Iterable[Node]) -> bool:
    """Whether every publisher sees every subscription of the graph on its topic, and back."""
    nodes = list(nodes)
    subs = Counter(s.topic_name for node in nodes for s in node.subscriptions)
    pubs = Counter(p.topic_name for node in nodes for p in node.publishers)
    for node in nodes:
        if any(p.get_subscription_count() < subs[p.topic_name] for p in node.publishers):
            return False
        if any(s.get_publisher_count() < pubs[s.topic_name] for s in node.subscriptions):
            return False
    return True
