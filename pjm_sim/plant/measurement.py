"""What the sensors report: the plant's true state with measurement noise and a delay line.

A real robot's controller never sees the true state: an encoder quantizes, a motion-capture system
jitters, and every state arrives a sample or two late. :class:`Measurement` turns the true
:class:`~pjm_sim.plant.state.SimState` of each sample into the measured one, from the ``pjm_sim``
parameters ``ee_position_noise_std``, ``joint_position_noise_std``, ``joint_velocity_noise_std``,
``noise_seed`` and ``measurement_delay_steps`` (doc/plant_realism.md):

* delay d: the measured state of sample k is the true state of sample max(k - d, 0) (the robot
  is at rest at its initial state before t = 0);
* noise: independent zero-mean Gaussian samples added to each axis of the end-effector position
  and to each joint position and velocity, drawn from one :func:`numpy.random.default_rng`
  stream seeded with ``noise_seed`` at every reset (the same seed, the same noise). The
  orientation is not perturbed.

With every knob off (:attr:`Measurement.active` False) the true state itself is returned and no
random number is drawn, so the plant is bit for bit the ideal one. The measured state's
:attr:`~pjm_sim.plant.state.SimState.jacobian` is the true Jacobian of the current true state.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from pjm_sim.plant.state import SimState, readonly
from pjm_sim.run_config import SimParams

__all__ = ['Measurement']

FloatArray = NDArray[np.float64]


class Measurement:
    """The sensor model of one simulator: noise and delay line.

    Args:
        params: The ``pjm_sim`` parameters (the measurement knobs are read from them).
    """

    def __init__(self, params: SimParams) -> None:
        self._pos_std = float(params.ee_position_noise_std)
        self._q_std = float(params.joint_position_noise_std)
        self._dq_std = float(params.joint_velocity_noise_std)
        self._seed = int(params.noise_seed)
        self._delay = int(params.measurement_delay_steps)
        self.active: bool = params.measures
        """Whether the measured state differs from the truth (some noise or a delay)."""
        self._rng = np.random.default_rng(self._seed)
        self._line: deque[SimState] = deque(maxlen=self._delay + 1)

    @property
    def delay_steps(self) -> int:
        """The delay d, in samples."""
        return self._delay

    def reset(self, truth: SimState) -> SimState:
        """Restart the noise stream and fill the delay line with the initial state ``truth``.

        Returns:
            The measured initial state.
        """
        self._rng = np.random.default_rng(self._seed)
        self._line.clear()
        self._line.extend([truth] * (self._delay + 1))
        return self._measure(truth)

    def observe(self, truth: SimState) -> SimState:
        """The measured state of the sample whose true state is ``truth`` (call once per sample)."""
        if not self.active:
            return truth
        self._line.append(truth)
        return self._measure(truth)

    def _measure(self, truth: SimState) -> SimState:
        if not self.active:
            return truth
        late = self._line[0]
        rng = self._rng
        n = late.q.size
        # Draws in a fixed order (position, q, dq); a zero std draws nothing.
        pos = late.ee_position + rng.normal(0.0, self._pos_std, 3) if self._pos_std else late.ee_position
        q = late.q + rng.normal(0.0, self._q_std, n) if self._q_std else late.q
        dq = late.dq + rng.normal(0.0, self._dq_std, n) if self._dq_std else late.dq
        def true_jacobian(_q: FloatArray) -> FloatArray:
            return truth.jacobian

        return SimState(time=truth.time, q=readonly(q), dq=readonly(dq), ee_position=readonly(pos),
                        ee_orientation=late.ee_orientation, _jacobian_of=true_jacobian)
