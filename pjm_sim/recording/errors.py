"""The exceptions of :mod:`pjm_sim.recording`, and the one phrasing of "that bag exists" and "the disk is full"."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ['BagExistsError', 'DiskFullError', 'RecordingError']


class RecordingError(Exception):
    """A bag cannot be written or read as asked."""


class BagExistsError(RecordingError, FileExistsError):
    """The bag path exists already: bags are never overwritten."""

    @classmethod
    def at(cls, path: str | Path, *, fix: str = 'choose a new path or delete the old bag') -> BagExistsError:
        """The error for ``path``, with what to do (``fix``) at the end of its one line."""
        return cls(f'bag path {str(path)!r} exists already and bags are never overwritten: {fix}')



class DiskFullError(RecordingError):
    """The disk holding a bag is full (ENOSPC) or over quota (EDQUOT): the bag cannot grow.

    The writer stops writing and leaves the bag unclosed: what it flushed before stays on disk and
    :func:`~pjm_sim.recording.recover_bag` (``pjm report``) recovers it. A node that records
    catches this class to stop the run or warn (the writer raises it from every write after).
    """

    @classmethod
    def at(cls, path: str | Path) -> DiskFullError:
        """The error for a bag at ``path``, naming the mount point of its disk."""
        mount = Path(path).absolute()
        while not os.path.ismount(mount) and mount != mount.parent:
            mount = mount.parent
        return cls(f'the disk mounted at {str(mount)!r} is full: bag {str(path)!r} cannot be written further; '
                   f'free space there or record to another disk (what was flushed before is kept: '
                   f'`pjm report` recovers it)')
