"""Test-wide environment: DDS on this host only, a domain nobody else uses, strict message fields.

Set before any test imports rclpy, by the package's one DDS-environment function (a user's own
ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_DOMAIN_ID is respected). The domain's lease is held for the
whole session, so a concurrent `pjm run` or test suite never picks the suite's domain.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator

import pytest

from pjm_sim.engines.common import local_dds_environment

DOMAIN_LEASE = local_dds_environment()  # held until the session ends
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'

from cli_run import figure_files_off  # noqa: E402
from ros_harness import ros  # noqa: E402, F401 - the fresh-Context fixture


@pytest.fixture(autouse=True)
def _interruptible_children() -> None:
    """A child process inherits an ignored or blocked SIGINT, and Python in it then never raises
    KeyboardInterrupt: a test that interrupts a child (`pjm run`, `pjm sweep`, a node) would see it run
    to its end (seen in full-suite runs only, never alone). Whatever a library or an earlier test left
    in this process, each test starts with SIGINT and SIGTERM unblocked and SIGINT not ignored."""
    if threading.current_thread() is threading.main_thread():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
        if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def no_figure_files() -> Iterator[None]:
    """Figures built but neither laid out nor written, :func:`cli_run.figure_files_off`."""
    with figure_files_off():
        yield
