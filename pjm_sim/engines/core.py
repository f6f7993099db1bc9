"""The ROS-free engine of ``pjm run``: plant, reference and controller in one loop, recorded.

For N = :meth:`~pjm_sim.run_config.RunConfig.step_count` and k = 0..N (states 0..N, N plant steps)::

    state = sim.reset(); ref = make_reference(scenario, state.ee_position)
    chi_d, nu_d = ref(k Ts); out = controller.step(q_c(state.q), state.ee_position, chi_d, nu_d)
    record everything at stamp k Ts; if k < N: state = sim.step(out.omega)

The same trajectory as the node graph (:mod:`pjm_sim.engines.ros`), bit for bit. Each state's numbers
are one row (:class:`~pjm_sim.engines.steps.StepLayout`); the loop hands it to the bag's writer on
the other core (:class:`~pjm_sim.engines.bag_process.BagProcess`, a child process that packs the
messages, :mod:`pjm_sim.engines.step_messages`) and, when asked, keeps it in memory
(:class:`~pjm_sim.engines.steps.StepSeries`): a sweep run analyses those series without any bag.
With ``pjm_recorder.unexcited_twin`` the run without excitation (:mod:`pjm_sim.engines.twin`) is
simulated first and its poses ride in the rows to both sinks (/pjm/unexcited_ee_pose).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from pathlib import Path

from pjm_control import interface as itf
from pjm_control.pose_controller import make_controller
from pjm_sim.engines.bag_process import BagProcess
from pjm_sim.engines.common import RunResult, check_joint_names, check_sample_times
from pjm_sim.engines.pose_task import pose_inputs
from pjm_sim.engines.steps import StepLayout, StepSeries
from pjm_sim.engines.twin import FloatArray, TwinInterrupted, unexcited_poses
from pjm_sim.plant import Simulator
from pjm_sim.run_config import META_INTERRUPTED, META_STEPS, META_WALL, RunConfig
from pjm_sim.scenarios import make_reference

__all__ = ['run_core']


def _twin(config: RunConfig, stop: threading.Event | None) -> tuple[tuple[FloatArray, FloatArray] | None,
                                                                     threading.Event | None]:
    """The unexcited twin's poses (:mod:`pjm_sim.engines.twin`); interrupted, None and a set stop
    event, so that the run records its first state only and ends as interrupted."""
    try:
        return unexcited_poses(config, stop=stop), stop
    except (TwinInterrupted, KeyboardInterrupt):
        stopped = threading.Event()
        stopped.set()
        return None, stopped


def run_core(config: RunConfig, bag_path: Path | None, *, metadata: dict[str, str] | None = None,
             progress: Callable[[float], None] | None = None,
             stop: threading.Event | None = None, keep_series: bool = False) -> RunResult:
    """Run the scenario without ROS and record it to ``bag_path``.

    ``stop`` (or a KeyboardInterrupt) ends the loop between steps; the bag is closed either way.
    With ``keep_series`` the result carries the run's topics as the bag would give them
    (:attr:`RunResult.series`); ``bag_path`` None records no bag (then ``keep_series`` is the point).
    """
    check_sample_times(config)
    ts = config.sim.sample_time
    n_steps = config.step_count()
    controller = make_controller(config.controller)
    pose = config.controller.task == 'pose'  # doc/pose.md: 6-row task, 7-vector pose in, 6 x n Jacobians
    topics = config.recorded_topics()
    interrupted = False
    k = 0
    writer = None if bag_path is None else BagProcess(config, bag_path, metadata=metadata)  # before the simulator
    t0 = time.perf_counter()
    with writer if writer is not None else contextlib.nullcontext(), Simulator(config.sim) as sim:
        check_joint_names(config, sim.command_joints)  # before the bag exists: a refusal leaves nothing behind
        twin = None
        if config.recorder.unexcited_twin and itf.UNEXCITED_EE_POSE in topics:
            twin, stop = _twin(config, stop)
        layout = StepLayout(n_state=len(sim.joint_names), n_joints=len(config.controller.joint_names),
                            true_jacobian=itf.TRUE_JACOBIAN in topics, true_pose=itf.TRUE_EE_POSE in topics,
                            twin_pose=twin is not None, pose=pose)
        series = StepSeries(layout, topics=topics, joint_names=sim.joint_names, sample_time=ts,
                            capacity=n_steps + 1) if keep_series else None
        q_c = sim.commanded  # the controller's joints, as its node maps /joint_states by name
        state = sim.state  # a new simulator is reset already (reset() would load the world a second time)
        reference = make_reference(config.scenario, state.ee_position, sample_time=ts,
                                   orientation0=tuple(state.ee_orientation.tolist()) if pose else None)
        if writer is not None:
            writer.open(layout=layout, joint_names=sim.joint_names, urdf_path=sim.urdf_path, n_steps=n_steps)
        try:
            for k in range(n_steps + 1):
                chi_d, nu_d = reference(k * ts)
                twin_k = None if twin is None else (twin[0][k], twin[1][k])
                if pose:
                    chi, goal, nu_d6 = pose_inputs(state, reference, k * ts, chi_d, nu_d)
                    out = controller.step(q_c(state.q), chi, goal, nu_d6)
                    J6 = sim.pose_jacobian(sim.true_state.q) if layout.true_jacobian else None
                    row = layout.row(state, sim.true_state, chi_d, nu_d, out, twin=twin_k, pose_jacobian=J6,
                                     goal_orientation=goal[3:])
                else:
                    out = controller.step(q_c(state.q), state.ee_position, chi_d, nu_d)
                    row = layout.row(state, sim.true_state, chi_d, nu_d, out, twin=twin_k)
                if writer is not None:
                    writer.put(row)
                if series is not None:
                    series.put(row)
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
        final = {META_WALL: repr(wall), META_STEPS: str(k), META_INTERRUPTED: 'true' if interrupted else 'false'}
        if writer is not None:
            writer.close(final)
    if progress is not None:
        progress(1.0)
    contents = series.contents({**(metadata or {}), **final}) if series is not None else None
    return RunResult(k, k * ts, wall, interrupted, series=contents)
