"""The core engine's bag, written by a child process: the loop hands over rows, the other core packs and writes.

:class:`BagProcess` forks a writer before the simulator exists (so the child inherits the imported
modules and no physics client or GUI thread). The loop sends it each state's row
(:class:`~pjm_sim.engines.steps.StepLayout`, ``width`` float64 numbers) through a pipe, one write
each (the system call releases the GIL); the child turns the rows into the same messages, packed by
:class:`~pjm_sim.engines.step_messages.StepMessages`, and writes them with the same
:class:`~pjm_sim.recording.BagWriter` the loop used to call itself: the bag is byte-identical, its
flushes (every :data:`~pjm_sim.recording.FLUSH_PERIOD_NS` of bag time) and its errors the same.

What can fail, and what is kept:

- The bag cannot open (it exists, the disk is full): the child says so before the loop starts and
  :meth:`BagProcess.open` raises the same error in the loop's process (nothing is left behind).
- A write fails in the child (a full disk): the next :meth:`BagProcess.put` raises its error.
- The loop's process is killed: the child reads the end of the pipe, puts every row it received
  on disk and exits leaving the bag unclosed, as the kill would have (``pjm report`` recovers it).
  The pipe holds at most :data:`PIPE_BYTES` (about 20 rows of the default layout): a kill of both
  processes loses at most that beyond the writer's own bound.
- Ctrl-C, SIGTERM to the process group, SIGHUP: the child ignores them (it is in the loop's process
  group) and closes the bag once the loop has stopped and sent the final metadata, or, if the loop's
  process died of the signal, flushes and leaves the bag unclosed as above.
"""

from __future__ import annotations

import contextlib
import fcntl
import gc
import os
import pickle
import signal
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from pjm_control import interface as itf
from pjm_sim.engines.step_messages import StepMessages
from pjm_sim.engines.steps import FloatArray, StepLayout
from pjm_sim.recording import BagWriter, RecordingError
from pjm_sim.run_config import RunConfig
from pjm_sim.scenarios import make_reference
from pjm_sim.visualization import RobotModel

__all__ = ['PIPE_BYTES', 'BagProcess']

PIPE_BYTES = 16384
"""Capacity asked of the row pipe (Linux: F_SETPIPE_SZ): the rows the writer may lag behind the loop."""
_HEADER, _ROW, _END = b'H', b'R', b'E'
_LENGTH = struct.Struct('<Q')


class BagProcess:
    """A child process writing the bag of one core run from the rows the loop sends.

    Args:
        config: The run's parameters.
        bag_path: The bag to create (it must not exist).
        metadata: The bag's initial custom metadata.

    Use: construct before the simulator exists, :meth:`open` once its joints are known (raises what
    :class:`~pjm_sim.recording.BagWriter` raises), :meth:`put` each row, :meth:`close` with the final
    metadata (or leave the ``with`` block: the bag is closed with what it has).
    """

    def __init__(self, config: RunConfig, bag_path: Path, *, metadata: Mapping[str, str] | None) -> None:
        self.path = Path(bag_path)
        rows_r, rows_w = os.pipe()
        status_r, status_w = os.pipe()
        with contextlib.suppress(OSError, AttributeError):
            fcntl.fcntl(rows_w, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        # Whatever the parent holds stays out of the child's garbage collector: collecting an inherited
        # object whose threads did not survive the fork (an rclpy node's, in a process that ran the node
        # graph before) crashed the writer with a segmentation fault.
        gc.freeze()
        pid = os.fork()
        if pid != 0:
            gc.unfreeze()
        if pid == 0:  # the writer: never returns into the caller's stack
            code = 1
            try:
                os.close(rows_w)
                os.close(status_r)
                code = _writer(config, self.path, dict(metadata or {}), rows_r, status_w)
            finally:
                os._exit(code)
        os.close(rows_r)
        os.close(status_w)
        self._pid: int | None = pid
        self._rows = rows_w
        self._status = os.fdopen(status_r, 'rb')
        self._closed = False
        self._opened = False

    def open(self, *, layout: StepLayout, joint_names: Sequence[str], urdf_path: Path, n_steps: int) -> None:
        """Tell the writer what the rows hold and open the bag; raises the writer's error if it cannot."""
        header = pickle.dumps({'layout': layout, 'joint_names': tuple(joint_names), 'urdf_path': str(urdf_path),
                               'n_steps': n_steps})
        self._opened = True
        self._send(_HEADER + _LENGTH.pack(len(header)) + header)
        self._expect('ready')

    def put(self, row: FloatArray) -> None:
        """Hand over the next state's row (blocks only while the pipe is full)."""
        self._send(_ROW + row.tobytes())

    def close(self, metadata: Mapping[str, str] | None = None) -> None:
        """Set the final custom metadata, let the writer close the bag and wait for it; idempotent.

        Raises:
            RecordingError (or its subclasses): the writer's error, e.g. a full disk at close.
        """
        if self._closed:
            return
        self._closed = True
        if not self._opened:  # the run stopped before the bag existed: the writer leaves without one
            os.close(self._rows)
            self._reap()
            return
        try:
            data = pickle.dumps(dict(metadata or {}))
            self._send(_END + _LENGTH.pack(len(data)) + data)
            os.close(self._rows)
            self._expect('closed')
        finally:
            self._reap()

    def _send(self, data: bytes) -> None:
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._rows, view):]
        except BrokenPipeError:  # the writer stopped: its status says why
            self._closed = True
            with contextlib.suppress(OSError):
                os.close(self._rows)
            try:
                self._expect('never')
            finally:
                self._reap()

    def _expect(self, word: str) -> None:
        try:
            status = pickle.load(self._status)
        except (EOFError, pickle.UnpicklingError):
            status = RecordingError(f'the bag writer of {str(self.path)!r} died (see its output above)')
        if isinstance(status, BaseException):
            raise status
        if status != word:
            raise RecordingError(f'the bag writer of {str(self.path)!r} said {status!r}, expected {word!r}')

    def _reap(self) -> None:
        if self._pid is not None:
            os.waitpid(self._pid, 0)
            self._pid = None
        self._status.close()

    def __enter__(self) -> BagProcess:
        """The writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag with what it has, also when an exception (or Ctrl-C) is propagating."""
        if exc_type is None:
            self.close()
            return
        with contextlib.suppress(RecordingError, OSError):
            self.close()


