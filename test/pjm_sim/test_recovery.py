"""A bag a kill left unclosed: what is on disk at any moment, and :func:`recover_bag`.

"On disk" is what another process reads from the storage file while the writer is still open:
what a SIGKILL leaves (the writer's own buffers are lost with the process). Subprocess kills of
`pjm run` and of the recorder node are in test_cli.py and nodes/test_node_signals.py.
"""

from __future__ import annotations

import hashlib
import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from pjm_sim.recording import (
    FLUSH_PERIOD_NS,
    META_RECOVERED_FROM,
    OPEN_METADATA_FILE,
    BagExistsError,
    BagWriter,
    MessageFactory,
    RecordingError,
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
    with pytest.raises(RecordingError, match='not an unclosed bag'):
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
