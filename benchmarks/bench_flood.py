"""Benchmark: control keeps its rate while /pjm/reference is flooded with bogus stamps (issue 19).

Starts ``pjm_controller``, ``pjm_reference`` and ``pjm_sim`` (``mode: realtime``, Ts = 10 ms) as
separate processes, waits for the first control step and ``--warmup`` s more, then measures two
windows of ``--duration`` s in the same run: first without a flood (the baseline), then while a
fourth process publishes ``--flood-rate`` PointStamped/s on /pjm/reference with random stamps over
the first hour of sim time (nearly all far from the plant's clock, a few within the synchronizer's
1 s horizon). An observer node in this process takes /joint_states (the simulator's ticks) and
/pjm/error (one per control step, the state's stamp) as raw CDR; a step is served when its
/pjm/error arrives at all. The controller's CPU share per window is in the note.

The row: the share of states served under the flood against the share served without, budget
>= 0.95. Not a test. DDS stays on this host (``local_dds_environment``).

    .venv/bin/python benchmarks/bench_flood.py [--duration 5] [--flood-rate 2000] [--json]
"""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml
from _realtime import exit_on_signals, read_line_until, spawn, stop_processes
from _rows import Row, emit
from _scripts import executable

from pjm_sim.engines import local_dds_environment

__all__ = ['main', 'measure', 'rows']

NODES = ('pjm_controller', 'pjm_reference', 'pjm_sim')
TS = 0.01
_TICK = os.sysconf('SC_CLK_TCK')

FLOODER = r'''
import random, sys, time
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
rate = float(sys.argv[1])
rclpy.init()
node = rclpy.create_node('pjm_bench_flooder')
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(PointStamped, 'pjm/reference', qos)
msg, rng, sent = PointStamped(), random.Random(19), 0
try:
    while not pub.get_subscription_count():
        time.sleep(0.01)
    start = time.monotonic()
    while True:
        for _ in range(20):
            ns = rng.randrange(0, 3600 * 10**9)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
            pub.publish(msg)
        if not sent:
            print('flooding', flush=True)
        sent += 20
        ahead = sent / rate - (time.monotonic() - start)
        if ahead > 0:
            time.sleep(ahead)
except KeyboardInterrupt:
    pass
print(f'sent {sent} in {time.monotonic() - start:.3f} s', flush=True)
'''


def _params() -> dict[str, object]:
    return {
        'pjm_sim': {'ros__parameters': {'mode': 'realtime', 'sample_time': TS}},
        'pjm_controller': {'ros__parameters': {'use_sim_time': True, 'autostart': True, 'sample_time': TS}},
        'pjm_reference': {'ros__parameters': {'use_sim_time': True, 'sample_time': TS, 'duration': 3600.0}},
    }


def _cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def _stamp(data: bytes) -> int:
    """Header stamp [ns] of a raw stamped message (CDR: 4-byte encapsulation, then sec, nanosec)."""
    sec, nsec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nsec


class _Observer:
    """The stamps of the states and of the control steps seen while recording, in this process."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import Vector3Stamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.states: set[int] = set()
        self.steps: set[int] = set()
        self.recording = False
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('pjm_bench_flood_observer', context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(JointState, 'joint_states', lambda d: self._note(self.states, d), qos,
                                      raw=True)
        self.node.create_subscription(Vector3Stamped, 'pjm/error', lambda d: self._note(self.steps, d), qos,
                                      raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _note(self, into: set[int], data: bytes) -> None:
        if self.recording:
            into.add(_stamp(data))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_running(self, timeout: float) -> None:
        """Until a control step is seen (the graph is up)."""
        self.recording, end = True, time.monotonic() + timeout
        while not self.steps and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        self.recording = False
        if not self.steps:
            raise RuntimeError(f'no control step within {timeout:g} s')

    def window(self, seconds: float) -> float:
        """The share of the states of a ``seconds`` window whose control step was seen."""
        self.states, self.steps = set(), set()
        self.recording = True
        self.spin_for(seconds)
        self.recording = False
        self.spin_for(0.2)  # the steps answering the window's last states
        return len(self.states & self.steps) / max(len(self.states), 1)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def measure(*, duration: float, warmup: float, flood_rate: float) -> dict[str, float]:
    """Served shares without and with the flood, and the flood's measured rate [1/s]."""
    observer = _Observer()
    procs: list[subprocess.Popen[Any]] = []
    flooder: subprocess.Popen[str] | None = None
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / 'params.yaml'
        params.write_text(yaml.safe_dump(_params()))
        try:
            for name in NODES:
                procs.append(spawn([str(executable(name)), '--ros-args', '--params-file', str(params)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            observer.wait_running(timeout=60.0)
            observer.spin_for(warmup)
            cpu0 = _cpu_seconds(procs[0].pid)
            clean = observer.window(duration)
            cpu1 = _cpu_seconds(procs[0].pid)
            flooder = spawn([sys.executable, '-c', FLOODER, str(flood_rate)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
            assert flooder.stdout is not None
            read_line_until(flooder, 'flooding', what='the flooder', timeout_s=60.0)  # DDS may log to stdout first
            cpu2 = _cpu_seconds(procs[0].pid)
            flooded = observer.window(duration)
            cpu3 = _cpu_seconds(procs[0].pid)
            stop_processes([[flooder]])
            sent = [line.split() for line in flooder.stdout.read().splitlines() if line.startswith('sent ')]
            rate = int(sent[-1][1]) / float(sent[-1][3]) if sent else float('nan')
        finally:  # every exit path: each child's whole process group, the flooder first
            stop_processes([[flooder] if flooder is not None else [], procs])
            observer.close()
    return {'clean': clean, 'flooded': flooded, 'flood_rate': rate, 'cpu_clean': (cpu1 - cpu0) / duration,
            'cpu_flooded': (cpu3 - cpu2) / duration}


def rows(*, duration: float = 5.0, warmup: float = 3.0, flood_rate: float = 2000.0) -> list[Row]:
    """The share of control steps served under the flood against the same run without (>= 0.95)."""
    lease = local_dds_environment()
    try:
        m = measure(duration=duration, warmup=warmup, flood_rate=flood_rate)
    finally:
        if lease is not None:
            lease.release()
    note = (f"{m['flood_rate']:.0f} bogus /pjm/reference messages/s; steps served {m['flooded']:.1%} flooded, "
            f"{m['clean']:.1%} clean; controller CPU {m['cpu_flooded']:.0%} flooded, {m['cpu_clean']:.0%} clean; "
            f"realtime {1 / TS:g} Hz, {duration:g} s windows")
    return [Row('reference flood, control steps served', m['flooded'] * 100, '%', 'the same run without the flood',
                m['clean'] * 100, 0.95, higher_is_better=True, note=note)]


def main() -> None:
    """Print the row."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=5.0, help='wall time of each window [s]')
    parser.add_argument('--warmup', type=float, default=3.0, help='wall time before measuring [s]')
    parser.add_argument('--flood-rate', type=float, default=2000.0, help='bogus reference messages per second')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    exit_on_signals()  # SIGTERM / SIGHUP: the children are stopped on the way out (a kill: by the kernel, spawn)
    emit(rows(duration=args.duration, warmup=args.warmup, flood_rate=args.flood_rate), as_json=args.json)


if __name__ == '__main__':
    main()
