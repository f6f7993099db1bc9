"""The four console scripts as separate processes, configured by parameter files.

Started the way ``ros2 run`` would (``--ros-args --params-file``), in this test's environment
(DDS on localhost, the run's domain id). The simulator runs 2 s of sim time in lockstep; then
every process gets SIGINT and must exit 0, and the recorder's bag must be complete. The README's
recipe, started in its order, must give the report of ``pjm run --engine core``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import rclpy
import yaml
from geometry_msgs.msg import Vector3Stamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from executables import executable
from pjm_control.interface import TOPICS, VIEW_TOPICS
from pjm_control.nodes.ros_adapters import stamp_ns
from pjm_control.shutdown_watchdog import EXIT_CODE as SHUTDOWN_EXIT_CODE
from pjm_sim.analysis import analyse
from pjm_sim.recording import read_bag

CONFIG = Path(__file__).resolve().parents[2] / 'config'
DURATION = 2.0
END_NS = int(DURATION * 1e9)


def _params(bag: Path) -> dict:
    return {
        'pjm_sim': {'ros__parameters': {'mode': 'lockstep', 'duration': DURATION, 'sample_time': 0.01,
                                        'wait_for_recorder': True}},
        'pjm_controller': {'ros__parameters': {'use_sim_time': True, 'state_timeout': 10.0, 'autostart': True}},
        'pjm_reference': {'ros__parameters': {'use_sim_time': True, 'sample_time': 0.01,
                                              'scenario': 'regulation', 'duration': DURATION}},
        'pjm_recorder': {'ros__parameters': {'use_sim_time': True, 'bag_path': str(bag)}},
    }


@pytest.fixture
def observer() -> Iterator[tuple[rclpy.node.Node, Callable[[Callable[[], bool], float], bool]]]:
    context = Context()
    rclpy.init(context=context, args=[])
    node = rclpy.create_node('observer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(done: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.05)
        return True

    try:
        yield node, spin_until
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def test_four_processes_record_a_complete_bag(tmp_path: Path, observer) -> None:
    node, spin_until = observer
    bag = tmp_path / 'bag'
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump(_params(bag)))
    errors: list[int] = []
    node.create_subscription(Vector3Stamped, 'pjm/error', lambda m: errors.append(stamp_ns(m.header.stamp)), 100)
    env = os.environ.copy()
    assert env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST' and env.get('ROS_DOMAIN_ID')
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}

    def start(name: str) -> None:
        logs[name] = tmp_path / f'{name}.log'
        with logs[name].open('w') as log:
            procs[name] = subprocess.Popen([str(executable(name)), '--ros-args', '--params-file', str(params)],
                                           env=env, stdout=log, stderr=subprocess.STDOUT)

    def report() -> str:
        return '\n'.join(f'--- {n} (rc {p.poll()}):\n{logs[n].read_text()[-3000:]}' for n, p in procs.items())

    try:
        for name in ('pjm_recorder', 'pjm_controller', 'pjm_reference'):
            start(name)
        # start the simulator once the others listen, so the recorder sees t = 0
        assert spin_until(lambda: node.count_subscribers('/joint_states') >= 2
                          and node.count_subscribers('/ee_pose') >= 3
                          and node.count_publishers('/velocity_controller/commands') >= 1
                          and node.count_subscribers('/pjm/error') >= 2, 45.0), report()
        start('pjm_sim')
        assert spin_until(lambda: END_NS in errors, 60.0), report()
        # Publishers first: once they have exited, nothing is in flight, and the recorder is
        # interrupted last -- so the bag must hold every step, exactly.
        for group in (('pjm_sim', 'pjm_controller', 'pjm_reference'), ('pjm_recorder',)):
            for name in group:
                procs[name].send_signal(signal.SIGINT)
            deadline = time.monotonic() + 20.0
            for name in group:
                try:
                    rc = procs[name].wait(timeout=max(deadline - time.monotonic(), 0.1))
                except subprocess.TimeoutExpired:
                    pytest.fail(f'{name} did not exit after SIGINT\n{report()}')
                assert rc == 0, f'{name} exited {rc}\n{report()}'
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)

    assert (bag / 'metadata.yaml').is_file(), report()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counted = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    contents = read_bag(bag)
    assert set(counted) == {t.name for t in (*TOPICS, *VIEW_TOPICS)}
    assert set(contents.topics) == {t.name for t in TOPICS}
    assert {t: counted[t] for t in contents.topics} == {t: len(s) for t, s in contents.topics.items()}
    assert meta['message_count'] == sum(counted.values())
    assert all(counted[t.name] > 0 for t in (*TOPICS, *VIEW_TOPICS)), f'{counted}\n{report()}'
    steps = int(round(DURATION / 0.01))
    expected = {int(round(k * 0.01 * 1e9)) for k in range(steps + 1)}
    for topic in ('/pjm/error', '/joint_states', '/pjm/reference'):
        assert set(contents[topic].stamps_ns.tolist()) == expected, topic  # no step missing
    assert set(errors) == expected  # and the observer saw the same
    _, report = analyse(bag)  # a bag from separate processes is analysed like a pjm run's
    assert report['steps'] == steps + 1 and report['scenario'] == 'unknown'
    for name in procs:
        assert 'Traceback' not in logs[name].read_text(), report()


def _recipe(tmp_path: Path, bag: Path) -> dict[str, list[str]]:
    """The README's four commands (section "ROS 2 workflow"), with config/ for the install's share
    folder and a 2 s run: one more file, given to the reference and to the recorder's metadata."""
    short = tmp_path / 'short.yaml'
    short.write_text(yaml.safe_dump({'pjm_reference': {'ros__parameters': {'duration': DURATION}}}))
    c = {name: str(CONFIG / f'{name}.yaml') for name in ('pjm_sim', 'pjm_controller', 'pjm_reference',
                                                          'pjm_recorder', 'regulation')}
    files = [c['pjm_sim'], c['pjm_controller'], c['pjm_reference'], c['regulation'], str(short)]
    return {
        'pjm_sim': ['--params-file', c['pjm_sim'], '-p', 'mode:=lockstep', '-p', f'duration:={DURATION}',
                    '-p', 'wait_for_recorder:=true'],
        'pjm_controller': ['--params-file', c['pjm_controller'], '-p', 'use_sim_time:=true', '-p', 'autostart:=true',
                           '-p', 'state_timeout:=30.0'],
        'pjm_reference': ['--params-file', c['pjm_reference'], '--params-file', c['regulation'],
                          '--params-file', str(short)],
        'pjm_recorder': ['--params-file', c['pjm_recorder'], '-p', f'bag_path:={bag}',
                         '-p', f'metadata_file:={os.pathsep.join(files)}'],
    }


