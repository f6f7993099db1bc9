"""Concurrent runs never cross-talk silently: a free domain is chosen by checking, and a run that
shares its domain with a foreign publisher refuses to go on."""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from sensor_msgs.msg import JointState

from executables import executable
from pjm_sim.analysis import analyse
from pjm_sim.engines.common import DomainLease, RunError, choose_domain, domains_in_use, local_dds_environment
from pjm_sim.engines.core import run_core
from pjm_sim.engines.ros import _refuse_extra_messages, run_ros
from pjm_sim.run_config import RunConfig

PJM = executable('pjm')
COMPARED = ('settling_time_s', 'final_abs_error_m', 'rms_error_m', 'max_abs_joint_velocity', 'estimation_error_final',
            'p_deviation_max', 'steps')


def test_a_domain_with_bound_dds_ports_is_seen_and_skipped(tmp_path: Path) -> None:
    free = sorted(set(range(60, 70)) - domains_in_use())
    assert len(free) >= 2
    busy, other = free[0], free[1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 7400 + 250 * busy + 10))  # where participant 0 of the domain listens
        assert busy in domains_in_use()
        lease = choose_domain([busy, other], lock_dir=tmp_path)
    assert lease.domain == other
    lease.release()


def test_a_leased_domain_is_not_chosen_twice(tmp_path: Path) -> None:
    first = choose_domain([61, 62], used=set(), lock_dir=tmp_path, seed=0)
    second = choose_domain([61, 62], used=set(), lock_dir=tmp_path, seed=0)
    assert {first.domain, second.domain} == {61, 62}
    with pytest.raises(RunError, match='no free DDS domain'):
        choose_domain([61, 62], used=set(), lock_dir=tmp_path)
    first.release()
    again = DomainLease.acquire(first.domain, lock_dir=tmp_path)
    assert again is not None
    again.release()
    second.release()


def test_a_forced_domain_is_kept() -> None:
    env = {'ROS_DOMAIN_ID': '42'}
    assert local_dds_environment(env) is None
    assert env == {'ROS_DOMAIN_ID': '42', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_a_run_refuses_a_foreign_publisher_on_its_topics(tmp_path: Path) -> None:
    context = Context()
    rclpy.init(context=context, args=[])
    node = rclpy.create_node('intruder', context=context)
    node.create_publisher(JointState, 'joint_states', 10)
    base = RunConfig()
    config = RunConfig(base.sim, base.controller, base.scenario.replace(duration=0.5), base.recorder)
    try:
        with pytest.raises(RunError, match=r'foreign publisher\(s\) on /joint_states in DDS domain'):
            run_ros(config, tmp_path / 'bag', timeout_s=60.0)
    finally:
        node.destroy_node()
        context.try_shutdown()


def test_two_runs_forced_onto_one_domain_never_both_pass_with_wrong_numbers(tmp_path: Path) -> None:
    duration = 3.0
    env = {**os.environ, 'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']}  # both on the suite's domain
    procs = []
    for name in ('a', 'b'):
        log = (tmp_path / f'{name}.err').open('w')
        procs.append((name, subprocess.Popen(
            [str(PJM), 'run', 'regulation', '--engine', 'ros', '--duration', str(duration),
             '--out', str(tmp_path / name)], env=env, stdout=subprocess.DEVNULL, stderr=log)))
    deadline = time.monotonic() + 240.0
    codes = {}
    for name, proc in procs:
        try:
            codes[name] = proc.wait(timeout=max(deadline - time.monotonic(), 1.0))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
            pytest.fail(f'run {name} hung:\n{(tmp_path / f"{name}.err").read_text()}')
    config = RunConfig.from_sections({'pjm_reference': {'duration': duration}})
    run_core(config, tmp_path / 'core')
    expected = analyse(tmp_path / 'core')[1]
    for name, code in codes.items():
        err = (tmp_path / f'{name}.err').read_text()
        if code == 0:
            report = analyse(tmp_path / name / 'bag')[1]
            assert {k: report[k] for k in COMPARED} == {k: expected[k] for k in COMPARED}, f'run {name}: {err}'
        else:
            lines = [line for line in err.splitlines() if line.startswith('pjm: error:')]
            # Refused either by the foreign-publisher check or, when discovery showed the other run
            # too late, by the message counts (_refuse_extra_messages).
            assert len(lines) == 1 and ('foreign publisher' in lines[0] or 'published into this one' in lines[0]), err
            assert 'Traceback' not in err


def test_a_topic_with_more_messages_than_states_is_refused() -> None:
    """Cross-talk that discovery did not show in time still cannot pass: the counts give it away."""
    _refuse_extra_messages({'/pjm/error': 5, '/joint_states': 5}, 5, 7)
    with pytest.raises(RunError, match=r'/pjm/error carried 6 messages .* 5 states in DDS domain 7'):
        _refuse_extra_messages({'/pjm/error': 6, '/joint_states': 5}, 5, 7)
