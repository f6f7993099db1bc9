"""`pjm run`: one scenario end to end -- configure, run an engine, record, report.

Two engines run the same objects and give the same trajectory:

* ``core`` -- the ROS-free loop below (:func:`run_core`), for speed;
* ``ros`` -- the real node graph in one process (:func:`pjm_sim.graph.run_graph`).

The loop, for N = round(duration / Ts) and k = 0..N (states 0..N, N plant steps)::

    state = sim.reset(); ref = make_reference(scenario, state.ee_position)
    chi_d, nu_d = ref(k Ts); out = controller.step(state.q, state.ee_position, chi_d, nu_d)
    record everything at stamp k Ts; if k < N: state = sim.step(out.omega)

Everything goes to a rosbag2 (MCAP, metadata v9) with the effective parameters in its custom
metadata, so :mod:`pjm_sim.analysis` can rebuild the report from the bag alone.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pjm_control.controller import PJMController
from pjm_sim.plant import InvalidConfigError, SimConfig, Simulator
from pjm_sim.recording import BagWriter, MessageFactory
from pjm_sim.run_config import (
    META_ENGINE,
    META_INIT,
    META_INTERRUPTED,
    META_PARAMS,
    META_STEPS,
    META_WALL,
    RunConfig,
    SimParams,
)
from pjm_sim.scenarios import make_reference

__all__ = [
    'ENGINES',
    'INIT_CHOICES',
    'EngineResult',
    'RunError',
    'apply_init',
    'check_joint_names',
    'check_sample_times',
    'ensure_local_dds',
    'metadata_for',
    'preflight',
    'resolve_urdf',
    'run_core',
    'sigint_sets',
    'sim_config',
    'stamp_ns',
]

ENGINES = ('ros', 'core')
INIT_CHOICES = ('paper', 'paper_literal', 'zero', 'random', 'true')


class RunError(Exception):
    """A run cannot start (bad output folder, unknown choice) or failed."""


@dataclass(frozen=True)
class EngineResult:
    """What an engine did.

    Attributes:
        steps: Plant steps taken.
        sim_time_s: Sim time reached.
        wall_time_s: Wall time the loop took.
        interrupted: Stopped early (Ctrl-C or stop event).
    """

    steps: int
    sim_time_s: float
    wall_time_s: float
    interrupted: bool


def stamp_ns(k: int, sample_time: float) -> int:
    """Stamp of state k: ``round(k Ts 1e9)`` ns (the same in both engines)."""
    return int(round(k * sample_time * 1e9))


def sim_config(params: SimParams) -> SimConfig:
    """The plant configuration of the ``pjm_sim`` parameters."""
    kwargs: dict[str, object] = {'sample_time': params.sample_time, 'substeps': params.substeps,
                                 'gui': params.gui}
    if params.urdf_path:
        kwargs['urdf_path'] = str(resolve_urdf(params.urdf_path))
    if params.ee_link:
        kwargs['ee_link'] = params.ee_link
    if params.q0:
        kwargs['q0'] = tuple(params.q0)
    return SimConfig(**kwargs)  # type: ignore[arg-type]


def resolve_urdf(path: str) -> Path:
    """A URDF path as given, or relative to ``pybullet_data`` (e.g. ``kuka_iiwa/model.urdf``).

    Raises:
        InvalidConfigError: neither exists (names the field ``urdf_path``).
    """
    given = Path(path).expanduser()
    if given.exists():
        return given
    import pybullet_data

    bundled = Path(pybullet_data.getDataPath()) / path
    if bundled.exists():
        return bundled
    raise InvalidConfigError('urdf_path', f'{path!r}: no such file here or in pybullet_data')


def apply_init(config: RunConfig, init: str, *, seed: int | None = None) -> RunConfig:
    """Set the controller's J_hat(0) method; ``true`` is the plant's Jacobian at q0.

    The true Jacobian is read here, once, from a throw-away simulator and handed to the
    controller as ``init_method: matrix``: the controller itself never sees the plant.
    """
    if init not in INIT_CHOICES:
        raise RunError(f'--init {init!r}: use one of {", ".join(INIT_CHOICES)}')
    changes: dict[str, object] = {}
    if seed is not None:
        changes['init_seed'] = seed
    if init == 'true':
        with Simulator(sim_config(config.sim.replace(gui=False))) as sim:
            J = np.asarray(sim.reset().jacobian)
        changes.update(init_method='matrix', init_matrix=tuple(float(v) for v in J.reshape(-1)))
    else:
        changes['init_method'] = init
    return RunConfig(config.sim, config.controller.replace(**changes), config.scenario, config.recorder)


def check_sample_times(config: RunConfig) -> None:
    """The controller must run at the plant's sample time.

    Raises:
        RunError: they differ.
    """
    ts = config.sim.sample_time
    if abs(config.controller.sample_time - ts) > 1e-15:
        raise RunError(f'pjm_controller sample_time {config.controller.sample_time} differs from '
                       f'pjm_sim sample_time {ts}: set both to the same value')


def check_joint_names(config: RunConfig, names: tuple[str, ...] | list[str]) -> None:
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
    end-effector link, q0), joint names against the controller's, and J_hat(0) (rank).

    Raises:
        RunError, SimulatorError, ControlError: with the offending key named.
    """
    check_sample_times(config)
    with Simulator(sim_config(config.sim.replace(gui=False))) as sim:
        sim.reset()
        names = tuple(sim.joint_names)
    check_joint_names(config, names)
    PJMController(config.controller)


