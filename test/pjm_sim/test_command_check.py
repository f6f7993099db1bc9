"""The simulator's verdict on a velocity command, without ROS."""

from __future__ import annotations

import numpy as np
import pytest

from pjm_sim.command_check import CommandHold, check_command

NAMES = ['a', 'b', 'c', 'd', 'e']
LIMITS = np.full(5, 1.0)


def test_a_good_command_is_applied_as_given() -> None:
    verdict = check_command([0.1, -0.2, 0.0, 1.0, -1.0], limits=LIMITS, names=NAMES)
    assert verdict.omega.tolist() == [0.1, -0.2, 0.0, 1.0, -1.0] and verdict.error is verdict.warning is None


@pytest.mark.parametrize(('data', 'words'), [([0.1] * 4, 'has 4 values, expected 5'), ([], 'has 0 values'),
                                             ([0.1, float('nan'), 0, 0, 0], 'not finite'),
                                             ([float('inf')] * 5, 'not finite')])
def test_a_bad_command_is_refused_with_zero_velocity(data: list[float], words: str) -> None:
    verdict = check_command(data, limits=LIMITS, names=NAMES)
    assert verdict.omega.tolist() == [0.0] * 5 and words in verdict.error and verdict.warning is None


def test_entries_beyond_the_limit_are_named_at_most_three() -> None:
    verdict = check_command([2.0, -3.0, 0.0, 4.0, 5.0], limits=LIMITS, names=NAMES)
    assert verdict.omega.tolist() == [2.0, -3.0, 0.0, 4.0, 5.0] and verdict.error is None
    assert verdict.warning == ('command beyond the velocity limit, clipped: '
                               'a 2 -> +-1, b -3 -> +-1, d 4 -> +-1 (+1 more)')


def test_realtime_holds_the_last_command_for_the_timeout_then_zero() -> None:
    zero, omega = np.zeros(2), np.array([0.2, 0.0])
    hold = CommandHold(timeout=0.3, zero=zero)
    applied, change = hold.current(now=5.0)
    assert applied is zero and change is None  # stale from the start: nothing to tell
    hold.put(omega, now=5.0)
    assert hold.current(now=5.1) == (omega, True)  # turned fresh
    assert hold.current(now=5.3) == (omega, None)
    applied, change = hold.current(now=5.31)
    assert applied is zero and change is False  # turned stale
    assert hold.current(now=9.0)[1] is None
    hold.put(omega, now=9.0)
    assert hold.current(now=9.0) == (omega, True)
    hold.restart()
    assert hold.current(now=9.0)[0] is zero
