"""The shutdown watchdog: a way out that blocks ends the process with its stacks; a disarmed one does nothing."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from pjm_control.shutdown_watchdog import EXIT_CODE

CHILD = textwrap.dedent('''
    import sys, threading
    from pjm_control.shutdown_watchdog import arm
    dog = arm('child_node', deadline_s=0.2)
    if sys.argv[1] == 'disarm':
        dog.disarm()
        threading.Event().wait(0.6)  # longer than the deadline: the disarmed watchdog stays quiet
        print('ended by itself', flush=True)
    else:
        def stuck_in_shutdown():
            threading.Event().wait()  # blocks for good, like an executor that never returns
        stuck_in_shutdown()
''')


def _child(mode: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-c', CHILD, mode], capture_output=True, text=True, timeout=60)


def test_a_blocked_way_out_ends_with_one_line_and_the_stacks():
    result = _child('block')
    assert result.returncode == EXIT_CODE, result
    first = result.stderr.splitlines()[0]
    assert first.startswith('[FATAL] child_node: not ended 0.2 s after the shutdown began'), result.stderr
    assert 'stuck_in_shutdown' in result.stderr  # the stack says where it was


def test_a_disarmed_watchdog_does_nothing():
    result = _child('disarm')
    assert result.returncode == 0 and result.stdout == 'ended by itself\n' and result.stderr == '', result
