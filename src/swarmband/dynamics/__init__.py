"""Layer 1: vehicle models that turn the controller's field vector into motion.

Every model shares one state layout, ``[n, 4]`` columns ``(x, y, theta, v)`` (metres, radians
counter-clockwise from the world x-axis, m/s), and the ``f(t, x, u, params)`` style: a frozen
params dataclass whose fields are floats or ``[n]`` per-robot arrays, and in each model's
module

- ``command(state, u_desired, params) -> [n, k]``: the desired velocity (the field vector,
  world frame) as the model's own command;
- ``derivative(t, state, command, params) -> [n, 4]``: the ODE right-hand side;
- ``step(state, u_desired, dt, params) -> [n, 4]``: one step with the command held.

The models, one module each (vectorised over robots):

- :mod:`~swarmband.dynamics.holonomic`: the paper's simulated robots, velocity ``gain * u``
  saturated at ``max_speed``; command ``(v_x, v_y)``.
- :mod:`~swarmband.dynamics.unicycle`: command ``(v, omega)``, heading control with a turn-rate
  limit, optional acceleration limit.
- :mod:`~swarmband.dynamics.ackermann`: the kinematic bicycle of the paper's Ackermann-steered
  UGVs; command ``(a, delta)``, steering lock, acceleration limit, forward only.

:class:`Fleet` mixes them, one model and parameter set per robot. The holonomic and unicycle
equations are written once, in :mod:`swarmband.fields.vehicle`: these modules evaluate them
over arrays, the compiled kernels inline the same functions.

>>> import numpy as np
>>> from swarmband import dynamics as dyn
>>> fleet = dyn.Fleet.from_models(["holonomic", "ackermann"], max_speed=2.0)
>>> x = dyn.make_state([[0.0, 0.0], [5.0, 0.0]])
>>> x = fleet.step(x, np.array([[1.0, 0.0], [0.0, 1.0]]), 0.1)
>>> x.shape
(2, 4)
"""

from swarmband.dynamics import ackermann, holonomic, unicycle
from swarmband.dynamics._common import (
    STATE_COLUMNS,
    STOP_SPEED,
    ModelParams,
    desired_speed_heading,
    make_state,
    wrap_angle,
)
from swarmband.dynamics.ackermann import AckermannParams
from swarmband.dynamics.fleet import MODEL_NAMES, Fleet, ModelName, params_class
from swarmband.dynamics.holonomic import HolonomicParams
from swarmband.dynamics.unicycle import UnicycleParams

__all__ = [
    "MODEL_NAMES",
    "STATE_COLUMNS",
    "STOP_SPEED",
    "AckermannParams",
    "Fleet",
    "HolonomicParams",
    "ModelName",
    "ModelParams",
    "UnicycleParams",
    "ackermann",
    "desired_speed_heading",
    "holonomic",
    "make_state",
    "params_class",
    "unicycle",
    "wrap_angle",
]
