"""PyBullet plant: a velocity-commanded robot with a Gymnasium-like ``reset``/``step`` API, ROS-free.

The ``pjm_sim`` node wraps it; it takes the node's parameter set
(:class:`pjm_sim.run_config.SimParams`) and the physics constants (:class:`PhysicsParams`). The
model, its frames and every physics setting (and why) are in ``doc/simulator.md``. One module
per job:

* :mod:`~pjm_sim.plant.model`: the physics constants, the world with the URDF loaded, the
  end-effector frame;
* :mod:`~pjm_sim.plant.joints`: the movable joints and the rules the parameters obey on them
  (known joint names, the default and initial configurations inside the limits);
* :mod:`~pjm_sim.plant.state`: the read-out of a :class:`SimState` (joints, end-effector pose,
  true Jacobian);
* :mod:`~pjm_sim.plant.measurement`: what the sensors report (noise, delay line; doc/plant_realism.md);
* :mod:`~pjm_sim.plant.simulator`: the :class:`Simulator` (reset, step, limits, the acceleration ramp);
* :mod:`~pjm_sim.plant.errors`: the exceptions.
"""

from __future__ import annotations

from pjm_sim.plant.errors import (
    InvalidCommandError,
    InvalidConfigError,
    ModelError,
    SimulatorClosedError,
    SimulatorError,
)
from pjm_sim.plant.joints import YOUBOT_Q0
from pjm_sim.plant.model import DEFAULT_EE_LINK, DEFAULT_URDF, PhysicsParams, pb, resolve_urdf
from pjm_sim.plant.simulator import Simulator
from pjm_sim.plant.state import SimState

__all__ = [
    'DEFAULT_EE_LINK',
    'DEFAULT_URDF',
    'YOUBOT_Q0',
    'InvalidCommandError',
    'InvalidConfigError',
    'ModelError',
    'PhysicsParams',
    'SimState',
    'Simulator',
    'SimulatorClosedError',
    'SimulatorError',
    'pb',
    'resolve_urdf',
]
