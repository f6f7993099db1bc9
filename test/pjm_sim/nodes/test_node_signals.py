"""Every node's ``main()`` (``spin_node``) ends cleanly on SIGINT and SIGTERM (rclpy's handlers of
the default context), and the recorder closes its bag; a SIGKILL of the recorder is recovered.

Each node runs as its console script; it is signalled once the test sees it in the ROS graph.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import Vector3Stamped

from executables import executable
from pjm_control.interface import QOS_PUBLISH
from pjm_control.nodes.ros_adapters import qos_profile, stamp_msg
from pjm_sim.recording import OPEN_METADATA_FILE, RecordingError, read_bag, recover_bag, recovered_path
from ros_harness import Harness


def _start(ros: Harness, name: str, *ros_args: str) -> tuple[subprocess.Popen, rclpy.node.Node]:
    """Start ``name`` in a namespace of its own (no other node of that name can be mistaken for it)."""
    ns = f'/signals_{uuid.uuid4().hex[:12]}'
    proc = subprocess.Popen([str(executable(name)), '--ros-args', '-r', f'__ns:={ns}', *ros_args],
                            env=os.environ.copy(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = ros.add(rclpy.create_node('probe', namespace=ns, context=ros.context))
    if not ros.spin_until(lambda: (name, ns) in probe.get_node_names_and_namespaces() or proc.poll() is not None,
                          timeout=30.0):
        proc.kill()
        pytest.fail(f'{name} did not appear in the graph: {proc.communicate()[1]}')
    assert proc.poll() is None, proc.communicate()[1]
    return proc, probe


def _stop(proc: subprocess.Popen, signum: int) -> tuple[int, str]:
    proc.send_signal(signum)
    try:
        _, stderr = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f'no exit within 20 s of {signal.Signals(signum).name}')
    return proc.returncode, stderr


@pytest.mark.parametrize('name', ['pjm_sim', 'pjm_controller', 'pjm_reference'])
def test_sigterm_ends_a_node_cleanly(ros: Harness, name: str) -> None:
    proc, _ = _start(ros, name)
    code, stderr = _stop(proc, signal.SIGTERM)
    assert code == 0 and 'Traceback' not in stderr, stderr


def _on_disk(bag: Path, into: Path) -> int:
    """/pjm/error messages a kill would leave now: recovered from a copy of the storage file as it is."""
    shutil.rmtree(into, ignore_errors=True)
    shutil.rmtree(recovered_path(into), ignore_errors=True)
    shutil.copytree(bag, into)
    try:
        return read_bag(recover_bag(into).path).message_count['/pjm/error']
    except RecordingError:  # nothing complete yet
        return 0


def _publish_errors(ros: Harness, probe: rclpy.node.Node, bag: Path, count: int) -> None:
    """Publish ``count`` /pjm/error messages and wait until the recorder's wall timer put them on disk."""
    pub = probe.create_publisher(Vector3Stamped, 'pjm/error', qos_profile(QOS_PUBLISH))
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20.0)
    for k in range(count):
        msg = Vector3Stamped()
        msg.header.stamp = stamp_msg(k * 10_000_000)
        pub.publish(msg)
    deadline = time.monotonic() + 20.0
    while _on_disk(bag, bag.with_name('snapshot')) < count:  # the flush timer (0.5 s wall), no bag-time flush
        assert time.monotonic() < deadline, 'the recorder never flushed'
        ros.spin_for(0.1)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_closes_the_recorder_s_bag(ros: Harness, tmp_path: Path, signum: int) -> None:
    bag = tmp_path / 'bag'
    proc, probe = _start(ros, 'pjm_recorder', '-p', f'bag_path:={bag}')
    _publish_errors(ros, probe, bag, 5)
    code, stderr = _stop(proc, signum)
    assert code == 0 and 'Traceback' not in stderr, stderr
    assert sorted(p.name for p in bag.iterdir()) == ['bag.mcap', 'metadata.yaml']
    assert read_bag(bag).message_count['/pjm/error'] == 5


def test_a_sigkill_of_the_recorder_is_recovered_with_its_metadata(ros: Harness, tmp_path: Path) -> None:
    params = tmp_path / 'params.yaml'
    params.write_text('pjm_sim:\n  ros__parameters:\n    sample_time: 0.01\n')
    bag = tmp_path / 'bag'
    proc, probe = _start(ros, 'pjm_recorder', '-p', f'bag_path:={bag}', '-p', f'metadata_file:={params}')
    _publish_errors(ros, probe, bag, 5)
    proc.kill()
    proc.communicate(timeout=20)
    assert sorted(p.name for p in bag.iterdir()) == ['bag.mcap', OPEN_METADATA_FILE]
    contents = read_bag(recover_bag(bag).path)
    assert contents.message_count['/pjm/error'] == 5
    assert contents.custom_metadata['pjm/params.yaml'] == params.read_text()
