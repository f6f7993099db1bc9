"""Benchmark: the four nodes as separate processes, the simulator in realtime mode (a driver).

Row 5 of issue 13. Starts ``pjm_recorder``, ``pjm_controller``, ``pjm_reference`` and ``pjm_sim``
(``mode: realtime``) from the venv with one parameter file, at Ts = 1 ms and 10 ms, lets the loop
run ``--warmup`` s, then measures ``--duration`` s of wall time. An observer node in this process
takes /joint_states (the simulator's ticks) and /pjm/error (published by the controller right
after its command, same stamp as the state it answers) as raw CDR and notes their arrival times
(``time.monotonic``); its own wake-up latency is in every figure, so they are upper bounds.

* served: the share of the states of the window whose command (its /pjm/error) arrived at all;
* late: commands arriving more than Ts after their state (the simulator's next tick has then
  applied the previous command again);
* control rate: commands per wall second; period jitter: | interval between commands - Ts |,
  p50 / p99 / max;
* CPU share of each process over the window, from /proc/<pid>/stat (1.0 = one core).

Not a test. ``--profile`` runs the controller under cProfile (py-spy needs ptrace) and prints its
top functions. DDS stays on this host (``local_dds_environment``).

    .venv/bin/python benchmarks/bench_realtime.py [--duration 20] [--rates 1000,100] [--json]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml
from _rows import Row, emit
from _scripts import executable

from pjm_sim.engines import local_dds_environment

__all__ = ['main', 'measure', 'rows']

NODES = ('pjm_recorder', 'pjm_controller', 'pjm_reference', 'pjm_sim')
_TICK = os.sysconf('SC_CLK_TCK')


def _params(ts: float, bag: Path) -> dict[str, object]:
    return {
        'pjm_sim': {'ros__parameters': {'mode': 'realtime', 'sample_time': ts}},
        'pjm_controller': {'ros__parameters': {'use_sim_time': True, 'autostart': True, 'sample_time': ts}},
        'pjm_reference': {'ros__parameters': {'use_sim_time': True, 'sample_time': ts, 'duration': 3600.0}},
        'pjm_recorder': {'ros__parameters': {'use_sim_time': True, 'bag_path': str(bag)}},
    }


def _cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (children not included)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def _stamp(data: bytes) -> int:
    """Header stamp [ns] of a raw stamped message (CDR: 4-byte encapsulation, then sec, nanosec)."""
    sec, nsec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nsec


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(int(q * len(ordered)), len(ordered) - 1)] if ordered else float('nan')


class _Observer:
    """Arrival times of the states and of the commands (by stamp), in this process."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import Vector3Stamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.states: dict[int, float] = {}
        self.commands: dict[int, float] = {}
        self.recording = False
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('pjm_bench_observer', context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(JointState, 'joint_states', lambda d: self._note(self.states, d), qos,
                                      raw=True)
        self.node.create_subscription(Vector3Stamped, 'pjm/error', lambda d: self._note(self.commands, d), qos,
                                      raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _note(self, into: dict[int, float], data: bytes) -> None:
        if self.recording:
            into.setdefault(_stamp(data), time.monotonic())

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def measure(*, ts: float, duration: float, warmup: float, profile: bool = False) -> dict[str, Any]:
    """Run the four processes at sample time ``ts`` and measure ``duration`` s after ``warmup`` s."""
    observer = _Observer()
    procs: dict[str, subprocess.Popen[bytes]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / 'params.yaml'
        params.write_text(yaml.safe_dump(_params(ts, Path(tmp) / 'bag')))
        prof_out = Path(tmp) / 'controller.prof'
        try:
            for name in NODES:
                cmd = [str(executable(name)), '--ros-args', '--params-file', str(params)]
                if profile and name == 'pjm_controller':
                    cmd = [sys.executable, '-m', 'cProfile', '-o', str(prof_out), *cmd]
                procs[name] = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                               start_new_session=True)
            observer.spin_for(warmup)
            cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
            own0, t0 = time.process_time(), time.monotonic()
            observer.recording = True
            observer.spin_for(duration)
            observer.recording = False
            wall = time.monotonic() - t0
            cpu = {n: (_cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
            cpu['observer'] = (time.process_time() - own0) / wall
        finally:
            for group in (NODES[1:], NODES[:1]):
                for name in group:
                    if name in procs:
                        procs[name].send_signal(signal.SIGINT)
                for name in group:
                    if name in procs:
                        try:
                            procs[name].wait(timeout=20)
                        except subprocess.TimeoutExpired:
                            procs[name].kill()
                            procs[name].wait(timeout=10)
            observer.close()
        top = _profile_summary(prof_out) if profile and prof_out.exists() else ''
    return _figures(observer.states, observer.commands, ts=ts, wall=wall, cpu=cpu) | {'profile': top}


def _figures(states: dict[int, float], commands: dict[int, float], *, ts: float, wall: float,
             cpu: dict[str, float]) -> dict[str, Any]:
    """Served / late / rate / jitter from the arrival times."""
    answered = [s for s in states if s in commands]
    latency = [commands[s] - states[s] for s in answered]
    arrivals = sorted(commands.values())
    jitter = [abs((b - a) - ts) for a, b in zip(arrivals, arrivals[1:])]
    sim_ticks = sorted(states.values())
    sim_jitter = [abs((b - a) - ts) for a, b in zip(sim_ticks, sim_ticks[1:])]
    return {
        'ts_s': ts, 'wall_s': wall, 'states': len(states), 'commands': len(commands),
        'state_rate_hz': len(states) / wall, 'control_rate_hz': len(commands) / wall,
        'served': len(answered) / max(len(states), 1),
        'late': sum(v > ts for v in latency) / max(len(answered), 1),
        'latency_p50_s': statistics.median(latency) if latency else float('nan'),
        'jitter_p50_s': _percentile(jitter, 0.5), 'jitter_p99_s': _percentile(jitter, 0.99),
        'jitter_max_s': max(jitter, default=float('nan')),
        'sim_jitter_p99_s': _percentile(sim_jitter, 0.99),
        'cpu': cpu,
    }


def _profile_summary(path: Path, top: int = 15) -> str:
    import io
    import pstats

    out = io.StringIO()
    pstats.Stats(str(path), stream=out).sort_stats('tottime').print_stats(top)
    return out.getvalue()


def rows(*, duration: float = 5.0, warmup: float = 3.0, rates: tuple[float, ...] = (1000.0, 100.0),
         profile: bool = False) -> list[Row]:
    """Row 5, per rate: served periods (budget >= 99%) and p99 jitter (budget <= 0.5 ms)."""
    lease = local_dds_environment()
    out = []
    try:
        for rate in rates:
            m = measure(ts=1.0 / rate, duration=duration, warmup=warmup, profile=profile)
            cpu = ', '.join(f'{k.removeprefix("pjm_")} {v:.0%}' for k, v in m['cpu'].items())
            note = (f"control {m['control_rate_hz']:.0f} Hz of states {m['state_rate_hz']:.0f} Hz; jitter p50 "
                    f"{m['jitter_p50_s'] * 1e3:.3f} / p99 {m['jitter_p99_s'] * 1e3:.3f} / max "
                    f"{m['jitter_max_s'] * 1e3:.2f} ms; late {m['late']:.1%}; latency p50 "
                    f"{m['latency_p50_s'] * 1e3:.2f} ms; sim tick jitter p99 {m['sim_jitter_p99_s'] * 1e3:.3f} ms; "
                    f"CPU {cpu}; {duration:g} s")
            out.append(Row(f'realtime {rate:g} Hz, periods served', m['served'] * 100, '%', 'all periods', 100.0,
                           0.99, higher_is_better=True, note=note))
            out.append(Row(f'realtime {rate:g} Hz, p99 period jitter', m['jitter_p99_s'] * 1e3, 'ms',
                           'the 0.5 ms budget', 0.5, 1.0))
            if m['profile']:
                print(m['profile'], file=sys.stderr)
    finally:
        if lease is not None:
            lease.release()
    return out


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=5.0, help='measured wall time per rate [s]')
    parser.add_argument('--warmup', type=float, default=3.0, help='wall time before measuring [s]')
    parser.add_argument('--rates', default='1000,100', help='control rates [Hz], comma-separated')
    parser.add_argument('--profile', action='store_true', help='cProfile the controller (stderr)')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    rates = tuple(float(r) for r in args.rates.split(','))
    emit(rows(duration=args.duration, warmup=args.warmup, rates=rates, profile=args.profile), as_json=args.json)


if __name__ == '__main__':
    main()
