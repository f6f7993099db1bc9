"""Benchmark: ``pjm_controller`` alone, fed by a robot at a fixed rate -- does every state get its command?

On a robot the controller is the one process that must keep up with the driver's /joint_states
(commonly 100-500 Hz, up to 1 kHz with ros2_control). This benchmark plays the robot and the
reference, in its own process: at each period k (a deadline of ``time.monotonic``, one thread) it
publishes /joint_states (the youBot's eight joints), /ee_pose, /pjm/reference and
/pjm/reference_velocity stamped k Ts (the CDR bytes of :mod:`pjm_sim.recording`'s packers; the
positions move a little every period so that the estimator works), and notes when each command
arrives. ``pjm_controller`` runs as its console script with ``autostart``, best-effort state
subscriptions as on a robot, ``sample_time`` = Ts.

* answered: the share of the published states whose step came back (its /pjm/error, stamped
  like the state);
* state-to-command latency: from just before the state's first message was published to the
  arrival of its command on /velocity_controller/commands (the command carries no stamp: the i-th
  command is that of the step of the i-th /pjm/error, published right after it; :func:`figures`);
  p50 / p99 / max. This process's own wake-up latency is in it: an upper bound. Where the robot
  could not send at the rate (this process starved), the note says which share it reached.
* keeps up: the highest rate at which >= 99 % are answered with a p99 latency <= one period.

Rows (issue 25): at 1 kHz, >= 99 % answered and p99 latency <= 1 ms. The other rates of
``--rates`` (default 250, 500, 1000, 2000 Hz) are in the note. Not a test.

    .venv/bin/python benchmarks/bench_controller_node.py [--duration 3] [--rates 250,500,1000,2000] [--json]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from _realtime import Listener, cpu_seconds, exit_on_signals, load_note, percentile, spawn, stop_processes
from _rows import Row, emit
from _scripts import executable

from pjm_control import interface as itf
from pjm_control.controller_params import ControllerParams
from pjm_sim.engines import local_dds_environment

__all__ = ['ROW_RATE', 'Robot', 'figures', 'main', 'measure', 'rows']

ROW_RATE = 1000.0
LATENCY_BUDGET_S = 1e-3
_Q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.6, -1.2, 0.6, 0.0])
_P0 = np.array([0.45, 0.0, 0.33])


class Robot:
    """The benchmark's publishers: one state and its references per call of :meth:`publish`."""

    def __init__(self, node: Any, *, sample_time: float) -> None:
        from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped
        from sensor_msgs.msg import JointState

        from pjm_control.nodes.ros_adapters import qos_profile
        from pjm_sim.recording import (
            JointStateSerializer,
            PointStampedSerializer,
            PoseStampedSerializer,
            Vector3StampedSerializer,
        )

        state, command = qos_profile(itf.QOS_STATE), qos_profile(itf.QOS_COMMAND)
        self._pubs = [node.create_publisher(JointState, 'joint_states', state),
                      node.create_publisher(PoseStamped, 'ee_pose', state),
                      node.create_publisher(PointStamped, 'pjm/reference', command),
                      node.create_publisher(Vector3Stamped, 'pjm/reference_velocity', command)]
        self._packers = (JointStateSerializer(), PoseStampedSerializer(), PointStampedSerializer(),
                         Vector3StampedSerializer())
        self._names = list(ControllerParams().joint_names)
        self._ts = sample_time
        self.sent: dict[int, float] = {}
        self.recording = False

    def matched(self) -> bool:
        """Every publisher has its subscriber (the controller's)."""
        return all(p.get_subscription_count() > 0 for p in self._pubs)

    def publish(self, k: int) -> None:
        """State k: q and chi move on a slow sine (the PJM update sees a motion), the goal 5 cm away."""
        t = itf.step_stamp_ns(k, self._ts)
        s = math.sin(2.0 * math.pi * 0.5 * k * self._ts)
        q = _Q0 + 0.01 * s
        chi = _P0 + 0.005 * s
        js, pose, ref, refv = self._packers
        data = (js(t, self._names, q, np.zeros(len(q))), pose(t, 'odom', chi, (0.0, 0.0, 0.0, 1.0)),
                ref(t, 'odom', _P0 + 0.05), refv(t, 'odom', (0.0, 0.0, 0.0)))
        sent = time.monotonic()
        for pub, raw in zip(self._pubs, data):
            pub.publish(raw)
        if self.recording:
            self.sent[t] = sent


