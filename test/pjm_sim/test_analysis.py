"""Analysis details: pairing header-less commands with controller steps."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pjm_sim.analysis import _drop_trailing_watchdog_zeros
from pjm_sim.recording import TopicSeries


def _commands(*rows):
    msgs = [SimpleNamespace(data=np.array(r, dtype=float)) for r in rows]
    stamps = np.arange(len(msgs), dtype=np.int64)
    return TopicSeries('/velocity_controller/commands', 'std_msgs/msg/Float64MultiArray', stamps, stamps, msgs)


def test_trailing_watchdog_zero_is_not_paired():
    notes = []
    out = _drop_trailing_watchdog_zeros(notes, _commands([0.2, 0.2], [0.1, -0.1], [0.0, 0.0]), 2)
    assert len(out) == 2 and 'stale-input watchdog' in notes[0]


def test_a_non_zero_extra_command_is_left_for_the_count_check():
    notes = []
    cmd = _commands([0.2, 0.2], [0.1, -0.1], [0.3, 0.0])
    assert _drop_trailing_watchdog_zeros(notes, cmd, 2) is cmd and not notes
