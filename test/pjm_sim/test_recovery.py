"""A bag a kill left unclosed: what is on disk at any moment, and :func:`recover_bag`.

"On disk" is what another process reads from the storage file while the writer is still open:
what a SIGKILL leaves (the writer's own buffers are lost with the process). Subprocess kills of
`pjm run` and of the recorder node are in test_cli.py and nodes/test_node_signals.py.
"""

from __future__ import annotations

import gc
import hashlib
import os
import random
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pjm_sim.recording import (
    FLUSH_PERIOD_NS,
    META_RECOVERED_FROM,
    OPEN_METADATA_FILE,
    BagExistsError,
    BagWriter,
    DiskFullError,
    MessageFactory,
    RecordingError,
    StorageCheck,
    check_storage,
    read_bag,
    recover_bag,
    recovered_path,
    unclosed_storage,
)

TS = 10_000_000  # 10 ms
F = MessageFactory()
STORAGES = ('mcap', 'sqlite3')


def _step(bag: BagWriter, k: int) -> None:
    """The messages of one step: /clock, /joint_states and /pjm/error at stamp k Ts."""
    stamp = k * TS
    bag.write('/clock', stamp, F.clock(stamp))
    bag.write('/joint_states', stamp, F.joint_state(stamp, ['a', 'b'], [k, 0.0], [0.0, 1.0]))
    bag.write('/pjm/error', stamp, F.vector3_stamped(stamp, 'odom', [k, -k, 0.5]))


def _snapshot(bag: Path, into: Path) -> Path:
    """Copy the storage file (and sqlite's journal) as it is on disk now: a kill at this moment."""
    into.mkdir()
    for f in bag.iterdir():
        if f.name != 'metadata.yaml':
            shutil.copyfile(f, into / f.name)
    return into


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize('storage', STORAGES)
def test_a_kill_at_any_step_loses_less_than_the_flush_period(tmp_path: Path, storage: str) -> None:
    rng = random.Random(9)
    kills = sorted(rng.sample(range(2, 300), 6))
    bag = tmp_path / 'bag'
    snapshots = {}
    with BagWriter(bag, storage=storage, topics=['/clock', '/joint_states', '/pjm/error'],
                   custom_metadata={'pjm/params.yaml': 'x: 1\n'}) as writer:
        for k in range(300):
            _step(writer, k)
            if k in kills:
                snapshots[k] = _snapshot(bag, tmp_path / f'kill{k}')
    full = read_bag(bag)
    for k, cut in snapshots.items():
        recovery = recover_bag(cut, metadata={'pjm/interrupted': 'true'})
        assert recovery.path == recovered_path(cut) and recovery.has_open_metadata
        got = read_bag(recovery.path)
        last = got['/pjm/error'].stamps_ns[-1]
        assert k * TS - last < FLUSH_PERIOD_NS + TS, (k, last)
        n = len(got['/pjm/error'])
        assert got.message_count == dict.fromkeys(['/clock', '/joint_states', '/pjm/error'], n)  # whole steps
        np.testing.assert_array_equal(got['/pjm/error']['xyz'], full['/pjm/error']['xyz'][:n])
        assert got.custom_metadata['pjm/params.yaml'] == 'x: 1\n'
        assert got.custom_metadata['pjm/interrupted'] == 'true'
        assert got.custom_metadata[META_RECOVERED_FROM] == f'{cut.name}/{recovery.source.name}'


