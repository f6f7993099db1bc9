"""The bag writer: a :class:`rosbags.rosbag2.Writer` with the interface topics and durability.

Every message goes through rosbags' public ``Writer.write``. Durability (README, "How a run can
fail") needs one thing rosbags' public API does not offer, putting the pending messages on disk
before the bag closes: :func:`~pjm_sim.recording.storage.flush_storage` does it with rosbags' storage
internals (the only place that touches them, written for rosbags
:data:`~pjm_sim.recording.storage.ROSBAGS_INTERNALS`, checked when a bag opens); it also gives the
way to abandon the file when the disk is full (:class:`~pjm_sim.recording.DiskFullError`: the bag
stays unclosed, recoverable).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import sqlite3
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType

import yaml
from rosbags.interfaces import Connection as BagConnection
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

from pjm_control.interface import TOPICS, QosSpec, topic
from pjm_sim.recording.errors import BagExistsError, DiskFullError, RecordingError
from pjm_sim.recording.messages import _typestore
from pjm_sim.recording.storage import ROSBAGS_INTERNALS, flush_storage

__all__ = ['FLUSH_PERIOD_NS', 'OPEN_METADATA_FILE', 'ROSBAGS_INTERNALS', 'BagWriter', 'offered_qos']

FLUSH_PERIOD_NS = 500_000_000
"""Bag time after which the pending chunk is put on disk: a kill loses less than this plus one step."""
OPEN_METADATA_FILE = 'custom_data.open.yaml'
"""In an open bag: the custom metadata set so far, for :func:`~pjm_sim.recording.recover_bag`; removed at close."""
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration as Jazzy writes it


def offered_qos(spec: QosSpec) -> Qos:
    """The rosbag2 offered-QoS entry of a publisher with ``spec`` (keep-last, no deadline)."""
    reliability = QosReliability.RELIABLE if spec.reliable else QosReliability.BEST_EFFORT
    durability = QosDurability.TRANSIENT_LOCAL if spec.transient_local else QosDurability.VOLATILE
    return Qos(history=QosHistory.KEEP_LAST, depth=spec.depth, reliability=reliability,
               durability=durability, deadline=_INFINITE, lifespan=_INFINITE,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INFINITE,
               avoid_ros_namespace_conventions=False)


class BagWriter:
    """One new rosbag2 bag (version 9), open from construction until :meth:`close` or the ``with`` exit.

    Args:
        path: Bag directory to create; it must not exist (missing parents are created).
        topics: Interface topic names to register (default: all of :data:`~pjm_control.interface.TOPICS`;
            the viewer topics, :data:`~pjm_control.interface.VIEW_TOPICS`, when named).
        storage: ``'mcap'`` (Jazzy's default) or ``'sqlite3'``.
        custom_metadata: Initial rosbag2 ``custom_data``; more with :meth:`set_custom_metadata`.

    Raises:
        BagExistsError: ``path`` exists (nothing is touched).
        RecordingError: an unknown topic or storage.
    """

    def __init__(self, path: str | Path, *, topics: Iterable[str] | None = None, storage: str = 'mcap',
                 custom_metadata: Mapping[str, str] | None = None) -> None:
        self.path = Path(path)
        if storage not in STORAGES:
            raise RecordingError(f"storage {storage!r}: use 'mcap' or 'sqlite3'")
        try:
            specs = [topic(name) for name in (topics if topics is not None else [t.name for t in TOPICS])]
        except KeyError as exc:
            raise RecordingError(f'topics: {exc.args[0]}') from None
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        except WriterError:
            raise BagExistsError.at(self.path) from None
        self._closed = False
        self._open = False
        self._pending = 0  # messages not yet on disk
        self._chunk_start: int | None = None  # bag time of the first of them
        self._flushed = False
        for key, value in (custom_metadata or {}).items():
            self.set_custom_metadata(key, value)
        self._broken = False  # the disk filled up: nothing more is written
        try:
            self._writer.open()
        except WriterError:  # the path appeared meanwhile
            raise BagExistsError.at(self.path) from None
        except OSError as exc:
            shutil.rmtree(self.path, ignore_errors=True)  # it did not exist: nothing half-written stays
            raise (DiskFullError.at(self.path) if _full(exc) else exc) from None
        self._open = True
        try:
            self._storage = flush_storage(self._writer.storage)
            self._store = _typestore()
            self._connections = {t.name: self._writer.add_connection(t.name, t.msgtype, typestore=self._store,
                                                                     offered_qos_profiles=[offered_qos(t.qos)])
                                 for t in specs}
            self._counts = dict.fromkeys(self._connections, 0)
            self._save_open_metadata()
        except (RecordingError, OSError) as exc:
            self._closed = True
            with contextlib.suppress(Exception):
                self._writer.close()
            if hasattr(self, '_storage'):
                with contextlib.suppress(OSError, sqlite3.Error):
                    self._storage.abandon()  # the file is closed even where the close above failed
            shutil.rmtree(self.path, ignore_errors=True)  # it did not exist: nothing half-written stays
            raise (DiskFullError.at(self.path) if isinstance(exc, OSError) and _full(exc) else exc) from None

    @property
    def message_count(self) -> dict[str, int]:
        """Messages written so far, per registered topic (a copy)."""
        return dict(self._counts)

    def set_custom_metadata(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry; it is written when the bag closes.

        Raises:
            RecordingError: ``value`` is not a string, or the bag is closed.
        """
        if self._closed:
            raise RecordingError(f'custom metadata {key!r}: bag {str(self.path)!r} is closed; set it before')
        try:
            self._writer.set_custom_data(key, value)
        except WriterError:
            raise RecordingError(f'custom metadata {key!r}: the value must be a string, got '
                                 f'{type(value).__name__}; convert it first (e.g. json.dumps)') from None
        if self._open:
            try:
                self._save_open_metadata()
            except OSError as exc:
                raise self._failed(exc) from None

    def _save_open_metadata(self) -> None:
        """Write the custom metadata so far beside the storage file, atomically and fsynced."""
        target = self.path / OPEN_METADATA_FILE
        tmp = target.with_suffix('.tmp')
        with tmp.open('w', encoding='utf-8') as f:
            yaml.safe_dump(dict(self._writer.custom_data), f, default_flow_style=False, allow_unicode=True)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(target)
        _fsync_dir(self.path)

    def write_raw(self, topic_name: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write CDR bytes (encapsulation header included) as they are, e.g. from a raw subscription."""
        self._append(int(timestamp_ns), [(self._connection(topic_name), topic_name, data)])

    def write(self, topic_name: str, timestamp_ns: int, msg: object) -> None:
        """Serialize a typestore message (:class:`~pjm_sim.recording.MessageFactory`) as little-endian CDR
        and write it."""
        connection = self._connection(topic_name)
        data = self._store.serialize_cdr(msg, connection.msgtype, little_endian=True)
        self._append(int(timestamp_ns), [(connection, topic_name, data)])

    def write_step(self, timestamp_ns: int, messages: Iterable[tuple[str, bytes | memoryview]]) -> None:
        """Write ``(topic, CDR bytes)`` pairs at one bag time, in order: the bag is the one
        :meth:`write_raw` of each would give, for less per message (one state of the core engine)."""
        connection = self._connection
        self._append(int(timestamp_ns), [(connection(name), name, data) for name, data in messages])

    def _append(self, timestamp: int, items: list[tuple[BagConnection, str, bytes | memoryview]]) -> None:
        """Write messages of one bag time; first flush the pending ones when a new bag time begins
        after the first one, or :data:`FLUSH_PERIOD_NS` after the oldest pending one (so whole steps
        stay together)."""
        if not items:
            return
        if self._broken:
            raise DiskFullError.at(self.path)
        start = self._chunk_start
        if start is not None and timestamp != start and (not self._flushed or
                                                          timestamp - start >= FLUSH_PERIOD_NS):
            self.flush()
        if self._chunk_start is None:
            self._chunk_start = timestamp
        write = self._writer.write
        try:
            for connection, _, data in items:
                write(connection, timestamp, data)
        except OSError as exc:  # a chunk cut by size
            raise self._failed(exc) from None
        counts = self._counts
        for _, name, _ in items:
            counts[name] += 1
        self._pending += len(items)

    def flush(self) -> None:
        """Put every message written so far on disk, fsynced
        (:func:`~pjm_sim.recording.storage.flush_storage`). Called by the writer itself (see
        :data:`FLUSH_PERIOD_NS`); a node may also call it on a wall timer. A no-op when nothing is
        pending or the bag is closed."""
        if self._closed or not self._pending:
            return
        if self._broken:
            raise DiskFullError.at(self.path)
        try:
            self._storage.flush()
            if not self._flushed:
                _fsync_dir(self.path)  # the storage file's directory entry
        except (OSError, sqlite3.OperationalError) as exc:
            raise self._failed(exc) from None
        self._flushed = True
        self._pending = 0
        self._chunk_start = None

    def _connection(self, topic_name: str) -> BagConnection:
        if self._closed:
            raise RecordingError(f'{topic_name}: bag {str(self.path)!r} is closed')
        try:
            return self._connections[topic_name]
        except KeyError:
            raise RecordingError(f'{topic_name!r} is not registered in bag {str(self.path)!r}; give it in '
                                 f'topics= (registered: {", ".join(self._connections)})') from None

    def _failed(self, exc: OSError | sqlite3.OperationalError) -> BaseException:
        """``exc`` as :class:`DiskFullError` (the writer writes nothing more) if the disk is full."""
        if not _full(exc):
            return exc
        self._broken = True
        return DiskFullError.at(self.path)

    def close(self) -> None:
        """Write ``metadata.yaml`` (counts, custom metadata) and close the storage; idempotent. After a
        :class:`DiskFullError` the storage is closed as it is, unclosed, for recovery.

        Raises:
            DiskFullError: the disk filled up while closing (the bag is left unclosed, recoverable).
        """
        if self._closed:
            return
        self._closed = True
        if not self._broken:
            try:
                self._writer.close()
            except (OSError, sqlite3.OperationalError) as exc:
                failed = self._failed(exc)
                if not self._broken:
                    raise
                (self.path / 'metadata.yaml').unlink(missing_ok=True)  # half-written: the bag stays unclosed
                with contextlib.suppress(OSError, sqlite3.Error):
                    self._storage.abandon()
                raise failed from None
            (self.path / OPEN_METADATA_FILE).unlink(missing_ok=True)
            return
        with contextlib.suppress(OSError, sqlite3.Error):
            self._storage.abandon()

    def __enter__(self) -> BagWriter:
        """The open writer."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag, also when an exception (or Ctrl-C) is propagating."""
        self.close()


def _full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk is full (sqlite3 says so in words)."""
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    return isinstance(exc, sqlite3.OperationalError) and 'full' in str(exc)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
