"""Whether a bag's storage is whole: its messages read from checksummed MCAP chunks only.

:class:`~pjm_sim.recording.BagWriter` writes every chunk's CRC-32 (rosbags' MCAP writer leaves
it 0). :func:`mcap_messages` reads an MCAP file front to back with the ``mcap`` library's stream
reader, checking each chunk's CRC (a chunk with CRC 0, as older bags have, is taken as it is), and
stops at the first record that is cut, does not parse or fails its CRC: :class:`Damage` then says
where. The messages before it are those of whole chunks, in file order.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, cast

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader
from mcap.stream_reader import CRCValidationError

__all__ = ['Damage', 'mcap_messages', 'mcap_storage']


@dataclass(frozen=True)
class Damage:
    """Where and how an MCAP file stops being whole.

    Attributes:
        file: The storage file.
        offset: Bytes of the file read before the record that failed.
        size: The file's size in bytes.
        reason: ``'end'`` (it ends between records, before the footer: an unclosed or cut file),
            ``'cut'`` (it ends inside a record), ``'crc'`` (a chunk's bytes changed) or ``'garbled'``.
    """

    file: Path
    offset: int
    size: int
    reason: str

    def describe(self) -> str:
        """One phrase naming the damage, e.g. ``bag.mcap ends inside a record (cut at byte 10)``."""
        if self.reason in ('end', 'cut'):
            inside = 'before its footer' if self.reason == 'end' else 'inside a record'
            return f'{self.file.name} ends {inside} (cut at byte {self.size})'
        what = 'a chunk whose CRC does not match its bytes' if self.reason == 'crc' else 'a record that does not parse'
        share = 100 * self.offset / max(self.size, 1)
        return f'{self.file.name} has {what}, read up to byte {self.offset} of {self.size} ({share:.0f} %)'


class _Counted:
    """A file whose reads give every byte asked for or raise :class:`~mcap.exceptions.EndOfFile` (a
    record cut short ends the reading instead of parsing as a shorter one), counting the bytes
    before the record being read."""

    def __init__(self, file: IO[bytes]) -> None:
        self._file = file
        self.count = 0
        self.between_records = False  # the end came where the next record's opcode would be

    def read(self, size: int = -1) -> bytes:
        data = self._file.read(size)
        self.count += len(data)
        if size > 0 and len(data) < size:
            self.between_records = size == 1 and not data
            raise EndOfFile()
        return data


def mcap_messages(file: Path, damage: list[Damage]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message of the whole chunks of ``file``, in file order.

    Reading stops at the end of the data section or at the first damaged record; its
    :class:`Damage` is then appended to ``damage`` (a whole file leaves it empty).
    """
    size = file.stat().st_size
    with file.open('rb') as f:
        counted = _Counted(f)
        try:
            reader = NonSeekingReader(cast(IO[bytes], counted), validate_crcs=True)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                yield channel.topic, message.log_time, message.data
        except EndOfFile:
            damage.append(Damage(file, counted.count, size, 'end' if counted.between_records else 'cut'))
        except CRCValidationError:
            damage.append(Damage(file, counted.count, size, 'crc'))
        except (McapError, struct.error, ValueError, OverflowError, KeyError, UnicodeDecodeError, MemoryError):
            damage.append(Damage(file, counted.count, size, 'garbled'))



def mcap_storage(bag_path: Path) -> Path | None:
    """The one MCAP storage file of a bag directory (None for sqlite3, or not exactly one)."""
    files = [f for f in bag_path.glob('*.mcap') if f.is_file()]
    return files[0] if len(files) == 1 else None
