"""A bound on how long a node process may take to end once it has been asked to.

A pjm node ends between callbacks when a signal shuts its context down, then destroys its nodes
(:func:`pjm_control.nodes.ros_adapters.spin_nodes`). If anything on that way blocks -- an executor
that does not return, a DDS participant that does not go -- the process would hang where the user
pressed Ctrl-C. :func:`arm` starts a daemon thread that, unless :meth:`Watchdog.disarm` comes first
within ``deadline_s``, writes one line and every thread's stack to stderr (so the place is known)
and ends the process with exit code :data:`EXIT_CODE`. ROS-free: plain threading and faulthandler.
"""

from __future__ import annotations

import faulthandler
import os
import sys
import threading
from typing import TextIO

__all__ = ['DEADLINE_S', 'EXIT_CODE', 'Watchdog', 'arm']

DEADLINE_S = 15.0
"""How long the way out may take (a recorder closing a long bag on a loaded machine takes ~1 s)."""
EXIT_CODE = 3
"""The exit code of a process the watchdog ended."""


class Watchdog:
    """One armed deadline; :meth:`disarm` it when the way out is done."""

    def __init__(self, *, name: str, deadline_s: float, stream: TextIO | None = None) -> None:
        self._done = threading.Event()
        self._name, self._deadline_s, self._stream = name, deadline_s, stream
        threading.Thread(target=self._watch, name='pjm-shutdown-watchdog', daemon=True).start()

    def disarm(self) -> None:
        """The process ended in time: the watchdog does nothing."""
        self._done.set()

    def _watch(self) -> None:
        if self._done.wait(self._deadline_s):
            return
        stream = self._stream or sys.stderr
        print(f'[FATAL] {self._name}: not ended {self._deadline_s:g} s after the shutdown began; the stacks of its '
              f'threads follow, then exit {EXIT_CODE}', file=stream, flush=True)
        faulthandler.dump_traceback(file=stream, all_threads=True)
        stream.flush()
        os._exit(EXIT_CODE)


def arm(name: str, *, deadline_s: float = DEADLINE_S, stream: TextIO | None = None) -> Watchdog:
    """Start a watchdog that ends the process ``deadline_s`` from now unless disarmed.

    Args:
        name: What the line names (the process's nodes).
        deadline_s: Seconds the way out may take.
        stream: Where the line and the stacks go (default: stderr; a real file, for faulthandler).
    """
    return Watchdog(name=name, deadline_s=deadline_s, stream=stream)