def _wait_for_line(path: Path, text: str, timeout: float) -> bool:
    """Poll a log file until it holds ``text`` or the deadline passes."""
    deadline = time.monotonic() + timeout
    while text not in path.read_text():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_the_readme_recipe_reports_what_pjm_run_reports(tmp_path: Path, core_run) -> None:
    bag = tmp_path / 'recipe' / 'bag'
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}

    def report() -> str:
        return '\n'.join(f'--- {n} (rc {p.poll()}):\n{logs[n].read_text()[-3000:]}' for n, p in procs.items())

    try:
        for name, args in _recipe(tmp_path, bag).items():  # in the README's order, without waiting
            logs[name] = tmp_path / f'{name}.log'
            with logs[name].open('w') as log:
                procs[name] = subprocess.Popen([str(executable(name)), '--ros-args', *args], env=os.environ.copy(),
                                               stdout=log, stderr=subprocess.STDOUT)
        # The simulator logs this when the command answering its last state arrives: the
        # controller has stepped on every state and published its outputs.
        assert _wait_for_line(logs['pjm_sim'], 'duration reached', 90.0), report()
        for group in (('pjm_sim', 'pjm_controller', 'pjm_reference'), ('pjm_recorder',)):
            for name in group:
                procs[name].send_signal(signal.SIGINT)
            for name in group:
                try:
                    procs[name].wait(timeout=20.0)
                except subprocess.TimeoutExpired:
                    pytest.fail(f'{name} still runs 20 s after SIGINT\n{report()}')
        # A way out that blocked was ended by the shutdown watchdog: the bag is still complete (the
        # recorder ends last), so the report is checked; where the node was stuck shows as a warning.
        for name, proc in procs.items():
            if proc.returncode == SHUTDOWN_EXIT_CODE:
                warnings.warn(f'{name}: the shutdown watchdog ended it\n{logs[name].read_text()[-3000:]}', stacklevel=1)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
    expected = json.loads((core_run('regulation', DURATION) / 'report.json').read_text())
    _, got = analyse(bag)
    assert got['notes'] == [], got['notes']
    skip = {'wall_time_s', 'real_time_factor', 'engine'}
    assert {k: v for k, v in got.items() if k not in skip} == {k: v for k, v in expected.items()
                                                               if k not in skip | {'notes'}} | {'notes': []}
