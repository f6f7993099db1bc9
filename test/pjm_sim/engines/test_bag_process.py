"""The core engine's bag writer process: a kill of the run loses at most FLUSH_PERIOD_NS of bag time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pjm_sim.engines.core import run_core
from pjm_sim.recording import FLUSH_PERIOD_NS, BagExistsError, read_bag, recover_bag
from pjm_sim.run_config import RunConfig

SCRIPT = textwrap.dedent('''
    import sys
    from pathlib import Path
    from pjm_sim.engines import metadata_for
    from pjm_sim.engines.core import run_core
    from pjm_sim.run_config import RunConfig
    config = RunConfig.from_sections({'pjm_reference': {'duration': 600.0}}, scenario='regulation')
    n = config.step_count()
    def progress(fraction):
        print(round(fraction * n), flush=True)
    run_core(config, Path(sys.argv[1]), metadata=metadata_for(config, engine='core', init='paper'),
             progress=progress)
''')


def _children(pid: int) -> list[int]:
    text = Path(f'/proc/{pid}/task/{pid}/children').read_text()
    return [int(p) for p in text.split()]


def _new_children(before: set[int]) -> list[int]:
    """This process's live children that were not in ``before`` (other tests may leave one of their
    own behind, e.g. multiprocessing's resource tracker after a Dask cluster)."""
    return [p for p in _children(os.getpid()) if p not in before and not _gone(p)]


def _gone(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return True
    return state in ('Z', 'X')


@pytest.mark.skipif(not Path('/proc/self/task').exists(), reason='needs /proc (Linux)')
def test_kill_9_mid_run_loses_at_most_the_flush_period(tmp_path):
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', SCRIPT, str(bag)], stdout=subprocess.PIPE, text=True)
    try:
        reached = 0
        assert proc.stdout is not None
        for line in proc.stdout:  # positive sentinel: the loop has run 12 s of sim time
            reached = int(line)
            if reached >= 1200:
                break
        writers = _children(proc.pid)
        assert len(writers) == 1
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 60
        while not _gone(writers[0]) and time.monotonic() < deadline:  # the writer flushes what it received, exits
            time.sleep(0.05)
        assert _gone(writers[0])
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (bag / 'metadata.yaml').exists()  # left unclosed, as a kill leaves it
    recovery = recover_bag(bag)
    stamps = read_bag(recovery.path)['/pjm/error'].stamps_ns
    ts = RunConfig().sim.sample_time
    assert stamps[-1] >= round(reached * ts * 1e9) - FLUSH_PERIOD_NS, (stamps[-1], reached)


def test_an_existing_bag_is_refused_before_the_run_and_left_alone(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'keep.txt').write_text('mine')
    config = RunConfig.from_sections({'pjm_reference': {'duration': 0.2}}, scenario='regulation')
    before = set(_children(os.getpid()))
    with pytest.raises(BagExistsError, match='exists already'):
        run_core(config, bag)
    assert [p.name for p in bag.iterdir()] == ['keep.txt']
    assert _new_children(before) == []  # no writer process was started


@pytest.mark.skipif(not Path('/proc/self/task').exists(), reason='needs /proc (Linux)')
def test_a_killed_writer_stops_the_run_with_one_line(tmp_path):
    from pjm_sim.recording import RecordingError

    config = RunConfig.from_sections({'pjm_reference': {'duration': 600.0}}, scenario='regulation')
    killed: list[int] = []
    before = set(_children(os.getpid()))

    def progress(fraction: float) -> None:
        if fraction > 0 and not killed:
            killed.extend(_new_children(before))  # the run's writer, never another test's child
            for pid in killed:
                os.kill(pid, signal.SIGKILL)

    with pytest.raises(RecordingError, match='the bag writer of .* died'):
        run_core(config, tmp_path / 'bag', progress=progress)
    assert len(killed) == 1 and _gone(killed[0])
