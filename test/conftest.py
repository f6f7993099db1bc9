"""Test-wide environment: DDS on this host only, a domain nobody else uses, strict message fields.

Set before any test imports rclpy, by the package's one DDS-environment function (a user's own
ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_DOMAIN_ID is respected). The domain's lease is held for the
whole session, so a concurrent `pjm run` or test suite never picks the suite's domain.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from pjm_sim.engines.common import local_dds_environment

DOMAIN_LEASE = local_dds_environment()  # held until the session ends
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'

from cli_run import figure_files_off, no_figures  # noqa: E402
from pjm_sim.cli import main  # noqa: E402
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


@pytest.fixture
def report_json_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """``pjm report`` (and ``pjm run``'s report) draws nothing, neither figures nor the robot picture: for tests
    that read report.json or params.yaml alone (report.json never depends on the drawings)."""
    from pjm_sim import report
    from pjm_sim.figures import FigureStatus

    monkeypatch.setattr(report, 'write_figures', no_figures)
    monkeypatch.setattr(report, 'write_picture',
                        lambda *args, **kwargs: FigureStatus(report.PICTURE_CAPTION, False, 'not drawn in this test'))


@pytest.fixture(scope='session')
def core_run(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str, float], Path]:
    """``core_run(scenario, duration)``: the folder of ``pjm run scenario --engine core --duration duration``,
    run once per session in this process without figure files (:func:`cli_run.figure_files_off`): the
    reference that the ROS graphs' bags and reports are compared with. Read it, never write into it."""
    runs: dict[tuple[str, float], Path] = {}

    def run(scenario: str, duration: float) -> Path:
        if (scenario, duration) not in runs:
            out = tmp_path_factory.mktemp('core-run') / f'{scenario}-{duration:g}'
            with figure_files_off(), contextlib.redirect_stdout(io.StringIO()):
                code = main(['run', scenario, '--engine', 'core', '--duration', str(duration), '--out', str(out)])
            assert code == 0, f'pjm run {scenario} --engine core --duration {duration:g} exited {code}'
            runs[scenario, duration] = out
        return runs[scenario, duration]

    return run
