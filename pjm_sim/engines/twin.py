"""The unexcited twin of a run: the same scenario, plant and controller with ``excitation: none``.

``pjm_recorder.unexcited_twin`` (core engine) runs it in the same process before the run itself
and records its true end-effector pose on /pjm/unexcited_ee_pose at the run's stamps, so that the
cost of exciting (:mod:`pjm_sim.excitation_cost`) is computed from the bag alone: the deviation of
the excited run from the run it would have been. The twin's plant is a second simulator with the
same parameters, so a noisy plant gives it the same noise (one seeded stream, drawn in a fixed
order whatever the state) and only the excitation differs.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
from numpy.typing import NDArray

from pjm_control.pose_controller import make_controller
from pjm_sim.engines.pose_task import pose_inputs
from pjm_sim.plant import Simulator
from pjm_sim.run_config import RunConfig
from pjm_sim.scenarios import make_reference

__all__ = ['TwinInterrupted', 'unexcited_config', 'unexcited_poses']

FloatArray = NDArray[np.float64]


class TwinInterrupted(Exception):
    """The stop event was set while the twin ran."""


def unexcited_config(config: RunConfig) -> RunConfig:
    """``config`` with the controller's excitation off (every other parameter kept)."""
    controller = dataclasses.replace(config.controller, excitation='none')
    return dataclasses.replace(config, controller=controller)


def unexcited_poses(config: RunConfig, *, stop: threading.Event | None = None) -> tuple[FloatArray, FloatArray]:
    """The twin's true end-effector positions (N + 1, 3) and orientations (N + 1, 4), states k = 0..N.

    Raises:
        TwinInterrupted: ``stop`` was set.
    """
    twin = unexcited_config(config)
    ts = twin.sim.sample_time
    n_steps = twin.step_count()
    controller = make_controller(twin.controller)  # task pose too (doc/pose.md)
    pose = twin.controller.task == 'pose'
    positions = np.empty((n_steps + 1, 3))
    orientations = np.empty((n_steps + 1, 4))
    with Simulator(twin.sim) as sim:
        q_c = sim.commanded
        state = sim.state  # a new simulator is reset already
        reference = make_reference(twin.scenario, state.ee_position, sample_time=ts,
                                   orientation0=tuple(state.ee_orientation.tolist()) if pose else None)
        for k in range(n_steps + 1):
            truth = sim.true_state
            positions[k], orientations[k] = truth.ee_position, truth.ee_orientation
            if k == n_steps:
                break
            if stop is not None and stop.is_set():
                raise TwinInterrupted(f'stopped at step {k} of the unexcited twin')
            chi_d, nu_d = reference(k * ts)
            if pose:
                out = controller.step(q_c(state.q), *pose_inputs(state, reference, k * ts, chi_d, nu_d))
            else:
                out = controller.step(q_c(state.q), state.ee_position, chi_d, nu_d)
            state = sim.step(out.omega)
    return positions, orientations
