"""Benchmark: the recorder's writing against a bare rosbags writer of the same messages.

Row 6 of issue 13. Records a core-engine regulation run (default 10 s: 11 topics x 1001 states),
reads its raw messages back, then writes the same (topic, timestamp, CDR bytes) sequence

* with a bare ``rosbags.rosbag2.Writer`` (MCAP, version 9, the same connections): the baseline;
* with :class:`pjm_sim.recording.BagWriter.write_raw`, what ``pjm_recorder`` does per message
  (counts, flush of whole steps every 0.5 s of bag time with fsync, open metadata);
* through the recorder node's own callback (``RecorderNode._write``: the node clock's time, then
  ``write_raw``), in a node of a fresh rclpy context -- the recorder without DDS; in the note.

Each figure is the best of ``--repeats`` (disk and CPU are shared). Not a test.

    .venv/bin/python benchmarks/bench_recorder.py [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _rows import Row, emit
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from pjm_control.interface import topic
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.recording import BagWriter, offered_qos
from pjm_sim.run_config import RunConfig

__all__ = ['main', 'rows']

Message = tuple[str, int, bytes]


def _messages(tmp: Path, duration: float) -> list[Message]:
    base = RunConfig()
    config = RunConfig(base.sim, base.controller, base.scenario.replace(duration=duration), base.recorder)
    run_core(config, tmp / 'source', metadata=metadata_for(config, engine='core', init='paper'))
    with Reader(tmp / 'source') as reader:
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]


def _bare(path: Path, messages: list[Message]) -> float:
    from pjm_control.interface import QOS_PUBLISH
    from pjm_sim.recording import _typestore

    t0 = time.perf_counter()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    store, qos = _typestore(), [offered_qos(QOS_PUBLISH)]
    names = dict.fromkeys(m[0] for m in messages)
    conns = {n: writer.add_connection(n, topic(n).msgtype, typestore=store, offered_qos_profiles=qos) for n in names}
    for name, stamp, data in messages:
        writer.write(conns[name], stamp, data)
    writer.close()
    return time.perf_counter() - t0


def _bag_writer(path: Path, messages: list[Message]) -> float:
    t0 = time.perf_counter()
    with BagWriter(path, topics=list(dict.fromkeys(m[0] for m in messages))) as bag:
        for name, stamp, data in messages:
            bag.write_raw(name, stamp, data)
    return time.perf_counter() - t0


def _recorder_node(path: Path, messages: list[Message]) -> float:
    import rclpy
    from rclpy.context import Context

    from pjm_sim.nodes.recorder import RecorderNode

    context = Context()
    rclpy.init(args=[], context=context)
    try:
        t0 = time.perf_counter()
        overrides = [rclpy.parameter.Parameter('bag_path', value=str(path))]
        node = RecorderNode(context=context, parameter_overrides=overrides, announce_ready=False)
        try:
            write = node._write
            for name, _, data in messages:
                write(name, data)
        finally:
            node.destroy_node()
        return time.perf_counter() - t0
    finally:
        context.try_shutdown()


def rows(*, duration: float = 10.0, repeats: int = 3) -> list[Row]:
    """Row 6: BagWriter messages/s over bare rosbags messages/s (budget >= 0.8)."""
    from pjm_sim.engines import local_dds_environment

    lease = local_dds_environment()
    try:
        with tempfile.TemporaryDirectory() as tmp_name:
            tmp = Path(tmp_name)
            messages = _messages(tmp, duration)
            times: dict[str, list[float]] = {'bare': [], 'writer': [], 'node': []}
            for r in range(repeats):
                times['bare'].append(_bare(tmp / f'bare{r}', messages))
                times['writer'].append(_bag_writer(tmp / f'writer{r}', messages))
                times['node'].append(_recorder_node(tmp / f'node{r}', messages))
    finally:
        if lease is not None:
            lease.release()
    rate = {k: len(messages) / min(v) for k, v in times.items()}
    return [Row('recorder BagWriter.write_raw, messages/s', rate['writer'], 'msg/s', 'bare rosbags Writer',
                rate['bare'], 0.8, higher_is_better=True,
                note=f"recorder node callback (clock + write_raw, no DDS) {rate['node']:.0f} msg/s "
                     f"({rate['node'] / rate['bare']:.2f}x); {len(messages)} messages of a {duration:g} s run")]


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='sim time of the recorded run [s]')
    parser.add_argument('--repeats', type=int, default=3, help='timed repeats (best is reported)')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    emit(rows(duration=args.duration, repeats=args.repeats), as_json=args.json)


if __name__ == '__main__':
    main()
