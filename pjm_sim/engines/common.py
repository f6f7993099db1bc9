"""What both engines share: the result type, the preflight checks and the DDS environment.

ROS-free: the ros engine (:mod:`pjm_sim.engines.ros`) imports rclpy, this module does not.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from collections.abc import Iterable, MutableMapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from pjm_control import interface as itf
from pjm_control.pose_controller import make_controller
from pjm_sim.plant import Simulator
from pjm_sim.recording import BagContents
from pjm_sim.run_config import META_ENGINE, META_INIT, META_PARAMS, RunConfig

__all__ = [
    'DOMAIN_CANDIDATES',
    'ENGINES',
    'INIT_CHOICES',
    'DomainLease',
    'RunError',
    'RunResult',
    'apply_init',
    'check_joint_names',
    'check_sample_times',
    'check_topics',
    'init_label',
    'choose_domain',
    'domains_in_use',
    'local_dds_environment',
    'metadata_for',
    'preflight',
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
        series: The run's topics as arrays, as the reader gives its bag (the core engine's
            ``keep_series``), or None.
    """

    steps: int
    sim_time_s: float
    wall_time_s: float
    interrupted: bool
    timed_out: bool = False
    series: BagContents | None = None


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
    """The plant's Jacobian at q0 over the commanded joints, row-major, as ``init_matrix`` takes it (6 x n with
    task pose)."""
    with Simulator(config.sim.replace(gui=False)) as sim:
        state = sim.state  # a new simulator is reset already
        J = np.asarray(sim.pose_jacobian(state.q) if config.controller.task == 'pose' else state.jacobian)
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
        RunError: naming the missing topics, or a task-pose topic of a position run.
    """
    from pjm_sim.analysis import REQUIRED

    missing = [t for t in REQUIRED if t not in config.recorder.topic_names()]
    if missing:
        raise RunError(f'pjm_recorder.topics: the report needs {", ".join(missing)}; add them, or leave '
                       f'topics empty to record every interface topic')
    pose_only = [t.name for t in itf.POSE_TOPICS if t.name in config.recorder.topic_names()]
    if pose_only and config.controller.task != 'pose':
        raise RunError(f'pjm_recorder.topics: {", ".join(pose_only)} carry task pose only (doc/pose.md); remove '
                       f'them or set pjm_controller.task pose')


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
    """The controller must command exactly the simulator's ``command_joints``, in their order (the
    Float64MultiArray carries no names, so only ``pjm run`` can compare the two lists).

    Args:
        config: The run's parameters.
        names: The simulator's commanded joints (:attr:`pjm_sim.plant.Simulator.command_joints`).

    Raises:
        RunError: they differ, naming both lists.
    """
    if tuple(names) != tuple(config.controller.joint_names):
        chosen = 'pjm_sim command_joints' if config.sim.command_joints else \
            "the simulated robot's movable joints (pjm_sim command_joints empty)"
        raise RunError(f'pjm_controller joint_names {list(config.controller.joint_names)} differ from {chosen} '
                       f'{list(names)}: make them the same list in the same order (and the J_hat(0) '
                       f'description match joint_names)')


def preflight(config: RunConfig) -> None:
    """Check what can fail before a run writes anything: sample times, the robot model (URDF,
    end-effector link, q0, command_joints), the commanded joints against the controller's, J_hat(0) (rank) and the
    recorded topics (:func:`check_topics`).

    Raises:
        RunError, SimulatorError, ControlError: with the offending key named.
    """
    check_sample_times(config)
    check_topics(config)
    with Simulator(config.sim.replace(gui=False)) as sim:
        names = tuple(sim.command_joints)
    check_joint_names(config, names)
    make_controller(config.controller)


def metadata_for(config: RunConfig, *, engine: str, init: str) -> dict[str, str]:
    """Custom metadata that lets a bag be analysed alone."""
    return {META_PARAMS: config.dump(), META_ENGINE: engine, META_INIT: init}


DOMAIN_CANDIDATES = range(10, 100)
"""Domains ``pjm`` may choose (each uses UDP ports 7400 + 250 d .. + 249, the RTPS port mapping)."""
_PORT_BASE, _DOMAIN_GAIN = 7400, 250


class DomainLease:
    """An advisory lock on one DDS domain, held while this process uses it (other ``pjm``
    processes and test suites skip a leased domain).

    Args:
        domain: The domain id.
        handle: The open, locked lock file (closed by :meth:`release`).
    """

    def __init__(self, domain: int, handle: IO[str]) -> None:
        self.domain = domain
        self._handle = handle

    @classmethod
    def acquire(cls, domain: int, *, lock_dir: Path | None = None) -> DomainLease | None:
        """Lease ``domain``, or None if another process holds it."""
        path = Path(lock_dir or tempfile.gettempdir()) / f'pjm-dds-domain-{domain}.lock'
        handle = path.open('a')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            return None
        return cls(domain, handle)

    def release(self) -> None:
        """Give the domain back (idempotent)."""
        self._handle.close()


def domains_in_use(proc_net: Path = Path('/proc/net')) -> set[int]:
    """Domains on which some DDS participant of this host has bound its ports (from the kernel's
    UDP socket tables; empty where they cannot be read)."""
    used: set[int] = set()
    for name in ('udp', 'udp6'):
        try:
            lines = (proc_net / name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ':' in fields[1]:
                port = int(fields[1].rsplit(':', 1)[1], 16)
                if port >= _PORT_BASE:
                    used.add((port - _PORT_BASE) // _DOMAIN_GAIN)
    return used


def choose_domain(candidates: Iterable[int] = DOMAIN_CANDIDATES, *, used: set[int] | None = None,
                  lock_dir: Path | None = None, seed: int | None = None) -> DomainLease:
    """A domain no participant of this host uses and no other ``pjm`` process has leased, checked
    in a random order (bounded: one look at the socket tables, one lock attempt per candidate).

    Raises:
        RunError: every candidate is in use.
    """
    busy = domains_in_use() if used is None else used
    order = [d for d in candidates if d not in busy]
    random.Random(seed).shuffle(order)
    for domain in order:
        lease = DomainLease.acquire(domain, lock_dir=lock_dir)
        if lease is not None:
            return lease
    raise RunError('no free DDS domain on this host: set ROS_DOMAIN_ID to one nobody uses')


def local_dds_environment(environ: MutableMapping[str, str] | None = None) -> DomainLease | None:
    """Keep DDS on this host, on a domain nobody else uses, unless the user chose otherwise.

    The one place the package chooses ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and ``ROS_DOMAIN_ID``
    (``pjm run --engine ros`` and the test suite call it before rclpy starts). Without a
    ``ROS_DOMAIN_ID`` it picks one with :func:`choose_domain`; a forced one is kept, and the ros
    engine then refuses to run beside a foreign publisher on its topics.

    Returns:
        The lease of the chosen domain (keep it while the domain is used), or None when
        ``ROS_DOMAIN_ID`` was set already.
    """
    env = os.environ if environ is None else environ
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if env.get('ROS_DOMAIN_ID'):
        return None
    lease = choose_domain()
    env['ROS_DOMAIN_ID'] = str(lease.domain)
    return lease
