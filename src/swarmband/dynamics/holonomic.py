"""The holonomic point robot of the paper's simulations (Section V).

The robot moves with the field vector itself: velocity ``gain * u``, saturated at
``max_speed`` with its direction kept. It can move in any direction at once, so heading and
speed are not dynamic states but outputs: the heading is the direction of travel (kept when
the robot stops) and the speed is ``|velocity|``.

The command is the world-frame velocity ``(v_x, v_y)``, ``[n, 2]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from swarmband.dynamics._common import (
    STOP_SPEED,
    THETA,
    ModelParams,
    ParamValue,
    V,
    X,
    Y,
    check_dt,
    col,
)
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.vehicle import holonomic_move, saturated

__all__ = ["HolonomicParams", "command", "derivative", "step"]


@dataclass(frozen=True, eq=False)
class HolonomicParams(ModelParams):
    """Parameters of the holonomic robot; each a float or an ``[n]`` per-robot array.

    Attributes:
        gain: m/s per unit of the field vector; ``velocity = gain * u`` before saturation.
        max_speed: m/s, the saturation of ``|velocity|``.
    """

    KIND: ClassVar[str] = "holonomic"

    gain: ParamValue = 1.0
    max_speed: ParamValue = 2.0


def _saturate(velocity: FloatArray, max_speed: ParamValue) -> FloatArray:
    """``velocity`` ``[n, 2]`` scaled down, direction kept, to at most ``max_speed``."""
    out = np.empty_like(velocity)
    out[:, 0], out[:, 1] = saturated(velocity[:, 0], velocity[:, 1], col(max_speed))
    return out


def command(state: ArrayLike, u_desired: ArrayLike, params: HolonomicParams) -> FloatArray:
    """The velocity command for a desired velocity: ``gain * u``, saturated at ``max_speed``.

    Takes the arguments of every model's ``command`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame.

    Returns:
        ``[n, 2]`` world-frame velocities ``(v_x, v_y)`` with ``|v| <= max_speed``, parallel
        to ``u_desired``.
    """
    _, u = params.inputs(state, u_desired)
    return _saturate(col(params.gain)[..., None] * u, params.max_speed)


def derivative(
    t: float, state: ArrayLike, command: ArrayLike, params: HolonomicParams
) -> FloatArray:
    """The right-hand side ``d state / dt``: ``(v_x, v_y, 0, 0)``.

    The command is saturated at ``max_speed`` again (the plant never exceeds its limit,
    whatever it is sent). Heading and speed are algebraic outputs of the command, not
    integrated states, so their derivatives are 0; :func:`step` sets them.

    Arguments as every model's ``derivative`` (:mod:`swarmband.dynamics`), the command
    ``(v_x, v_y)`` velocities; returns ``[n, 4]``.
    """
    s, cmd = params.command_inputs(state, command, "v_x, v_y")
    out = np.zeros_like(s)
    out[:, :2] = _saturate(cmd, params.max_speed)
    return out


def step(
    state: ArrayLike, u_desired: ArrayLike, dt: float, params: HolonomicParams
) -> FloatArray:
    """Advance ``dt`` seconds with the command held: ``p += dt * velocity``.

    The velocity is constant over the step, so explicit Euler is exact. The new heading is
    the direction of the velocity, or the old heading where ``|velocity| < STOP_SPEED``; the
    new speed is ``|velocity|`` (:func:`swarmband.fields.vehicle.holonomic_move`).

    Takes the arguments of every model's ``step`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame,
    ``dt`` seconds > 0.

    Returns:
        ``[n, 4]`` new states (a new array; the input is not modified).
    """
    d = check_dt(dt)
    s, u = params.inputs(state, u_desired)
    new = np.empty_like(s)
    new[:, X], new[:, Y], new[:, THETA], new[:, V] = holonomic_move(
        s[:, X], s[:, Y], s[:, THETA], u[:, 0], u[:, 1], col(params.gain), col(params.max_speed),
        STOP_SPEED, d,
    )
    return new
