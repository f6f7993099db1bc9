"""Recovery of a bag a kill, crash or power loss left unclosed (no metadata.yaml).

:func:`recover_bag` rewrites the messages of every complete MCAP chunk (read with the ``mcap``
library's reader) or committed sqlite3 transaction as a new, closed bag; the original is only read.
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from pjm_control.interface import OPTIONAL_TOPICS, TOPICS, VIEW_TOPICS
from pjm_sim.recording.bag import OPEN_METADATA_FILE, BagWriter
from pjm_sim.recording.errors import BagExistsError, RecordingError
from pjm_sim.recording.integrity import Damage, mcap_messages, mcap_storage

__all__ = [
    'META_RECOVERED_FROM',
    'Recovery',
    'StorageCheck',
    'check_storage',
    'recover_bag',
    'recovered_path',
    'unclosed_storage',
]

META_RECOVERED_FROM = 'pjm/recovered_from'
"""Custom metadata of a recovered bag: the unclosed storage file it was rewritten from."""
STORAGE_SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_bag` rewrote.

    Attributes:
        source: The unclosed storage file (left untouched).
        path: The recovered bag directory.
        message_count: Messages per topic in the recovered bag.
        end_ns: Bag time of its last message (None if none was recoverable).
        has_open_metadata: Whether the custom metadata known at open was found.
    """

    source: Path
    path: Path
    message_count: dict[str, int]
    end_ns: int | None
    has_open_metadata: bool


def unclosed_storage(path: str | Path) -> Path | None:
    """The storage file of a bag directory that was never closed (no metadata.yaml), else None."""
    path = Path(path)
    if not path.is_dir() or (path / 'metadata.yaml').exists():
        return None
    files = sorted(f for f in path.iterdir() if f.suffix in STORAGE_SUFFIXES and f.is_file())
    return files[0] if len(files) == 1 else None


@dataclass(frozen=True)
class StorageCheck:
    """What :func:`check_storage` found.

    Attributes:
        damage: Where the MCAP storage stops being whole (None: it is whole).
        notes: metadata.yaml message counts that disagree with the whole chunks, one line each.
    """

    damage: Damage | None
    notes: tuple[str, ...]


def check_storage(path: str | Path) -> StorageCheck:
    """Check the MCAP storage of a closed bag against its CRCs, and its metadata.yaml counts and
    custom data against the storage (the counts) and the copy of metadata.yaml the writer put
    inside it (a bag that is not closed, or sqlite3, gives an empty check)."""
    path = Path(path)
    storage = mcap_storage(path) if (path / 'metadata.yaml').is_file() else None
    if storage is None:
        return StorageCheck(None, ())
    damage: list[Damage] = []
    counts: dict[str, int] = {}
    for name, _, _ in mcap_messages(storage, damage):
        counts[name] = counts.get(name, 0) + 1
    notes = () if damage else tuple(
        f'{name}: metadata.yaml counts {n} messages, the storage holds {counts.get(name, 0)} (the bag was '
        f'changed after it closed)' for name, n in _metadata_counts(path).items() if n != counts.get(name, 0))
    return StorageCheck(damage[0] if damage else None, notes + _custom_data_notes(path, storage))


def _custom_data_notes(path: Path, storage: Path) -> tuple[str, ...]:
    """The custom_data entries in which metadata.yaml and the copy inside ``storage`` (the rosbag2
    metadata record the writer adds at close) disagree: a flipped digit of pjm/params.yaml would
    otherwise change what the report says the run was."""
    try:
        with storage.open('rb') as f:
            embedded = next((m.metadata.get('serialized_metadata') for m in make_reader(f).iter_metadata()
                             if m.name == 'rosbag2'), None)
        if embedded is None:
            return ()
        inside = yaml.safe_load(embedded).get('custom_data') or {}
        info = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))['rosbag2_bagfile_information']
        outside = info.get('custom_data') or {}
    except (OSError, McapError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError,
            struct.error):
        return ()  # read_bag names an unreadable metadata.yaml; a damaged storage is named as damage
    keys = sorted(k for k in set(inside) | set(outside) if inside.get(k) != outside.get(k))
    return (f'metadata.yaml custom_data {", ".join(map(str, keys))} differ from the copy inside {storage.name} '
            f'(the bag was changed after it closed): the report uses metadata.yaml\'s',) if keys else ()


def _metadata_counts(path: Path) -> dict[str, int]:
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))['rosbag2_bagfile_information']
        return {str(t['topic_metadata']['name']): int(t['message_count']) for t in info['topics_with_message_count']}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return {}  # read_bag names an unreadable metadata.yaml


def recovered_path(path: str | Path) -> Path:
    """Where :func:`recover_bag` writes the bag recovered from ``path``: ``<path>-recovered`` beside it."""
    path = Path(path)
    return path.with_name(path.name + '-recovered')