def _params(ts: float) -> dict[str, object]:
    return {'pjm_controller': {'ros__parameters': {'autostart': True, 'sample_time': ts, 'state_timeout': 30.0}}}


def measure(*, rate: float, duration: float, warmup: float, fifo: int | None = None) -> dict[str, Any]:
    """Start the controller, feed it at ``rate`` for ``warmup`` + ``duration`` s, measure the last ``duration``."""
    from geometry_msgs.msg import Vector3Stamped
    from std_msgs.msg import Float64MultiArray

    ts = 1.0 / rate
    listener = Listener(stamped={'pjm/error': Vector3Stamped},
                        unstamped={'velocity_controller/commands': Float64MultiArray}, best_effort=False)
    robot = Robot(listener.node, sample_time=ts)
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / 'params.yaml'
        params.write_text(yaml.safe_dump(_params(ts)))
        prefix = [] if fifo is None else ['chrt', '-f', str(fifo)]
        proc = spawn([*prefix, str(executable('pjm_controller')), '--ros-args', '--params-file', str(params)],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60.0
            # every publisher matched both ways before the first state: the i-th command is the i-th step's
            while not robot.matched() or not all(sub.get_publisher_count() for sub in listener.node.subscriptions):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError('pjm_controller did not come up within 60 s')
                listener.spin_for(0.05)
            k, start = 0, time.monotonic()
            cpu0 = t0 = None
            while (now := time.monotonic()) < start + warmup + duration:
                if cpu0 is None and now >= start + warmup:
                    cpu0, t0, load = cpu_seconds(proc.pid), now, load_note()
                    robot.recording = listener.recording = True
                robot.publish(k)
                k += 1
                # the next deadline; a late loop skips the periods it missed, as a driver's timer does
                due = start + k * ts
                if due < time.monotonic():
                    k = math.ceil((time.monotonic() - start) / ts)
                    due = start + k * ts
                listener.spin_until(due, step_s=ts)
            robot.recording = False
            listener.spin_for(0.2)  # the last commands
            listener.recording = False
            assert t0 is not None and cpu0 is not None
            wall = time.monotonic() - 0.2 - t0
            cpu = (cpu_seconds(proc.pid) - cpu0) / wall
        finally:
            stop_processes([[proc]])
            listener.close()
    return figures(robot.sent, listener.sequence['pjm/error'], listener.arrivals['velocity_controller/commands'],
                   ts=ts, wall=wall) | {'cpu': cpu, 'load': load}


def figures(sent: dict[int, float], errors: list[tuple[int, float]], commands: list[float], *, ts: float,
            wall: float) -> dict[str, Any]:
    """Answered share and latency from the publish times of the window (stamp -> time) and every
    /pjm/error (stamp, time) and command (time) that arrived, in order.

    The controller publishes one command and then one /pjm/error per step, both reliable, and the
    listener heard both from the first step on: the i-th command is that of the i-th /pjm/error's
    step. A step whose command had not come when the benchmark stopped counts with its /pjm/error
    arrival instead (``unpaired``).
    """
    command_of = {stamp: commands[i] for i, (stamp, _) in enumerate(errors[:len(commands)])}
    error_of = dict(reversed(errors))  # the first arrival of each stamp
    answered = [s for s in sent if s in error_of]
    latency = [command_of.get(s, error_of[s]) - sent[s] for s in answered]
    return {
        'ts_s': ts, 'wall_s': wall, 'states': len(sent), 'state_rate_hz': len(sent) / wall,
        'answered': len(answered) / max(len(sent), 1), 'unpaired': sum(s not in command_of for s in answered),
        'latency_p50_s': percentile(latency, 0.5), 'latency_p99_s': percentile(latency, 0.99),
        'latency_max_s': max(latency, default=float('nan')),
    }


def _keeps_up(m: dict[str, Any]) -> bool:
    return m['answered'] >= 0.99 and m['latency_p99_s'] <= m['ts_s']


def _summary(rate: float, m: dict[str, Any]) -> str:
    reached = m['state_rate_hz'] * m['ts_s']
    return (f"{rate:g} Hz: {m['answered']:.1%} of {m['states']} answered ({m['state_rate_hz']:.0f} states/s sent"
            + (f': the robot reached only {reached:.0%} of the rate' if reached < 0.95 else '') + '), '
            f"latency p50 {m['latency_p50_s'] * 1e3:.2f} / p99 {m['latency_p99_s'] * 1e3:.2f} / max "
            f"{m['latency_max_s'] * 1e3:.1f} ms"
            + (f" ({m['unpaired']} to /pjm/error)" if m['unpaired'] else '') + f", controller CPU {m['cpu']:.0%}")


def rows(*, duration: float = 3.0, warmup: float = 1.0, rates: tuple[float, ...] = (250.0, 500.0, 1000.0, 2000.0),
         fifo: int | None = None) -> list[Row]:
    """The 1 kHz rows (or the rate of ``rates`` nearest to it), the other rates in the note."""
    lease = local_dds_environment()
    if fifo is not None:  # the robot too: its wake-up latency is in every figure
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo))
    try:
        measured = {rate: measure(rate=rate, duration=duration, warmup=warmup, fifo=fifo) for rate in rates}
    finally:
        if lease is not None:
            lease.release()
    row_rate = min(rates, key=lambda r: abs(r - ROW_RATE))
    m = measured[row_rate]
    kept = [r for r in sorted(measured) if _keeps_up(measured[r])]
    note = (f"keeps up (>= 99 % answered, p99 latency <= one period) to {kept[-1]:g} Hz" if kept
            else 'keeps up at none of the rates') + '; ' + '; '.join(_summary(r, measured[r]) for r in rates) \
        + f"; {duration:g} s per rate; {m['load']}" + ('' if fifo is None else f'; SCHED_FIFO {fifo}')
    budget_ms = LATENCY_BUDGET_S * 1e3
    name = f'controller node alone at {row_rate:g} Hz' + ('' if fifo is None else f', SCHED_FIFO {fifo}')
    return [Row(f'{name}, states answered', m['answered'] * 100, '%',
                'states sent', 100.0, 0.99, higher_is_better=True, note=note),
            Row(f'{name}, p99 state-to-command latency',
                m['latency_p99_s'] * 1e3, 'ms', f'the {budget_ms:g} ms budget', budget_ms, 1.0)]


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=3.0, help='measured wall time per rate [s]')
    parser.add_argument('--warmup', type=float, default=1.0, help='wall time fed before measuring [s]')
    parser.add_argument('--rates', default='250,500,1000,2000', help='state rates [Hz], comma-separated')
    parser.add_argument('--fifo', type=int, metavar='PRIORITY',
                        help='run the controller and the robot under SCHED_FIFO PRIORITY (chrt -f; needs '
                             'CAP_SYS_NICE); the rows then say so')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    exit_on_signals()  # SIGTERM / SIGHUP: the finally blocks stop the children
    emit(rows(duration=args.duration, warmup=args.warmup, rates=tuple(float(r) for r in args.rates.split(',')),
              fifo=args.fifo), as_json=args.json)


if __name__ == '__main__':
    main()
