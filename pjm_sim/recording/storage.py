"""The bag flush: the one use of rosbags' storage-writer internals (:func:`flush_storage`).

rosbags' public Writer API cannot put the pending messages on disk before the bag closes, which a
run's durability needs (a kill loses at most :data:`~pjm_sim.recording.FLUSH_PERIOD_NS` of bag
time). :func:`flush_storage` does it with ``McapWriter.close_chunk``, ``.bio`` and ``.chunk`` (MCAP)
and ``Sqlite3Writer.conn`` (sqlite3), written for rosbags :data:`ROSBAGS_INTERNALS` and checked
when a bag opens, so that another rosbags fails with one clear line instead of losing data quietly.
It also writes each MCAP chunk's CRC-32 (rosbags writes 0), which
:mod:`~pjm_sim.recording.integrity` checks.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable
from typing import NamedTuple

from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from pjm_sim.recording.errors import RecordingError

__all__ = ['ROSBAGS_INTERNALS', 'Storage', 'flush_storage']

ROSBAGS_INTERNALS = '0.11'
"""The rosbags release whose storage internals :func:`flush_storage` was written for (0.10 and 0.11 have them)."""
_CHUNK_CRC_OFFSET = 1 + 8 + 8 + 8 + 8  # MCAP chunk record: opcode, length, start, end, uncompressed size
_CRC = struct.Struct('<I')


class Storage(NamedTuple):
    """How to put a storage file's messages on disk, and how to give it up."""

    flush: Callable[[], None]  # put every message written so far on disk, fsynced
    abandon: Callable[[], None]  # close the file as it is, unclosed (a full disk): recoverable


def flush_storage(storage: object) -> Storage:
    """How to flush ``storage`` and how to abandon it. Flushing puts everything written on disk,
    fsynced: MCAP closes its pending chunk, sqlite3 commits (its default synchronous=FULL syncs the
    commit). Every MCAP chunk gets its CRC-32 written (rosbags leaves it 0), the check
    :mod:`~pjm_sim.recording.integrity` reads. Abandoning closes the file without its summary.

    The only use of rosbags' storage internals (written for rosbags :data:`ROSBAGS_INTERNALS`).

    Raises:
        RecordingError: this rosbags' storage writer lacks them (another rosbags version).
    """
    if isinstance(storage, McapWriter) and all(hasattr(storage, name) for name in ('close_chunk', 'bio', 'chunk')):
        close_chunk = storage.close_chunk

        def close_chunk_with_crc() -> None:  # rosbags writes the chunk's uncompressed_crc as 0
            data = storage.chunk.bio.getvalue()
            start = storage.bio.tell()
            close_chunk()
            end = storage.bio.tell()
            storage.bio.seek(start + _CHUNK_CRC_OFFSET)
            storage.bio.write(_CRC.pack(zlib.crc32(data)))
            storage.bio.seek(end)

        storage.close_chunk = close_chunk_with_crc  # type: ignore[method-assign]  # every chunk: flush, size, close

        def flush_mcap() -> None:
            storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        return Storage(flush_mcap, storage.bio.close)
    if isinstance(storage, Sqlite3Writer) and hasattr(storage, 'conn'):
        return Storage(storage.conn.commit, storage.conn.close)
    import rosbags
    raise RecordingError(f'rosbags {getattr(rosbags, "__version__", "?")}: its {type(storage).__name__} has no '
                         f'close_chunk/bio (MCAP) or conn (sqlite3), which the bag flush was written for '
                         f'(rosbags {ROSBAGS_INTERNALS}): install rosbags {ROSBAGS_INTERNALS}')
