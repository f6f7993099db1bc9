"""``pjm_graph``: the four nodes in one process, run as its console script.

In lockstep, with the recipe's parameter files, it must record the bag ``pjm run --engine core``
records (every message: topic, bag time, bytes; the four-process recipe records the same bag,
doc/ros2_workflow.md). In realtime mode SIGINT and SIGTERM must end it within a deadline, exit 0,
with its bag closed, spun as it is by default (the EventsExecutor) and with the
SingleThreadedExecutor. A bad parameter is one line, exit 1, and leaves no bag.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import rclpy
import yaml
from geometry_msgs.msg import Vector3Stamped
from rosbags.highlevel import AnyReader

from executables import executable
from pjm_control.nodes.ros_adapters import stamp_ns
from pjm_sim.nodes.graph import DEFAULT_EXECUTOR
from pjm_sim.recording import OPEN_METADATA_FILE, read_bag
from ros_harness import Harness

CONFIG = Path(__file__).resolve().parents[3] / 'config'
DURATION = 2.0
EXIT_DEADLINE_S = 20.0


def _lockstep_args(tmp_path: Path, bag: Path) -> list[str]:
    """The four-process recipe's files and values (doc/ros2_workflow.md), each ``-p`` naming its node."""
    short = tmp_path / 'short.yaml'
    short.write_text(yaml.safe_dump({'pjm_reference': {'ros__parameters': {'duration': DURATION}}}))
    files = [CONFIG / f'{n}.yaml' for n in ('pjm_sim', 'pjm_controller', 'pjm_reference', 'regulation')] + [short]
    args = ['--ros-args']
    for path in [*files, CONFIG / 'pjm_recorder.yaml']:
        args += ['--params-file', str(path)]
    for value in ('pjm_sim:mode:=lockstep', f'pjm_sim:duration:={DURATION}', 'pjm_sim:wait_for_recorder:=true',
                  'pjm_controller:use_sim_time:=true', 'pjm_controller:autostart:=true',
                  'pjm_controller:state_timeout:=30.0', f'pjm_recorder:bag_path:={bag}',
                  f'pjm_recorder:metadata_file:={os.pathsep.join(map(str, files))}'):
        args += ['-p', value]
    return args


def _start(args: list[str], log: Path) -> subprocess.Popen:
    with log.open('w') as out:
        return subprocess.Popen([str(executable('pjm_graph')), *args], env=os.environ.copy(), stdout=out,
                                stderr=subprocess.STDOUT)


def _wait(done: Callable[[], bool], proc: subprocess.Popen, timeout: float, spin: Callable[[float], None]) -> bool:
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline or proc.poll() is not None:
            return False
        spin(0.05)
    return True


def _stop(proc: subprocess.Popen, signum: int, log: Path) -> None:
    proc.send_signal(signum)
    try:
        code = proc.wait(timeout=EXIT_DEADLINE_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
        pytest.fail(f'pjm_graph did not exit within {EXIT_DEADLINE_S:g} s of {signal.Signals(signum).name}\n'
                    f'{log.read_text()[-3000:]}')
    text = log.read_text()
    assert code == 0 and 'Traceback' not in text, text[-3000:]


def _messages(bag: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([bag]) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_lockstep_graph_records_the_core_engine_s_bag(tmp_path: Path, core_run) -> None:
    bag, log = tmp_path / 'graph' / 'bag', tmp_path / 'graph.log'
    proc = _start(_lockstep_args(tmp_path, bag), log)
    try:
        assert _wait(lambda: 'duration reached' in log.read_text(), proc, 120.0, time.sleep), log.read_text()[-3000:]
        _stop(proc, signal.SIGINT, log)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    expected, got = _messages(core_run('regulation', DURATION) / 'bag'), _messages(bag)
    assert len(set(expected)) == len(expected)
    # Identical, message for message; a state the simulator re-published at t = 0 (its first
    # command came late: a loaded machine) is recorded twice, and only such a copy may repeat.
    assert set(got) == set(expected)
    repeated = [m for m in set(got) if got.count(m) > 1]
    assert all(t == 0 for _, t, _ in repeated), repeated
    assert 'executor events' in log.read_text()


@pytest.mark.parametrize(('executor', 'signum'), [(DEFAULT_EXECUTOR, signal.SIGINT),
                                                  (DEFAULT_EXECUTOR, signal.SIGTERM),
                                                  ('single', signal.SIGTERM)])
def test_a_signal_ends_the_realtime_graph_with_its_bag_closed(ros: Harness, tmp_path: Path, executor: str,
                                                               signum: int) -> None:
    bag, log = tmp_path / 'bag', tmp_path / 'graph.log'
    args = ['--executor', executor, '--ros-args']
    for name in ('pjm_sim', 'pjm_controller', 'pjm_reference', 'pjm_recorder'):
        args += ['--params-file', str(CONFIG / f'{name}.yaml')]
    args += ['-p', 'pjm_controller:use_sim_time:=true', '-p', 'pjm_controller:autostart:=true',
             '-p', f'pjm_recorder:bag_path:={bag}']
    errors: list[int] = []
    node = ros.add(rclpy.create_node('graph_probe', context=ros.context))
    node.create_subscription(Vector3Stamped, 'pjm/error', lambda m: errors.append(stamp_ns(m.header.stamp)), 100)
    proc = _start(args, log)
    try:
        # realtime: the simulator steps on its wall timer; 20 commands mean the loop is closed
        assert _wait(lambda: len(errors) >= 20, proc, 90.0, ros.spin_for), log.read_text()[-3000:]
        _stop(proc, signum, log)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert sorted(p.name for p in bag.iterdir()) == ['bag.mcap', 'metadata.yaml']
    assert not (bag / OPEN_METADATA_FILE).exists()
    assert read_bag(bag).message_count['/pjm/error'] >= 1
    assert f'executor {executor}' in log.read_text()


def test_a_bad_parameter_is_one_line_and_no_bag(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    done = subprocess.run([str(executable('pjm_graph')), '--ros-args', '-p', 'pjm_sim:sample_tim:=0.01',
                           '-p', f'pjm_recorder:bag_path:={bag}'], env=os.environ.copy(), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    fatal = [line for line in done.stderr.splitlines() if line.startswith('[FATAL]')]
    assert len(fatal) == 1 and 'sample_tim' in fatal[0] and 'pjm_sim' in fatal[0], done.stderr
    assert 'Traceback' not in done.stderr and not bag.exists()


def test_an_unknown_executor_is_refused(tmp_path: Path) -> None:
    done = subprocess.run([str(executable('pjm_graph')), '--executor', 'fastest'], env=os.environ.copy(),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "invalid choice: 'fastest'" in done.stderr, done.stderr
