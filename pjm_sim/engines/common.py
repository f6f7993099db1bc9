"""What both engines share: the result type, the preflight checks and the DDS environment.

ROS-free: the ros engine (:mod:`pjm_sim.engines.ros`) imports rclpy, this module does not.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping, Sequence
from dataclasses import dataclass

import numpy as np

from pjm_control.controller import PJMController
from pjm_sim.plant import Simulator, sim_config
from pjm_sim.run_config import META_ENGINE, META_INIT, META_PARAMS, RunConfig

__all__ = [
    'ENGINES',
    'INIT_CHOICES',
    'RunError',
    'RunResult',
    'apply_init',
    'check_joint_names',
    'check_sample_times',
    'check_topics',
    'init_label',
    'local_dds_environment',
    'metadata_for',
    'preflight',
    'step_count',
    'true_jacobian',
]

ENGINES = ('ros', 'core')
INIT_CHOICES = ('paper', 'paper_literal', 'zero', 'random', 'true')


class RunError(Exception):
    """A run cannot start (bad output folder, unknown choice, mismatched nodes) or failed."""


@dataclass(frozen=True)
class RunResult:
    """What an engine did.

    Attributes:
        steps: Plant steps taken.
        sim_time_s: Sim time reached.
        wall_time_s: Wall time of the loop.
        interrupted: Stopped early by the stop event (Ctrl-C).
        timed_out: Stopped early by the wall-time limit.
    """

    steps: int
    sim_time_s: float
    wall_time_s: float
    interrupted: bool
    timed_out: bool = False


def step_count(config: RunConfig) -> int:
    """N = round(duration / Ts): a run has states k = 0..N and N plant steps."""
    return int(round(config.scenario.duration / config.sim.sample_time))


def apply_init(config: RunConfig, init: str | None, *, seed: int | None = None) -> RunConfig:
    """Set the controller's J_hat(0) method (``None``: keep the config's) and seed; ``true`` is the
    plant's Jacobian at q0.

    The true Jacobian is read here, once, from a throw-away simulator and handed to the
    controller as ``init_method: matrix``: the controller itself never sees the plant.
    """
    if init is not None and init not in INIT_CHOICES:
        raise RunError(f'--init {init!r}: use one of {", ".join(INIT_CHOICES)}')
    changes: dict[str, object] = {}
    if seed is not None:
        changes['init_seed'] = seed
    if init == 'true':
        changes.update(init_method='matrix', init_matrix=true_jacobian(config))
    elif init is not None:
        changes['init_method'] = init
    return RunConfig(config.sim, config.controller.replace(**changes), config.scenario, config.recorder)


def true_jacobian(config: RunConfig) -> tuple[float, ...]:
    """The plant's Jacobian at q0, row-major, as ``init_matrix`` takes it."""
    with Simulator(sim_config(config.sim.replace(gui=False))) as sim:
        J = np.asarray(sim.reset().jacobian)
    return tuple(float(v) for v in J.reshape(-1))


def init_label(config: RunConfig) -> str:
    """The name of the config's J_hat(0) for reports: its ``init_method``, or ``true`` for a matrix
    that is exactly the plant's Jacobian at q0 (what ``--init true`` writes)."""
    c = config.controller
    if c.init_method == 'matrix' and c.init_matrix == true_jacobian(config):
        return 'true'
    return c.init_method


def check_topics(config: RunConfig) -> None:
    """``pjm run`` reports on its bag: the recorded topics must include the ones the report needs.

    Raises:
        RunError: naming the missing topics.
    """
    from pjm_sim.analysis import REQUIRED

    missing = [t for t in REQUIRED if t not in config.recorder.topic_names()]
    if missing:
        raise RunError(f'pjm_recorder.topics: the report needs {", ".join(missing)}; add them, or leave '
                       f'topics empty to record every interface topic')


def check_sample_times(config: RunConfig) -> None:
    """The controller must run at the plant's sample time.

    Raises:
        RunError: they differ.
    """
    ts = config.sim.sample_time
    if abs(config.controller.sample_time - ts) > 1e-15:
        raise RunError(f'pjm_controller sample_time {config.controller.sample_time} differs from '
                       f'pjm_sim sample_time {ts}: set both to the same value')


def check_joint_names(config: RunConfig, names: Sequence[str]) -> None:
    """The controller must drive the simulated robot's joints, in its order.

    Raises:
        RunError: they differ.
    """
    if tuple(names) != tuple(config.controller.joint_names):
        raise RunError(f'pjm_controller joint_names {list(config.controller.joint_names)} differ from the '
                       f'simulated robot\'s joints {list(names)}: set joint_names (and the J_hat(0) '
                       f'description) for this robot')


def preflight(config: RunConfig) -> None:
    """Check what can fail before a run writes anything: sample times, the robot model (URDF,
    end-effector link, q0), joint names against the controller's, J_hat(0) (rank) and the
    recorded topics (:func:`check_topics`).

    Raises:
        RunError, SimulatorError, ControlError: with the offending key named.
    """
    check_sample_times(config)
    check_topics(config)
    with Simulator(sim_config(config.sim.replace(gui=False))) as sim:
        sim.reset()
        names = tuple(sim.joint_names)
    check_joint_names(config, names)
    PJMController(config.controller)


def metadata_for(config: RunConfig, *, engine: str, init: str) -> dict[str, str]:
    """Custom metadata that lets a bag be analysed alone."""
    return {META_PARAMS: config.dump(), META_ENGINE: engine, META_INIT: init}


def local_dds_environment(environ: MutableMapping[str, str] | None = None) -> None:
    """Keep DDS on this host with a run-unique domain, unless the user chose otherwise.

    The one place the package chooses ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and ``ROS_DOMAIN_ID``
    (``pjm run --engine ros`` and the test suite call it before rclpy starts).
    """
    env = os.environ if environ is None else environ
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
