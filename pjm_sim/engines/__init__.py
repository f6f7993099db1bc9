"""The two engines of ``pjm run``, side by side, with one result type and one preflight.

* ``core`` (:mod:`pjm_sim.engines.core`): plant, reference and controller in one ROS-free loop;
* ``ros`` (:mod:`pjm_sim.engines.ros`): the four real nodes in one process, over real topics.

Both record the same bag and give the same trajectory bit for bit; :func:`run` picks one.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from pjm_sim.engines.common import (
    ENGINES,
    INIT_CHOICES,
    RunError,
    RunResult,
    apply_init,
    init_label,
    local_dds_environment,
    metadata_for,
    preflight,
)
from pjm_sim.run_config import RunConfig

__all__ = [
    'ENGINES',
    'INIT_CHOICES',
    'RunError',
    'RunResult',
    'apply_init',
    'init_label',
    'local_dds_environment',
    'metadata_for',
    'preflight',
    'run',
]


def run(engine: str, config: RunConfig, bag_path: Path, *, metadata: dict[str, str] | None = None,
        progress: Callable[[float], None] | None = None, stop: threading.Event | None = None) -> RunResult:
    """Run ``config`` on ``engine`` (``'core'`` or ``'ros'``) and record it to ``bag_path``.

    The ros engine keeps DDS on this host (:func:`local_dds_environment`).

    Raises:
        RunError: an unknown engine, or rclpy cannot be imported for the ros engine.
    """
    if engine == 'core':
        from pjm_sim.engines.core import run_core

        return run_core(config, bag_path, metadata=metadata, progress=progress, stop=stop)
    if engine != 'ros':
        raise RunError(f'--engine {engine!r}: use one of {", ".join(ENGINES)}')
    if config.recorder.unexcited_twin:
        raise RunError('pjm_recorder.unexcited_twin: only the core engine runs the unexcited twin; use '
                       '--engine core or set it false')
    lease = local_dds_environment()
    try:
        try:
            from pjm_sim.engines.ros import run_ros
        except ImportError as exc:
            raise RunError(f'--engine ros needs rclpy ({exc}): install .[ros], source ROS 2, '
                           f'or use --engine core') from exc
        return run_ros(config, bag_path, metadata=metadata, progress=progress, stop=stop)
    finally:
        if lease is not None:
            lease.release()
