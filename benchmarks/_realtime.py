"""What the real-time benchmarks share: arrival times, percentiles, CPU shares, processes (not a benchmark).

:class:`Listener` is an rclpy node in the benchmark's own process that takes stamped topics as raw
CDR and notes the wall time (``time.monotonic``, the clock every process of the host shares) at
which each stamp was first taken; its own wake-up latency is in every figure, so figures built
from it are upper bounds. It is spun by the benchmark's own loop (:meth:`Listener.spin_until`),
one thread, so that nothing waits for the GIL.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = ['Listener', 'cpu_seconds', 'exit_on_signals', 'load_note', 'percentile', 'read_line_until', 'spawn',
           'stamp_of', 'stop_processes']

_TICK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (children not included)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def stamp_of(data: bytes) -> int:
    """Header stamp [ns] of a raw stamped message (CDR: 4-byte encapsulation, then sec, nanosec)."""
    sec, nsec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nsec


def percentile(values: Iterable[float], q: float) -> float:
    """The ``q`` quantile (nearest rank, 0 <= q <= 1); NaN for no values."""
    ordered = sorted(values)
    return ordered[min(int(q * len(ordered)), len(ordered) - 1)] if ordered else float('nan')


def load_note() -> str:
    """The 1 / 5 / 15-minute load averages, for a row's note."""
    one, five, fifteen = os.getloadavg()
    return f'load average {one:.2f} / {five:.2f} / {fifteen:.2f} on {os.cpu_count()} CPUs'


class Listener:
    """Arrival times of stamped topics, and of unstamped ones in arrival order, in this process.

    Args:
        stamped: Topic name -> message class, noted by header stamp (first arrival of each stamp, while
            ``recording``; every arrival, in order, in :attr:`sequence`).
        unstamped: Topic name -> message class, every arrival noted (also while not ``recording``),
            in order.
        best_effort: Subscribe best effort (else reliable); depth 1000 either way.
    """

    def __init__(self, *, stamped: dict[str, type], unstamped: dict[str, type] | None = None,
                 best_effort: bool = True) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.stamps: dict[str, dict[int, float]] = {name: {} for name in stamped}
        self.sequence: dict[str, list[tuple[int, float]]] = {name: [] for name in stamped}
        self.arrivals: dict[str, list[float]] = {name: [] for name in unstamped or {}}
        self.recording = False
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('pjm_bench_listener', context=self.context)
        reliability = ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE
        qos = QoSProfile(depth=1000, reliability=reliability)
        for name, cls in stamped.items():
            self.node.create_subscription(cls, name, self._noter(self.stamps[name], self.sequence[name]), qos,
                                          raw=True)
        for name, cls in (unstamped or {}).items():
            self.node.create_subscription(cls, name, self._appender(self.arrivals[name]), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _noter(self, into: dict[int, float], sequence: list[tuple[int, float]]) -> Callable[[bytes], None]:
        def note(data: bytes) -> None:
            stamp, now = stamp_of(data), time.monotonic()
            sequence.append((stamp, now))
            if self.recording:
                into.setdefault(stamp, now)
        return note

    def _appender(self, into: list[float]) -> Callable[[bytes], None]:
        def note(data: bytes) -> None:  # always: an unstamped arrival is matched by time afterwards
            into.append(time.monotonic())
        return note

    def spin_until(self, end: float, *, step_s: float = 0.01) -> None:
        """Take messages until ``time.monotonic()`` reaches ``end``."""
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(left, step_s))

    def spin_for(self, seconds: float) -> None:
        """Take messages for ``seconds``."""
        self.spin_until(time.monotonic() + seconds)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


_LAUNCHER = r'''
import ctypes, os, signal, sys
try:  # PR_SET_PDEATHSIG: the kernel kills this process (and what it execs) when the benchmark dies
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
except (AttributeError, OSError):
    pass
if os.getppid() != int(sys.argv[1]):  # the benchmark died before the request took effect
    os._exit(1)
os.execvp(sys.argv[2], sys.argv[2:])
'''


def spawn(cmd: Sequence[str], **popen: Any) -> subprocess.Popen[Any]:
    """Start ``cmd`` as a child that cannot outlive the benchmark.

    The child runs in a session of its own (its process group: :func:`stop_processes` signals the
    whole group, so whatever it starts goes too), and asks the kernel for SIGKILL when this process
    dies (``PR_SET_PDEATHSIG``, set by a launcher that then execs ``cmd``: the pid stays the child's):
    a benchmark killed by a timeout (SIGKILL) leaves no process behind.
    """
    return subprocess.Popen([sys.executable, '-c', _LAUNCHER, str(os.getpid()), *cmd], start_new_session=True,
                            **popen)


def _signal_group(proc: subprocess.Popen[Any], sig: int) -> None:
    """``sig`` to the process group of ``proc`` (its own session, :func:`spawn`); to ``proc`` alone if it
    has no group of its own."""
    try:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, sig)
            return
    except ProcessLookupError:  # the leader is gone (reaped); its group may not be
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, sig)
        return
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(sig)


def stop_processes(groups: Iterable[Iterable[subprocess.Popen[Any]]], *, timeout_s: float = 20.0) -> dict[int, int]:
    """SIGINT each group of processes in turn and wait for it (SIGKILL after ``timeout_s``), then SIGKILL
    what is left of each process's own process group (:func:`spawn`).

    Returns:
        pid -> exit code (a killed process: its negative signal number).
    """
    codes = {}
    for group in groups:
        group = list(group)
        for proc in group:
            if proc.poll() is None:
                _signal_group(proc, signal.SIGINT)
        for proc in group:
            try:
                codes[proc.pid] = proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                _signal_group(proc, signal.SIGKILL)
                codes[proc.pid] = proc.wait(timeout=10)
            _signal_group(proc, signal.SIGKILL)  # a grandchild still in the group
    return codes


def exit_on_signals() -> None:
    """Turn SIGTERM and SIGHUP into ``SystemExit`` in the main thread, so that every ``finally`` (the one
    that stops the children) runs when the benchmark is terminated."""
    def leave(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, leave)


def read_line_until(proc: subprocess.Popen[Any], wanted: str, *, what: str, timeout_s: float) -> list[str]:
    """The lines ``proc`` printed on its stdout pipe up to and with ``wanted`` (read from the file
    descriptor itself, so that nothing waits in a buffer; the pipe's Python object stays unread).

    Raises:
        RuntimeError: ``proc`` (named ``what``) ended or ``timeout_s`` passed without printing it.
    """
    assert proc.stdout is not None
    fd, data = proc.stdout.fileno(), b''
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        ready, _, _ = select.select([fd], [], [], min(left, 0.5))
        if not ready:
            continue
        chunk = os.read(fd, 65536)
        if not chunk:
            raise RuntimeError(f'{what} ended (exit code {proc.wait()}) before printing {wanted!r}')
        data += chunk
        lines = data.decode(errors='replace').splitlines()
        if wanted in (line.strip() for line in lines):
            return lines
    raise RuntimeError(f'{what} did not print {wanted!r} within {timeout_s:g} s')
