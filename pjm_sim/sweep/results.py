"""Sweep results on disk: written incrementally, resumable, never duplicated, never mixed.

``DIR/results/part-<time>-<pid>-<sha256>.parquet`` receives the rows in batches as they arrive
(each part is written to a temporary name and renamed, so a killed sweep leaves only whole parts);
its name carries the SHA-256 of its bytes and its Parquet metadata the sweep's identity (a hash of
its run ids). ``DIR/results.parquet`` is the consolidated table, one row per run in sweep order,
rewritten at the end. A rerun reads the ids already in the parts and skips them: a damaged part
(truncated, empty, garbage: its bytes do not match its checksum) is moved to ``DIR/damaged/``,
named on stderr, and its runs run again; a part of another sweep is refused. ``DIR/spec.json``
records which sweep the folder holds, so a different spec is refused instead of mixed in. Bags a
spec keeps go to ``DIR/bags/<id>/``. Nothing is created before the first row (or
:meth:`ResultStore.consolidate`): a sweep refused before it runs leaves no folder behind.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import sys
import tarfile
import time
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, TextIO

import pandas as pd
import pyarrow as pa  # type: ignore[import-untyped]
import pyarrow.parquet as pq  # type: ignore[import-untyped]

from pjm_sim.sweep.runner import BAG_FIELD

__all__ = ['DAMAGED', 'Progress', 'ResultStore', 'StoreError', 'sweep_identity']

PARTS = 'results'
TABLE = 'results.parquet'
SPEC_FILE = 'spec.json'
DAMAGED = 'damaged'
"""Subfolder damaged part files are moved to."""
LOST = 'executor:'
"""Error prefix of a run the cluster lost (not the run's own failure): not finished."""
IDENTITY_KEY = b'pjm_sweep'
"""Parquet metadata key of a part's sweep identity."""
_PART = re.compile(r'^part-\d+-\d+-(?P<sha>[0-9a-f]{64})\.parquet$')
_LEGACY_PART = re.compile(r'^part-\d{20}-\d+\.parquet$')
"""A part written before parts carried a checksum: accepted if it reads and holds only this sweep's runs."""


class StoreError(Exception):
    """The output folder holds something else, or cannot be written."""


def sweep_identity(ids: Sequence[str]) -> str:
    """A sweep's identity: the hash of its run ids, in order."""
    return hashlib.sha256(json.dumps(list(ids)).encode()).hexdigest()[:24]


class ResultStore:
    """Rows of one sweep in ``root``.

    Args:
        root: The sweep's folder (created with the first row).
        identity: What defines the sweep (the run ids, in order); a folder holding another sweep
            is refused. ``None``: not resumable, ``root`` must be new or empty.
        batch: Rows per part file.
        max_age_s: A part is also written when its oldest row is this old.
        notes: Where set-aside parts are named (default stderr).

    Raises:
        StoreError: ``root`` is a file, holds another sweep or a part of another sweep.
    """

    def __init__(self, root: Path, *, identity: Sequence[str] | None, batch: int = 8,
                 max_age_s: float = 5.0, notes: TextIO | None = None) -> None:
        self.root = Path(root)
        self.parts = self.root / PARTS
        self.batch = batch
        self.max_age_s = max_age_s
        self.notes = notes
        self._pending: list[dict[str, Any]] = []
        self._since = 0.0
        self._ids = None if identity is None else list(identity)
        self.identity = uuid.uuid4().hex[:24] if self._ids is None else sweep_identity(self._ids)
        self._check_place()
        if self._ids is None:
            if self.root.exists() and any(self.root.iterdir()):
                raise StoreError(f'--out {self.root}: exists and is not empty; choose a new folder')
        else:
            self._check_identity(self._ids)
            self._part_files()  # damaged parts set aside, foreign ones refused, before anything runs

    def _check_place(self) -> None:
        """``root`` is a folder, or can become one."""
        for path in (self.root, *self.root.parents):
            if path.exists():
                if not path.is_dir():
                    what = 'is a file' if path == self.root else f'is inside {path}, which is a file'
                    raise StoreError(f'--out {self.root}: {what}, not a folder; give a folder')
                if not os.access(path, os.W_OK | os.X_OK):
                    raise StoreError(f'--out {self.root}: {path} is not writable; choose another folder')
                return

    def _check_identity(self, ids: list[str]) -> None:
        marker = self.root / SPEC_FILE
        if marker.exists():
            try:
                held = json.loads(marker.read_text()).get('ids')
            except (OSError, ValueError, AttributeError):
                raise StoreError(f'--out {self.root}: {marker} is damaged; choose a new folder') from None
            if held != ids:
                raise StoreError(f'--out {self.root}: holds a different sweep (its runs differ from this '
                                 f'spec\'s); choose a new folder')
            return
        if self.root.exists() and any(self.root.iterdir()):
            raise StoreError(f'--out {self.root}: exists, is not empty and holds no sweep; choose a new folder')

    def _ensure(self) -> None:
        """Create the folder and its ``spec.json`` (once a row or a table is written)."""
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
            marker = self.root / SPEC_FILE
            if self._ids is not None and not marker.exists():
                tmp = marker.with_suffix('.tmp')
                tmp.write_text(json.dumps({'ids': self._ids, 'sweep': self.identity}))
                os.replace(tmp, marker)
        except OSError as exc:
            raise StoreError(f'--out {self.root}: cannot write ({exc.strerror})') from None

    def _part_files(self) -> list[Path]:
        """The parts that belong here; damaged ones are moved aside (and named on ``notes``).

        Raises:
            StoreError: a part of another sweep.
        """
        good = []
        for part in sorted(self.parts.glob('part-*.parquet')):
            problem = self._problem(part)
            if problem is None:
                good.append(part)
            else:
                self._set_aside(part, problem)
        return good

    def _problem(self, part: Path) -> str | None:
        """Why ``part`` is damaged (``None``: it is sound).

        Raises:
            StoreError: it is sound but belongs to another sweep.
        """
        match = _PART.match(part.name)
        if match is None and not _LEGACY_PART.match(part.name):
            return 'not a part file name this store writes'
        if match is not None and hashlib.sha256(part.read_bytes()).hexdigest() != match['sha']:
            return 'its bytes do not match its checksum: truncated or changed'
        try:
            meta = pq.read_schema(part).metadata or {}
            ids = set(pd.read_parquet(part, columns=['id'])['id']) if match is None else set()
        except Exception as exc:  # pyarrow's errors on a file that is not Parquet
            return f'unreadable ({type(exc).__name__})'
        theirs = meta.get(IDENTITY_KEY, b'').decode(errors='replace')
        foreign = theirs != self.identity if match is not None else \
            self._ids is not None and not ids <= set(self._ids)
        if foreign:
            raise StoreError(f'--out {self.root}: {part} belongs to another sweep (sweep '
                             f'{theirs or "unknown"}, this one {self.identity}); move it out of {self.parts}')
        return None

    def _set_aside(self, part: Path, problem: str) -> None:
        target = self.root / DAMAGED / part.name
        target.parent.mkdir(exist_ok=True)
        os.replace(part, target)
        print(f'pjm: warning: {part} is damaged ({problem}); moved it to {target}; its runs will run again',
              file=self.notes or sys.stderr, flush=True)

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
            self._ensure()
            with tarfile.open(fileobj=io.BytesIO(bag), mode='r:gz') as tar:
                tar.extractall(self.root / 'bags' / row['id'], filter='data')
        if not self._pending:
            self._since = time.monotonic()
        self._pending.append(row)
        if len(self._pending) >= self.batch or time.monotonic() - self._since >= self.max_age_s:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows as one part file (named by its checksum, stamped with the sweep)."""
        if not self._pending:
            return
        self._ensure()
        name = f'part-{time.time_ns():020d}-{os.getpid()}'
        tmp = self.parts / f'.{name}.tmp'
        table = pa.Table.from_pandas(_frame(self._pending), preserve_index=False)
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), IDENTITY_KEY: self.identity.encode()})
        pq.write_table(table, tmp)
        os.replace(tmp, self.parts / f'{name}-{_sha256(tmp)}.parquet')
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
        self._ensure()
        table = self.table()
        tmp = self.root / f'.{TABLE}.tmp'
        table.to_parquet(tmp, index=False)
        os.replace(tmp, self.root / TABLE)
        return table


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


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
