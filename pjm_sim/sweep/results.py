"""Sweep results on disk: written incrementally, resumable, never duplicated.

``DIR/results/part-*.parquet`` receives the rows in batches as they arrive (each part is written to
a temporary name and renamed, so a killed sweep leaves only whole parts); ``DIR/results.parquet``
is the consolidated table, one row per run in sweep order, rewritten at the end. A rerun reads
the ids already in the parts and skips them. ``DIR/spec.json`` records which sweep the folder
holds, so a different spec is refused instead of mixed in. Bags a spec keeps go to
``DIR/bags/<id>/``.
"""

from __future__ import annotations

import io
import json
import os
import sys
import tarfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, TextIO

import pandas as pd

from pjm_sim.sweep.runner import BAG_FIELD

__all__ = ['Progress', 'ResultStore', 'StoreError']

PARTS = 'results'
TABLE = 'results.parquet'
SPEC_FILE = 'spec.json'
LOST = 'executor:'
"""Error prefix of a run the cluster lost (not the run's own failure): not finished."""


class StoreError(Exception):
    """The output folder holds something else."""


class ResultStore:
    """Rows of one sweep in ``root``.

    Args:
        root: The sweep's folder (created).
        identity: What defines the sweep (the run ids, in order); a folder holding another sweep
            is refused. ``None``: not resumable, ``root`` must be new or empty.
        batch: Rows per part file.
        max_age_s: A part is also written when its oldest row is this old.
    """

    def __init__(self, root: Path, *, identity: Sequence[str] | None, batch: int = 8,
                 max_age_s: float = 5.0) -> None:
        self.root = Path(root)
        self.parts = self.root / PARTS
        self.batch = batch
        self.max_age_s = max_age_s
        self._pending: list[dict[str, Any]] = []
        self._since = 0.0
        if identity is None:
            if self.root.exists() and any(self.root.iterdir()):
                raise StoreError(f'--out {self.root}: exists and is not empty; choose a new folder')
        else:
            self._check_identity(list(identity))
        self.parts.mkdir(parents=True, exist_ok=True)

    def _check_identity(self, ids: list[str]) -> None:
        marker = self.root / SPEC_FILE
        if marker.exists():
            if json.loads(marker.read_text()).get('ids') != ids:
                raise StoreError(f'--out {self.root}: holds a different sweep (its runs differ from this '
                                 f'spec\'s); choose a new folder')
            return
        if self.root.exists() and any(self.root.iterdir()):
            raise StoreError(f'--out {self.root}: exists, is not empty and holds no sweep; choose a new folder')
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = marker.with_suffix('.tmp')
        tmp.write_text(json.dumps({'ids': ids}))
        os.replace(tmp, marker)

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob('part-*.parquet'))

    def done_ids(self) -> set[str]:
        """Ids of the runs already written (a run the cluster lost is run again)."""
        ids: set[str] = set()
        for part in self._part_files():
            frame = pd.read_parquet(part, columns=['id', 'error'])
            lost = frame['error'].fillna('').astype(str).str.startswith(LOST)
            ids.update(frame.loc[~lost, 'id'])
        return ids

    def add(self, row: dict[str, Any]) -> None:
        """Queue a row (its bag, if any, is unpacked now); writes a part when the batch is full or old."""
        bag = row.pop(BAG_FIELD, None)
        if bag is not None:
            with tarfile.open(fileobj=io.BytesIO(bag), mode='r:gz') as tar:
                tar.extractall(self.root / 'bags' / row['id'], filter='data')
        if not self._pending:
            self._since = time.monotonic()
        self._pending.append(row)
        if len(self._pending) >= self.batch or time.monotonic() - self._since >= self.max_age_s:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows as one part file."""
        if not self._pending:
            return
        name = f'part-{time.time_ns():020d}-{os.getpid()}'
        tmp = self.parts / f'.{name}.tmp'
        _frame(self._pending).to_parquet(tmp, index=False)
        os.replace(tmp, self.parts / f'{name}.parquet')
        self._pending = []

    def table(self) -> pd.DataFrame:
        """Every written row, one per run id, in sweep order."""
        frames = [pd.read_parquet(p) for p in self._part_files()]
        if not frames:
            return pd.DataFrame()
        table = pd.concat(frames, ignore_index=True)
        table = table.drop_duplicates('id', keep='last')  # parts are in time order: a rerun of a lost run wins
        return table.sort_values('index', kind='stable').reset_index(drop=True)

    def consolidate(self) -> pd.DataFrame:
        """Flush and (re)write ``results.parquet``; returns the table."""
        self.flush()
        table = self.table()
        tmp = self.root / f'.{TABLE}.tmp'
        table.to_parquet(tmp, index=False)
        os.replace(tmp, self.root / TABLE)
        return table


def _frame(rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a frame; list values (whole-array parameters) become lists."""
    return pd.DataFrame([{k: list(v) if isinstance(v, tuple) else v for k, v in r.items()} for r in rows])


class Progress:
    """done / failed / ETA: one updating line on a terminal, a line per tenth otherwise."""

    def __init__(self, total: int, *, already: int = 0, label: str = 'sweep', stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.total = total
        self.already = already
        self.label = label
        self.done = 0
        self.failed = 0
        self.t0 = time.monotonic()
        self._tenth = -1

    def __call__(self, row: dict[str, Any]) -> None:
        """Count one finished row."""
        self.done += 1
        self.failed += row.get('error') is not None
        finished = self.already + self.done
        rate = self.done / max(time.monotonic() - self.t0, 1e-9)
        eta = (self.total - finished) / rate if rate > 0 else float('inf')
        text = (f'{self.label}: {finished}/{self.total} done, {self.failed} failed or refused, '
                f'ETA {eta:.0f} s')
        if self.tty:
            self.stream.write(f'\r{text}   ' + ('\n' if finished == self.total else ''))
        elif (10 * finished) // max(self.total, 1) > self._tenth or finished == self.total:
            self._tenth = (10 * finished) // max(self.total, 1)
            self.stream.write(text + '\n')
        self.stream.flush()
