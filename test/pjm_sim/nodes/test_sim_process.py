"""``pjm_sim`` as its own process: alone it publishes like a driver, and it says what it does
with the commands it gets (clipped, incompatible QoS, timed out) in its log."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from executables import executable
from pjm_control.controller_params import YOUBOT_JOINT_NAMES
from pjm_control.nodes.ros_adapters import stamp_ns
from ros_harness import Harness

SIM = executable('pjm_sim')
N = len(YOUBOT_JOINT_NAMES)
TIMEOUT_S = 0.3


class Observer(Harness):
    """The test's own node in a fresh context, spun with deadlines."""

    def __init__(self) -> None:
        context = Context()
        rclpy.init(context=context, args=[])
        super().__init__(context)
        self.node: Node = self.add(rclpy.create_node('observer', context=context))


def _start(log: Path, *args: str) -> subprocess.Popen:
    with log.open('w') as out:
        return subprocess.Popen([str(SIM), '--ros-args', *args], env=os.environ.copy(),
                                stdout=out, stderr=subprocess.STDOUT)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@pytest.fixture
def observer() -> Iterator[Observer]:
    obs = Observer()
    try:
        yield obs
    finally:
        obs.close()


def test_started_alone_with_defaults_it_publishes_its_state(tmp_path: Path, observer: Observer) -> None:
    states: list[int] = []
    clocks: list[int] = []
    observer.node.create_subscription(JointState, 'joint_states', lambda m: states.append(stamp_ns(m.header.stamp)),
                                      100)
    observer.node.create_subscription(Clock, 'clock', lambda m: clocks.append(stamp_ns(m.clock)), 100)
    proc = _start(tmp_path / 'sim.log')  # no parameters at all, no controller
    try:
        assert observer.spin_until(lambda: len(states) >= 20 and len(clocks) >= 20, 30.0), \
            (tmp_path / 'sim.log').read_text()
    finally:
        _stop(proc)
    assert states == sorted(states) and len(set(states)) == len(states)  # a new state each time
    assert 'realtime' in (tmp_path / 'sim.log').read_text()


@pytest.fixture(scope='module')
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """One realtime simulator for the logging tests (each test looks only at what it causes)."""
    log = tmp_path_factory.mktemp('sim') / 'sim.log'
    proc = _start(log, '-p', f'command_timeout:={TIMEOUT_S}')
    try:
        yield log
    finally:
        _stop(proc)


def _count(log: Path, text: str) -> int:
    return log.read_text().count(text)


def _publisher(observer: Observer, reliable: bool = True):
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT)
    return observer.node.create_publisher(Float64MultiArray, 'velocity_controller/commands', qos)


def _send_for(observer: Observer, pub, values: list[float], seconds: float) -> None:
    """Publish ``values`` every 20 ms for ``seconds`` (once the simulator listens)."""
    assert observer.spin_until(lambda: pub.get_subscription_count() > 0, 30.0), 'the simulator never subscribed'
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(Float64MultiArray(data=[float(v) for v in values]))
        observer.executor.spin_once(timeout_sec=0.02)


def test_a_clipped_command_is_logged(sim_log: Path, observer: Observer) -> None:
    pub = _publisher(observer)
    before = _count(sim_log, 'beyond the velocity limit')
    _send_for(observer, pub, [1e9] + [0.0] * (N - 1), 0.2)
    assert observer.spin_until(lambda: _count(sim_log, 'beyond the velocity limit') > before, 10.0), \
        sim_log.read_text()
    assert 'base_x 1e+09' in sim_log.read_text()
    # throttled: 10 clipped commands in 0.2 s give one line
    assert _count(sim_log, 'beyond the velocity limit') - before <= 2


def test_an_incompatible_command_publisher_is_logged(sim_log: Path, observer: Observer) -> None:
    message = 'offers an incompatible QoS'  # the node's own line, not rclpy's default warning
    before = _count(sim_log, message)
    pub = _publisher(observer, reliable=False)  # best effort never matches the reliable subscription
    assert observer.spin_until(lambda: _count(sim_log, message) > before, 20.0), sim_log.read_text()
    assert 'publish them reliable' in sim_log.read_text()
    assert pub.get_subscription_count() == 0
    assert 'RELIABILITY' in sim_log.read_text()


def test_the_command_timeout_is_logged_once_per_spell(sim_log: Path, observer: Observer) -> None:
    """Every spell of commands ("receiving commands") ends with exactly one timeout warning."""
    pub = _publisher(observer)
    warning, resumed = f'no command for {TIMEOUT_S:g} s', 'receiving commands'
    # a spell of an earlier test may still be running: let it end first
    assert observer.spin_until(lambda: _count(sim_log, warning) == _count(sim_log, resumed), 10.0), \
        sim_log.read_text()
    for spell in (1, 2):
        spells = _count(sim_log, resumed)
        _send_for(observer, pub, [0.01] + [0.0] * (N - 1), 0.3)
        assert observer.spin_until(lambda spells=spells: _count(sim_log, resumed) > spells
                                   and _count(sim_log, warning) == _count(sim_log, resumed), 10.0), sim_log.read_text()
        observer.spin_until(lambda: False, 4 * TIMEOUT_S)  # shows that it is not repeated
        assert _count(sim_log, warning) == _count(sim_log, resumed), f'spell {spell}:\n{sim_log.read_text()}'
