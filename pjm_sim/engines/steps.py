"""One step of the core engine as one flat row of numbers, and a run's rows kept in memory.

The loop of :func:`~pjm_sim.engines.core.run_core` hands each state k to its sinks as a float64 row
(:class:`StepLayout`): the simulator's state (q, dq, the end-effector pose, the true Jacobian and
true pose when recorded), the unexcited twin's pose when recorded (:mod:`pjm_sim.engines.twin`), the
reference (chi_d, nu_d) and the controller's output. From such rows
the bag's messages are packed (:mod:`pjm_sim.engines.step_messages`), and :class:`StepSeries` keeps
them for the analysis without a bag: :meth:`StepSeries.contents` gives the
:class:`~pjm_sim.recording.BagContents` that :func:`~pjm_sim.recording.read_bag` reads from the bag
of the same run, bit for bit (the values are the same float64 numbers, the stamps k Ts).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pjm_control import interface as itf
from pjm_control.controller import ControlOutput
from pjm_sim.plant import SimState
from pjm_sim.recording import BagContents, TopicSeries

__all__ = ['StepLayout', 'StepSeries']

FloatArray = NDArray[np.float64]


class StepLayout:
    """Where each of one step's numbers sits in a row.

    Args:
        n_state: Joints of /joint_states (every movable joint).
        n_joints: Commanded joints (the controller's).
        true_jacobian: The row carries the true Jacobian (when /pjm/true_jacobian is recorded).
        true_pose: The row carries the true end-effector pose (when /pjm/true_ee_pose is recorded).
        twin_pose: The row carries the unexcited twin's true end-effector pose (when
            /pjm/unexcited_ee_pose is recorded and the twin ran).
        pose: Task pose (doc/pose.md): the Jacobians are 6 x n and the row also carries the goal
            orientation and the orientation rows of error, gains and FREN input (after every field of the
            position task, whose layout it leaves as it is).
    """

    def __init__(self, *, n_state: int, n_joints: int, true_jacobian: bool, true_pose: bool,
                 twin_pose: bool = False, pose: bool = False) -> None:
        n = n_joints
        self.task_rows = 6 if pose else 3
        sizes = [('q', n_state), ('dq', n_state), ('ee_position', 3), ('ee_orientation', 4)]
        if true_jacobian:
            sizes.append(('true_jacobian', self.task_rows * n))
        if true_pose:
            sizes += [('true_position', 3), ('true_orientation', 4)]
        if twin_pose:
            sizes += [('twin_position', 3), ('twin_orientation', 4)]
        sizes += [('chi_d', 3), ('nu_d', 3), ('omega', n), ('J_hat', self.task_rows * n), ('error', 3), ('gains', 3),
                  ('fren_input', 3), ('excitation', n)]
        if pose:
            sizes += [('goal_orientation', 4), ('orientation_error', 3), ('orientation_gains', 3),
                      ('orientation_fren_input', 3)]
        self.fields: dict[str, slice] = {}
        at = 0
        for name, size in sizes:
            self.fields[name] = slice(at, at + size)
            at += size
        self.width = at
        self.n_joints = n
        self.true_jacobian = true_jacobian
        self.true_pose = true_pose
        self.twin_pose = twin_pose
        self.pose = pose

    def row(self, state: SimState, truth: SimState, chi_d: object, nu_d: object, out: ControlOutput, *,
            twin: tuple[object, object] | None = None, pose_jacobian: FloatArray | None = None,
            goal_orientation: FloatArray | None = None) -> FloatArray:
        """The numbers of one state (``truth``: the plant's true state, read when the row carries it;
        ``twin``: the unexcited twin's true position and orientation at this state, when it does).

        With task pose, ``out`` is the 6-row output, ``pose_jacobian`` the plant's true 6 x n Jacobian
        (when the row carries one) and ``goal_orientation`` the goal quaternion (x, y, z, w).
        """
        parts: list[Any] = [state.q, state.dq, state.ee_position, state.ee_orientation]
        if self.true_jacobian:
            parts.append(np.ravel(state.jacobian if pose_jacobian is None else pose_jacobian))
        if self.true_pose:
            parts += [truth.ee_position, truth.ee_orientation]
        if self.twin_pose:
            if twin is None:
                raise TypeError('StepLayout.row: the layout carries the unexcited twin\'s pose; pass twin')
            parts += list(twin)
        if not self.pose:
            parts += [chi_d, nu_d, out.omega, np.ravel(out.J_hat), out.error, out.gains, out.fren_input,
                      out.excitation]
            return np.concatenate(parts, dtype=np.float64)
        parts += [chi_d, nu_d, out.omega, np.ravel(out.J_hat), out.error[:3], out.gains[:3], out.fren_input[:3],
                  out.excitation, goal_orientation, out.error[3:], out.gains[3:], out.fren_input[3:]]
        return np.concatenate(parts, dtype=np.float64)

    def views(self, row: FloatArray) -> dict[str, FloatArray]:
        """Each field of one row, a view of it; the Jacobians as (3, n), or (6, n) with task pose."""
        out = {name: row[s] for name, s in self.fields.items()}
        for name in ('true_jacobian', 'J_hat'):
            if name in out:
                out[name] = out[name].reshape(self.task_rows, self.n_joints)
        return out

    def split(self, rows: FloatArray) -> dict[str, FloatArray]:
        """Each field of ``rows`` (one row, or a stack of them, steps first) as its own contiguous array;
        the Jacobians as (..., 3, n), or (..., 6, n) with task pose."""
        out = {name: np.ascontiguousarray(rows[..., s]) for name, s in self.fields.items()}
        for name in ('true_jacobian', 'J_hat'):
            if name in out:
                out[name] = out[name].reshape(*out[name].shape[:-1], self.task_rows, self.n_joints)
        return out


_SERIES: dict[str, tuple[tuple[str, str], ...]] = {
    itf.CLOCK: (),
    itf.JOINT_STATES: (('position', 'q'), ('velocity', 'dq')),
    itf.EE_POSE: (('xyz', 'ee_position'), ('xyzw', 'ee_orientation')),
    itf.TRUE_JACOBIAN: (('data', 'true_jacobian'),),
    itf.TRUE_EE_POSE: (('xyz', 'true_position'), ('xyzw', 'true_orientation')),
    itf.UNEXCITED_EE_POSE: (('xyz', 'twin_position'), ('xyzw', 'twin_orientation')),
    itf.REFERENCE: (('xyz', 'chi_d'),),
    itf.REFERENCE_VELOCITY: (('xyz', 'nu_d'),),
    itf.COMMANDS: (('data', 'omega'),),
    itf.JACOBIAN: (('data', 'J_hat'),),
    itf.ERROR: (('xyz', 'error'),),
    itf.GAINS: (('xyz', 'gains'),),
    itf.FREN_INPUT: (('xyz', 'fren_input'),),
    itf.EXCITATION: (('data', 'excitation'),),
    itf.REFERENCE_POSE: (('xyz', 'chi_d'), ('xyzw', 'goal_orientation')),
    itf.ORIENTATION_ERROR: (('xyz', 'orientation_error'),),
    itf.ORIENTATION_GAINS: (('xyz', 'orientation_gains'),),
    itf.ORIENTATION_FREN_INPUT: (('xyz', 'orientation_fren_input'),),
}
"""Interface topic -> its arrays as :func:`~pjm_sim.recording.read_bag` names them, and the row field of each."""
_POSE_ONLY = frozenset(t.name for t in itf.POSE_TOPICS)


class StepSeries:
    """A run's rows kept in memory: the series of its topics without a bag.

    Args:
        layout: The rows' layout.
        topics: The recorded topics, in registration order (as the bag would hold them; the viewer
            topics carry nothing the analysis reads and are left out, as the reader leaves them out).
        joint_names: The names of /joint_states.
        sample_time: Ts [s]: state k is stamped k Ts (:func:`~pjm_control.interface.step_stamp_ns`).
        capacity: Rows to hold (N + 1 for a run of N steps).
    """

    def __init__(self, layout: StepLayout, *, topics: Sequence[str], joint_names: Sequence[str],
                 sample_time: float, capacity: int) -> None:
        self.layout = layout
        self.topics = tuple(t for t in topics if t in _SERIES and (layout.pose or t not in _POSE_ONLY))
        self.joint_names = tuple(joint_names)
        self.sample_time = sample_time
        self._rows = np.empty((capacity, layout.width), dtype=np.float64)
        self._count = 0

    def put(self, row: FloatArray) -> None:
        """Keep the next state's row."""
        self._rows[self._count] = row
        self._count += 1

    def contents(self, custom_metadata: Mapping[str, str]) -> BagContents:
        """The rows so far as the reader gives the bag of the same run (``custom_metadata``: the bag's)."""
        n = self._count
        stamps = np.array([itf.step_stamp_ns(k, self.sample_time) for k in range(n)], dtype=np.int64)
        fields = self.layout.split(self._rows[:n])
        topics = {name: self._series(name, stamps, fields) for name in self.topics}
        return BagContents(None, dict(custom_metadata), topics, self.joint_names if n else ())

    def _series(self, name: str, stamps: NDArray[np.int64], fields: dict[str, FloatArray]) -> TopicSeries:
        """One topic's series; a recorded topic the rows do not carry (the unexcited twin interrupted
        before the run) is empty, as its registered connection without messages reads from the bag."""
        pairs = _SERIES[name]
        if any(field not in fields for _, field in pairs):
            return TopicSeries(name, np.empty(0, dtype=np.int64), {array: np.empty(0) for array, _ in pairs})
        return TopicSeries(name, stamps.copy(), {array: fields[field] for array, field in pairs})