def test_the_open_metadata_follows_the_writer_and_goes_at_close(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    writer = BagWriter(bag, custom_metadata={'a': '1'})
    assert (bag / OPEN_METADATA_FILE).read_text() == 'a: \'1\'\n'
    writer.set_custom_metadata('b', 'two\nlines\n')
    assert unclosed_storage(bag) == bag / 'bag.mcap'
    with pytest.raises(RecordingError, match='never closed .* `pjm report` recovers it'):
        read_bag(bag)
    writer.close()
    assert sorted(p.name for p in bag.iterdir()) == ['bag.mcap', 'metadata.yaml']
    assert unclosed_storage(bag) is None and read_bag(bag).custom_metadata == {'a': '1', 'b': 'two\nlines\n'}


def test_recovery_reads_only_and_refuses_to_overwrite(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    writer = BagWriter(bag, topics=['/clock', '/joint_states', '/pjm/error'])
    for k in range(120):
        _step(writer, k)
    before = {f.name: _sha(f) for f in bag.iterdir()}
    recovery = recover_bag(bag)
    assert {f.name: _sha(f) for f in bag.iterdir()} == before
    assert recovery.end_ns == 100 * TS and recovery.has_open_metadata  # written at open, even empty
    with pytest.raises(BagExistsError, match='delete it to recover'):
        recover_bag(bag)
    writer.close()
    with pytest.raises(RecordingError, match='neither an unclosed bag'):
        recover_bag(bag, out=tmp_path / 'again')


def test_nothing_recoverable_and_not_a_bag_are_named(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    _step(writer, 0)  # in memory only: no chunk on disk yet
    with pytest.raises(RecordingError, match='killed before its first flush'):
        recover_bag(_snapshot(bag, tmp_path / 'early'))
    writer.close()
    (tmp_path / 'empty').mkdir()
    with pytest.raises(RecordingError, match='is not a rosbag2 bag .*no metadata.yaml and no .mcap'):
        read_bag(tmp_path / 'empty')
    with pytest.raises(RecordingError, match='is a file: give the rosbag2 bag directory'):
        read_bag(bag / 'bag.mcap')


# --------------------------------------------------------------------------- damaged bags

def _closed_bag(path: Path, steps: int = 300) -> Path:
    with BagWriter(path, topics=['/clock', '/joint_states', '/pjm/error'], custom_metadata={'a': '1'}) as writer:
        for k in range(steps):
            _step(writer, k)
    return path


def _copy(bag: Path, into: Path) -> Path:
    shutil.copytree(bag, into)
    return into


def _same(a: object, b: object) -> bool:
    from pjm_sim.recording import BagContents
    assert isinstance(a, BagContents) and isinstance(b, BagContents)
    return a.message_count == b.message_count and all(
        np.array_equal(a[t].stamps_ns, b[t].stamps_ns) and all(
            np.array_equal(a[t].arrays[n], b[t].arrays[n], equal_nan=True) for n in a[t].arrays) for t in a.topics)


def test_every_chunk_carries_its_crc(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    bag = _closed_bag(tmp_path / 'bag')
    with (bag / 'bag.mcap').open('rb') as f:
        chunks = [r for r in make_reader(f).iter_messages()]  # validates nothing; reads the summary
    assert chunks
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader
    with (bag / 'bag.mcap').open('rb') as f:
        crcs = [r.uncompressed_crc for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(crcs) >= 5 and all(crcs)


def test_flipped_bits_are_refused_in_one_line_or_change_nothing(tmp_path: Path) -> None:
    """Seeded trials: 10 flipped bits anywhere in the storage file; read_bag either refuses in one
    line naming the bag, or gives the original arrays (the flips hit bytes no message depends on)
    or names what disagrees in its notes. Never a traceback, never silently different numbers."""
    bag = _closed_bag(tmp_path / 'bag')
    full = read_bag(bag)
    size = (bag / 'bag.mcap').stat().st_size
    outcomes = {'refused': 0, 'recovered': 0, 'same': 0, 'noted': 0}
    for seed in range(40):
        rng = random.Random(seed)
        trial = _copy(bag, tmp_path / f'flip{seed}')
        data = bytearray((trial / 'bag.mcap').read_bytes())
        for _ in range(10):
            data[rng.randrange(size)] ^= 1 << rng.randrange(8)
        (trial / 'bag.mcap').write_bytes(bytes(data))
        try:
            got = read_bag(trial)
        except RecordingError as exc:
            assert '\n' not in str(exc) and str(trial) in str(exc), exc
            outcomes['refused'] += 1
            if check_storage(trial).damage is not None:  # what pjm report analyses: the whole chunks before it
                try:
                    recovered = read_bag(recover_bag(trial).path)
                except RecordingError as again:
                    assert '\n' not in str(again), again
                    continue
                n = len(recovered['/pjm/error'])
                np.testing.assert_array_equal(recovered['/pjm/error']['xyz'], full['/pjm/error']['xyz'][:n])
                outcomes['recovered'] += 1
            continue
        if got.notes:
            outcomes['noted'] += 1
        else:
            assert _same(got, full), seed
            outcomes['same'] += 1
    assert outcomes['refused'] > 0 and outcomes['recovered'] > 0, outcomes


@pytest.mark.parametrize('fraction', [0.3, 0.7, 0.99])
def test_a_truncated_bag_is_refused_then_recovered_like_an_unclosed_one(tmp_path: Path, fraction: float) -> None:
    bag = _closed_bag(tmp_path / 'bag')
    full = read_bag(bag)
    cut = _copy(bag, tmp_path / 'cut')
    data = (cut / 'bag.mcap').read_bytes()
    (cut / 'bag.mcap').write_bytes(data[:int(fraction * len(data))])
    with pytest.raises(RecordingError, match=r'is damaged: bag.mcap ends (inside a record|before its footer) '
                                             r'\(cut at byte \d+\): `pjm report` analyses the whole chunks'):
        read_bag(cut)
    recovery = recover_bag(cut, metadata={'pjm/interrupted': 'true'})
    got = read_bag(recovery.path)
    n = len(got['/pjm/error'])
    assert 0 < n <= 300 and got.message_count == dict.fromkeys(['/clock', '/joint_states', '/pjm/error'], n)
    np.testing.assert_array_equal(got['/pjm/error']['xyz'], full['/pjm/error']['xyz'][:n])
    assert got.custom_metadata['a'] == '1' and recovery.has_open_metadata  # from metadata.yaml
    if fraction == 0.99:
        assert n >= 300 - FLUSH_PERIOD_NS // TS  # all but the last chunk


def test_metadata_counts_that_disagree_with_the_storage_are_noted(tmp_path: Path) -> None:
    bag = _closed_bag(tmp_path / 'bag', steps=20)
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('message_count: 20', 'message_count: 21', 1))
    got = read_bag(bag)
    assert got.message_count['/clock'] == 20
    assert len(got.notes) == 1 and 'metadata.yaml counts 21 messages, the storage holds 20' in got.notes[0]
    assert check_storage(bag) == StorageCheck(None, (got.notes[0],))  # what pjm report prints


def test_custom_data_changed_in_metadata_yaml_is_noted(tmp_path: Path) -> None:
    """A flipped bit in a digit of custom_data still parses: the copy inside the MCAP tells."""
    bag = _closed_bag(tmp_path / 'bag', steps=20)
    meta = bag / 'metadata.yaml'
    assert check_storage(bag) == StorageCheck(None, ())
    text = meta.read_bytes()
    at = text.index(b"a: '1'") + 4
    meta.write_bytes(text[:at] + bytes([text[at] ^ 1]) + text[at + 1:])  # '1' -> '0'
    assert read_bag(bag).custom_metadata['a'] == '0'
    (note,) = check_storage(bag).notes
    assert note.startswith('metadata.yaml custom_data a differ from the copy inside bag.mcap')


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 1 MB tmpfs, mounted for the test (root with mount rights; skipped otherwise)."""
    mount = tmp_path / 'disk'
    mount.mkdir()
    if shutil.which('mount') is None or os.geteuid() != 0:
        pytest.skip('mounting a small tmpfs needs root and mount(8)')
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1M', 'tmpfs', str(mount)], capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {done.stderr.strip()}')
    try:
        yield mount
    finally:
        gc.collect()  # a writer the test dropped closes its file
        if subprocess.run(['umount', str(mount)], check=False).returncode != 0:
            subprocess.run(['umount', '-l', str(mount)], check=True)


def test_a_full_disk_is_one_error_and_what_was_flushed_is_recoverable(small_disk: Path, tmp_path: Path) -> None:
    bag = small_disk / 'bag'
    writer = BagWriter(bag, topics=['/clock', '/joint_states', '/pjm/error', '/pjm/excitation'])
    big = F.vector_msg(np.arange(2000.0))  # 16 kB a step: the disk fills within a few seconds of bag time
    with pytest.raises(DiskFullError) as info:
        for k in range(100_000):
            _step(writer, k)
            writer.write('/pjm/excitation', k * TS, big)
    message = str(info.value)
    assert '\n' not in message and f"disk mounted at '{small_disk}' is full" in message
    with pytest.raises(DiskFullError):  # every later write says so too (a node can stop on it)
        _step(writer, 10**6)
    writer.close()  # leaves the bag unclosed, for recovery
    assert unclosed_storage(bag) == bag / 'bag.mcap'
    with pytest.raises(DiskFullError):  # recovering onto the full disk: no half bag is left behind
        recover_bag(bag)
    assert not recovered_path(bag).exists()
    recovery = recover_bag(bag, out=tmp_path / 'elsewhere')
    got = read_bag(recovery.path)
    assert len(got['/pjm/error']) > 0 and got.custom_metadata == {META_RECOVERED_FROM: 'bag/bag.mcap'}