def metadata_for(config: RunConfig, *, engine: str, init: str) -> dict[str, str]:
    """Custom metadata that lets a bag be analysed alone."""
    return {META_PARAMS: config.dump(), META_ENGINE: engine, META_INIT: init}


def run_core(config: RunConfig, bag_path: Path, *, metadata: dict[str, str] | None = None,
             progress: Callable[[float], None] | None = None,
             stop: threading.Event | None = None) -> EngineResult:
    """Run the scenario without ROS and record it to ``bag_path``.

    Ctrl-C (KeyboardInterrupt) or ``stop`` ends the loop early; the bag is closed either way.
    """
    check_sample_times(config)
    ts = config.sim.sample_time
    n_steps = int(round(config.scenario.duration / ts))
    factory = MessageFactory()
    controller = PJMController(config.controller)
    frame = config.sim.frame_id
    ref_frame = config.scenario.frame_id
    interrupted = False
    k = 0
    t0 = time.perf_counter()
    with Simulator(sim_config(config.sim)) as sim:
        names = sim.joint_names
        check_joint_names(config, names)  # before the bag exists: a refusal leaves nothing behind
        state = sim.reset()
        reference = make_reference(config.scenario, state.ee_position, sample_time=ts)
        with BagWriter(bag_path, storage=config.recorder.storage, custom_metadata=metadata) as bag:
            try:
                for k in range(n_steps + 1):
                    stamp = stamp_ns(k, ts)
                    chi_d, nu_d = reference(k * ts)
                    out = controller.step(state.q, state.ee_position, chi_d, nu_d)
                    _record(bag, factory, stamp, names, frame, ref_frame, state, chi_d, nu_d, out)
                    if stop is not None and stop.is_set():
                        interrupted = True
                        break
                    if k < n_steps:
                        state = sim.step(out.omega)
                    if progress is not None and k % 50 == 0:
                        progress(k / max(n_steps, 1))
            except KeyboardInterrupt:
                interrupted = True
            wall = time.perf_counter() - t0
            bag.set_custom_metadata(META_WALL, repr(wall))
            bag.set_custom_metadata(META_STEPS, str(k))
            bag.set_custom_metadata(META_INTERRUPTED, 'true' if interrupted else 'false')
    if progress is not None:
        progress(1.0)
    return EngineResult(k, k * ts, wall, interrupted)


def _record(bag: BagWriter, f: MessageFactory, stamp: int, names, frame: str, ref_frame: str,
            state, chi_d, nu_d, out) -> None:  # noqa: ANN001 - internal, types above
    bag.write('/clock', stamp, f.clock(stamp))
    bag.write('/joint_states', stamp, f.joint_state(stamp, names, state.q, state.dq))
    bag.write('/ee_pose', stamp, f.pose_stamped(stamp, frame, state.ee_position, state.ee_orientation))
    bag.write('/pjm/true_jacobian', stamp, f.matrix_msg(state.jacobian))
    bag.write('/pjm/reference', stamp, f.point_stamped(stamp, ref_frame, chi_d))
    bag.write('/pjm/reference_velocity', stamp, f.vector3_stamped(stamp, ref_frame, nu_d))
    bag.write('/velocity_controller/commands', stamp, f.vector_msg(out.omega))
    bag.write('/pjm/jacobian', stamp, f.matrix_msg(out.J_hat))
    bag.write('/pjm/error', stamp, f.vector3_stamped(stamp, frame, out.error))
    bag.write('/pjm/gains', stamp, f.vector3_stamped(stamp, frame, out.gains))
    bag.write('/pjm/fren_input', stamp, f.vector3_stamped(stamp, frame, out.fren_input))


@contextlib.contextmanager
def sigint_sets(stop: threading.Event) -> Iterator[threading.Event]:
    """Inside the block, the first Ctrl-C only sets ``stop`` (the engines end between steps, so no
    KeyboardInterrupt lands mid-write); a second one interrupts as usual."""
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: object) -> None:
        stop.set()
        signal.signal(signal.SIGINT, previous)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


def ensure_local_dds(environ: dict[str, str] | None = None) -> None:
    """Keep DDS on this host with a run-unique domain, unless the user chose otherwise."""
    env = os.environ if environ is None else environ
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
