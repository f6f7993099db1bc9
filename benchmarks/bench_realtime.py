"""Benchmark: the experiment in real time, as four processes and composed in one (``pjm_graph``).

The simulator runs in ``mode: realtime`` (a driver: a wall timer of period Ts). ``four``: the four
console scripts as processes, the README's recipe; ``composed``: ``pjm_graph``, the four nodes in
one process on one executor (``--executors``; the rows are one per executor). Each graph gets one
parameter file, runs ``--warmup`` s, then ``--duration`` s of wall time are measured. A listener in
this process (:class:`_realtime.Listener`) notes the arrival of /joint_states (the simulator's
ticks) and of /pjm/error (published by the controller right after its command, same stamp as the
state it answers); its own wake-up latency is in every figure, so they are upper bounds.

* served: the share of the window's periods (wall time / Ts) whose state came and was answered by a
  command (its /pjm/error) at all: a simulator tick the timer missed (a starved process) is a period
  not served, like a state left unanswered;
* late: commands arriving more than Ts after their state (the simulator's next tick has then
  applied the previous command again);
* period jitter: | interval between commands - Ts |, p50 / p99 / max (the row: p99); the
  simulator's tick jitter likewise, from the /joint_states arrivals;
* CPU share of each process over the window, from /proc/<pid>/stat (1.0 = one core), and the load
  average when the measurement began.

Budgets (issue 25): the four processes hold p99 jitter <= 2 ms at 100 Hz and serve >= 99 % at
250 Hz; the composed graph serves >= 99 % at 100 Hz and 250 Hz with p99 jitter <= 0.5 ms and
<= 1 ms. Another rate gets both rows with the issue-13 budgets (99 %, 0.5 ms). Not a test.
``--profile`` runs the four-process controller under cProfile and prints its top functions;
``--fifo N`` runs the graph's processes under ``chrt -f N`` (SCHED_FIFO), as a robot would. DDS
stays on this host (``local_dds_environment``).

    .venv/bin/python benchmarks/bench_realtime.py [--duration 20] [--rates 100,250] [--graphs four,composed]
        [--executors events,single,multi] [--json]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml
from _realtime import Listener, cpu_seconds, exit_on_signals, load_note, percentile, spawn, stop_processes
from _rows import Row, emit
from _scripts import executable

from pjm_sim.engines import local_dds_environment

__all__ = ['BUDGETS', 'GRAPHS', 'figures', 'main', 'measure', 'rows']

NODES = ('pjm_recorder', 'pjm_controller', 'pjm_reference', 'pjm_sim')
GRAPHS = ('four', 'composed')
BUDGETS: dict[tuple[str, float], dict[str, float]] = {
    ('four', 100.0): {'jitter_ms': 2.0},
    ('four', 250.0): {'served': 0.99},
    ('composed', 100.0): {'served': 0.99, 'jitter_ms': 0.5},
    ('composed', 250.0): {'served': 0.99, 'jitter_ms': 1.0},
}
"""The rows of each (graph, rate) and their budgets; other pairs get :data:`_DEFAULT_BUDGET`."""
_DEFAULT_BUDGET = {'served': 0.99, 'jitter_ms': 0.5}


def _params(ts: float, bag: Path) -> dict[str, object]:
    return {
        'pjm_sim': {'ros__parameters': {'mode': 'realtime', 'sample_time': ts}},
        'pjm_controller': {'ros__parameters': {'use_sim_time': True, 'autostart': True, 'sample_time': ts}},
        'pjm_reference': {'ros__parameters': {'use_sim_time': True, 'sample_time': ts, 'duration': 3600.0}},
        'pjm_recorder': {'ros__parameters': {'use_sim_time': True, 'bag_path': str(bag)}},
    }


def _commands(graph: str, executor: str, params: Path, prof_out: Path, *, profile: bool,
              fifo: int | None, record: bool = True) -> dict[str, list[str]]:
    """Process name -> command line of the graph (under ``chrt -f fifo`` when given)."""
    ros = ['--ros-args', '--params-file', str(params)]
    prefix = [] if fifo is None else ['chrt', '-f', str(fifo)]
    if graph == 'composed':
        return {'pjm_graph': [*prefix, str(executable('pjm_graph')), '--executor', executor,
                              *([] if record else ['--no-recorder']), *ros]}
    out = {}
    for name in NODES if record else NODES[1:]:
        cmd = [str(executable(name)), *ros]
        if profile and name == 'pjm_controller':
            cmd = [sys.executable, '-m', 'cProfile', '-o', str(prof_out), *cmd]
        out[name] = [*prefix, *cmd]
    return out


def measure(*, ts: float, duration: float, warmup: float, graph: str = 'four', executor: str = 'events',
            profile: bool = False, fifo: int | None = None, record: bool = True) -> dict[str, Any]:
    """Run ``graph`` at sample time ``ts`` and measure ``duration`` s after ``warmup`` s."""
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import JointState

    listener = Listener(stamped={'joint_states': JointState, 'pjm/error': Vector3Stamped})
    procs: dict[str, subprocess.Popen[bytes]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / 'params.yaml'
        params.write_text(yaml.safe_dump(_params(ts, Path(tmp) / 'bag')))
        prof_out = Path(tmp) / 'controller.prof'
        try:
            for name, cmd in _commands(graph, executor, params, prof_out, profile=profile,
                                            fifo=fifo, record=record).items():
                procs[name] = spawn(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            listener.spin_for(warmup)
            load = load_note()
            cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
            own0, t0 = time.process_time(), time.monotonic()
            listener.recording = True
            listener.spin_for(duration)
            listener.recording = False
            wall = time.monotonic() - t0
            cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
            cpu['listener'] = (time.process_time() - own0) / wall
        finally:
            if graph == 'composed':
                stop_processes([procs.values()])
            else:  # the recorder last: it records everything the others sent
                stop_processes([[p for n, p in procs.items() if n != NODES[0]], [p for n, p in procs.items()
                                                                                 if n == NODES[0]]])
            listener.close()
        top = _profile_summary(prof_out) if profile and prof_out.exists() else ''
    return figures(listener.stamps['joint_states'], listener.stamps['pjm/error'], ts=ts, wall=wall) \
        | {'cpu': cpu, 'load': load, 'profile': top}


def figures(states: dict[int, float], commands: dict[int, float], *, ts: float, wall: float) -> dict[str, Any]:
    """Served / late / rate / jitter from the arrival times (stamp -> wall time) of states and commands."""
    answered = [s for s in states if s in commands]
    latency = [commands[s] - states[s] for s in answered]
    arrivals = sorted(commands.values())
    jitter = [abs((b - a) - ts) for a, b in zip(arrivals, arrivals[1:])]
    sim_ticks = sorted(states.values())
    sim_jitter = [abs((b - a) - ts) for a, b in zip(sim_ticks, sim_ticks[1:])]
    return {
        'ts_s': ts, 'wall_s': wall, 'states': len(states), 'commands': len(commands),
        'state_rate_hz': len(states) / wall, 'control_rate_hz': len(commands) / wall,
        'served': min(len(answered) / max(round(wall / ts), 1), 1.0),
        'answered': len(answered) / max(len(states), 1),
        'late': sum(v > ts for v in latency) / max(len(answered), 1),
        'latency_p50_s': statistics.median(latency) if latency else float('nan'),
        'jitter_p50_s': percentile(jitter, 0.5), 'jitter_p99_s': percentile(jitter, 0.99),
        'jitter_max_s': max(jitter, default=float('nan')),
        'sim_jitter_p99_s': percentile(sim_jitter, 0.99),
    }


def _profile_summary(path: Path, top: int = 15) -> str:
    import io
    import pstats

    out = io.StringIO()
    pstats.Stats(str(path), stream=out).sort_stats('tottime').print_stats(top)
    return out.getvalue()


def _label(graph: str, executor: str) -> str:
    return 'four processes' if graph == 'four' else f'composed graph ({executor} executor)'


def _rows_of(m: dict[str, Any], *, graph: str, executor: str, rate: float, duration: float,
             fifo: int | None, record: bool = True) -> list[Row]:
    cpu = ', '.join(f'{k.removeprefix("pjm_")} {v:.0%}' for k, v in m['cpu'].items())
    note = (f"control {m['control_rate_hz']:.0f} Hz of states {m['state_rate_hz']:.0f} Hz; states answered "
            f"{m['answered']:.1%}; jitter p50 {m['jitter_p50_s'] * 1e3:.3f} / p99 {m['jitter_p99_s'] * 1e3:.3f} / "
            f"max {m['jitter_max_s'] * 1e3:.2f} ms; late {m['late']:.1%}; latency p50 "
            f"{m['latency_p50_s'] * 1e3:.2f} ms; sim tick jitter p99 {m['sim_jitter_p99_s'] * 1e3:.3f} ms; "
            f"CPU {cpu}; {duration:g} s; {m['load']}" + ('' if fifo is None else f'; SCHED_FIFO {fifo}'))
    budget = BUDGETS.get((graph, rate), _DEFAULT_BUDGET)
    name = (f'{_label(graph, executor)}, realtime {rate:g} Hz' + ('' if record else ', no recorder')
            + ('' if fifo is None else f', SCHED_FIFO {fifo}'))
    out = []
    if 'served' in budget:
        out.append(Row(f'{name}, periods served', m['served'] * 100, '%', 'all periods', 100.0, budget['served'],
                       higher_is_better=True, note=note))
    if 'jitter_ms' in budget:
        limit = budget['jitter_ms']
        out.append(Row(f'{name}, p99 period jitter', m['jitter_p99_s'] * 1e3, 'ms', f'the {limit:g} ms budget',
                       limit, 1.0, note='' if 'served' in budget else note))
    return out


def rows(*, duration: float = 5.0, warmup: float = 3.0, rates: tuple[float, ...] = (100.0, 250.0),
         graphs: tuple[str, ...] = GRAPHS, executors: tuple[str, ...] = ('events',),
         profile: bool = False, fifo: int | None = None, record: bool = True) -> list[Row]:
    """The rows of each graph (the composed one once per executor) at each rate."""
    lease = local_dds_environment()
    if fifo is not None:  # the listener too: its wake-up latency is in every figure
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo))
    out = []
    try:
        for graph in graphs:
            for executor in executors if graph == 'composed' else ('',):
                for rate in rates:
                    m = measure(ts=1.0 / rate, duration=duration, warmup=warmup, graph=graph, executor=executor,
                                profile=profile, fifo=fifo, record=record)
                    out += _rows_of(m, graph=graph, executor=executor, rate=rate,
                                    duration=duration, fifo=fifo, record=record)
                    if m['profile']:
                        print(m['profile'], file=sys.stderr)
    finally:
        if lease is not None:
            lease.release()
    return out


def _choices(text: str, allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    values = tuple(v for v in text.split(',') if v)
    bad = [v for v in values if v not in allowed]
    if bad or not values:
        raise SystemExit(f'--{what} {text!r}: use a comma-separated subset of {",".join(allowed)}')
    return values


def main() -> None:
    """Print the rows."""
    from pjm_control.nodes.ros_adapters import EXECUTOR_KINDS

    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=5.0, help='measured wall time per rate [s]')
    parser.add_argument('--warmup', type=float, default=3.0, help='wall time before measuring [s]')
    parser.add_argument('--rates', default='100,250', help='control rates [Hz], comma-separated')
    parser.add_argument('--graphs', default=','.join(GRAPHS), help='four, composed or both, comma-separated')
    parser.add_argument('--executors', default='events', help='executors of the composed graph, comma-separated')
    parser.add_argument('--profile', action='store_true', help='cProfile the four-process controller (stderr)')
    parser.add_argument('--fifo', type=int, metavar='PRIORITY',
                        help='run the graph under chrt -f PRIORITY (SCHED_FIFO, as a robot runs its loop; needs '
                             'CAP_SYS_NICE); the rows then say so')
    parser.add_argument('--no-recorder', action='store_true', help='leave the recorder out (the rows say so)')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    exit_on_signals()  # SIGTERM / SIGHUP: the finally blocks stop the children
    rates = tuple(float(r) for r in args.rates.split(','))
    emit(rows(duration=args.duration, warmup=args.warmup, rates=rates, graphs=_choices(args.graphs, GRAPHS, 'graphs'),
              executors=_choices(args.executors, EXECUTOR_KINDS, 'executors'), profile=args.profile,
              fifo=args.fifo, record=not args.no_recorder),
         as_json=args.json)


if __name__ == '__main__':
    main()
