"""The exceptions of :mod:`pjm_sim.recording`, and the one phrasing of "that bag exists"."""

from __future__ import annotations

from pathlib import Path

__all__ = ['BagExistsError', 'RecordingError']


class RecordingError(Exception):
    """A bag cannot be written or read as asked."""


class BagExistsError(RecordingError, FileExistsError):
    """The bag path exists already: bags are never overwritten."""

    @classmethod
    def at(cls, path: str | Path, *, fix: str = 'choose a new path or delete the old bag') -> BagExistsError:
        """The error for ``path``, with what to do (``fix``) at the end of its one line."""
        return cls(f'bag path {str(path)!r} exists already and bags are never overwritten: {fix}')