def recover_bag(path: str | Path, *, out: str | Path | None = None,
                metadata: Mapping[str, str] | None = None) -> Recovery:
    """Rewrite the complete part of an unclosed or damaged bag as a new, closed bag; the original is only read.

    The messages of every complete MCAP chunk (sqlite3: every committed transaction) are written
    again, bytes and bag times unchanged, with the custom metadata the bag had at the kill
    (:data:`~pjm_sim.recording.OPEN_METADATA_FILE`), then ``metadata`` and :data:`META_RECOVERED_FROM`.
    Only interface topics are kept (pjm's bags have no others).

    Args:
        path: The unclosed bag directory.
        out: The bag to create (default :func:`recovered_path`); it must not exist.
        metadata: Custom metadata the recovered bag carries besides (``pjm report`` marks it interrupted).

    Raises:
        RecordingError: ``path`` is not an unclosed bag, or nothing in it is recoverable.
        BagExistsError: ``out`` exists.
    """
    path = Path(path)
    source = unclosed_storage(path)
    closed = source is None and check_storage(path).damage is not None
    if closed:
        source = mcap_storage(path)
    if source is None:
        raise RecordingError(f'{str(path)!r} is neither an unclosed bag (a directory with one .mcap or .db3 file '
                             f'and no metadata.yaml) nor a damaged one: nothing to recover')
    target = Path(out) if out is not None else recovered_path(path)
    if target.exists():
        raise BagExistsError.at(target, fix=f'delete it to recover {str(path)!r} again')
    custom, has_meta = _closed_metadata(path) if closed else _open_metadata(path)
    messages = _mcap_messages(source) if source.suffix == '.mcap' else list(_sqlite_messages(source))
    interface = {t.name for t in (*TOPICS, *VIEW_TOPICS, *OPTIONAL_TOPICS)}
    messages = [m for m in messages if m[0] in interface]
    if not messages:
        raise RecordingError(f'bag {str(path)!r} holds no complete chunk of interface messages: it was killed '
                             f'before its first flush, nothing is recoverable')
    topics = list(dict.fromkeys(m[0] for m in messages))
    custom.update({**(metadata or {}), META_RECOVERED_FROM: f'{path.name}/{source.name}'})
    bag = BagWriter(target, topics=topics, storage=STORAGE_SUFFIXES[source.suffix], custom_metadata=custom)
    try:
        with bag:
            for name, timestamp, data in messages:
                bag.write_raw(name, timestamp, data)
            counts = bag.message_count
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)  # no half bag that blocks the next try (a full disk)
        raise
    return Recovery(source, target, counts, max(m[1] for m in messages), has_meta)


def _closed_metadata(path: Path) -> tuple[dict[str, str], bool]:
    """The custom metadata of a closed bag's metadata.yaml (none if it cannot be read)."""
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))['rosbag2_bagfile_information']
        custom = info.get('custom_data') or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}, False
    if not isinstance(custom, dict):
        return {}, False
    return {str(k): str(v) for k, v in custom.items()}, True


def _open_metadata(path: Path) -> tuple[dict[str, str], bool]:
    file = path / OPEN_METADATA_FILE
    try:
        loaded = yaml.safe_load(file.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return {}, False
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise RecordingError(f'{str(file)!r} cannot be read ({exc}): move it away to recover without it'
                             ) from None
    if not isinstance(loaded, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                               for k, v in loaded.items()):
        raise RecordingError(f'{str(file)!r} is not a mapping of strings: move it away to recover without it')
    return dict(loaded), True


def _mcap_messages(source: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message in a whole chunk, in file order (reading stops at the
    first record that is cut or damaged, :func:`~pjm_sim.recording.integrity.mcap_messages`)."""
    return list(mcap_messages(source, []))


def _sqlite_messages(source: Path) -> Iterator[tuple[str, int, bytes]]:
    """(topic, timestamp, data) of every committed message, in insertion order.

    The database and its journal are copied first, so that sqlite's rollback of the transaction
    cut by the kill happens on the copy and the original stays untouched.
    """
    with tempfile.TemporaryDirectory(dir=source.parent.parent) as tmp:
        copy = Path(tmp) / source.name
        for suffix in ('', '-journal', '-wal'):
            if (src := source.with_name(source.name + suffix)).exists():
                shutil.copyfile(src, copy.with_name(copy.name + suffix))
        conn = sqlite3.connect(copy)
        try:
            rows = conn.execute('SELECT topics.name, messages.timestamp, messages.data FROM messages '
                                'JOIN topics ON messages.topic_id = topics.id ORDER BY messages.id').fetchall()
        except sqlite3.DatabaseError as exc:
            raise RecordingError(f'{str(source)!r}: {exc}; nothing is recoverable') from None
        finally:
            conn.close()
    yield from ((name, int(ts), bytes(data)) for name, ts, data in rows)