def _writer(config: RunConfig, path: Path, metadata: dict[str, str], rows_fd: int, status_fd: int) -> int:
    """The child: open the bag, write the rows, close it; its exit code."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the loop decides; its end is the pipe's end
        signal.signal(sig, signal.SIG_IGN)
    status = os.fdopen(status_fd, 'wb', buffering=0)
    source = os.fdopen(rows_fd, 'rb', buffering=1 << 16)
    if source.read(1) != _HEADER:  # the run stopped before its bag was opened
        return 0
    try:
        header = pickle.loads(_read(source, _LENGTH.unpack(_read(source, _LENGTH.size))[0]))
        layout: StepLayout = header['layout']
        messages = StepMessages(config, RobotModel.from_urdf(Path(header['urdf_path']), frame_id=config.sim.frame_id),
                                layout, header['joint_names'])
        bag = BagWriter(path, topics=config.recorded_topics(), storage=config.recorder.storage,
                        custom_metadata=metadata)
    except BaseException as exc:
        _say(status, exc)
        return 1
    _say(status, 'ready')
    try:
        word = _write_rows(source, bag, messages, config, layout, header['n_steps'])
    except BaseException as exc:
        with contextlib.suppress(Exception):
            bag.close()
        _say(status, exc)
        return 1
    _say(status, word)
    return 0


def _write_rows(source: IO[bytes], bag: BagWriter, messages: StepMessages, config: RunConfig, layout: StepLayout,
                n_steps: int) -> str:
    """Write every row until the end message ('closed') or the end of the pipe ('unclosed': the loop's
    process died; everything received is flushed, the bag left for recovery)."""
    size = layout.width * 8
    ts = config.sim.sample_time
    k = 0
    while True:
        tag = source.read(1)
        if tag == _ROW:
            data = source.read(size)
            if len(data) < size:
                break
            row = np.frombuffer(data, dtype=np.float64)
            if k == 0:  # the markers' planned path: the reference of the run's initial pose
                messages.start(make_reference(config.scenario, row[layout.fields['ee_position']], sample_time=ts),
                               n_steps)
            stamp = itf.step_stamp_ns(k, ts)
            bag.write_step(stamp, messages(stamp, row))
            k += 1
        elif tag == _END:
            final: dict[str, Any] = pickle.loads(_read(source, _LENGTH.unpack(_read(source, _LENGTH.size))[0]))
            for key, value in final.items():
                bag.set_custom_metadata(key, value)
            bag.close()
            return 'closed'
        else:
            break
    bag.flush()
    return 'unclosed'


def _read(source: IO[bytes], n: int) -> bytes:
    data = source.read(n)
    if len(data) < n:
        raise EOFError('the loop ended before the bag was opened')
    return data


def _say(status: IO[bytes], what: object) -> None:
    try:
        data = pickle.dumps(what)
    except Exception:
        data = pickle.dumps(RecordingError(f'{type(what).__name__}: {what}'))
    with contextlib.suppress(OSError):
        status.write(data)
