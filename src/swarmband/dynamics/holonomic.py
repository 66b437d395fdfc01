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
    check_command,
    check_dt,
    check_inputs,
    check_state,
    col,
    wrap_angle,
)
from swarmband.fields._types import ArrayLike, FloatArray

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
    norm = np.hypot(velocity[:, 0], velocity[:, 1])
    limit = col(max_speed)
    scale = np.where(norm > limit, limit / np.maximum(norm, np.finfo(np.float64).tiny), 1.0)
    return np.asarray(velocity * scale[:, None], dtype=np.float64)


def command(state: ArrayLike, u_desired: ArrayLike, params: HolonomicParams) -> FloatArray:
    """The velocity command for a desired velocity: ``gain * u``, saturated at ``max_speed``.

    Args:
        state: ``[n, 4]`` states ``(x, y, theta, v)`` (only the shape is used).
        u_desired: ``[n, 2]`` field vectors, world frame.
        params: the robots' parameters.

    Returns:
        ``[n, 2]`` world-frame velocities ``(v_x, v_y)`` with ``|v| <= max_speed``, parallel
        to ``u_desired``.
    """
    s, u = check_inputs(state, u_desired)
    params.check_n(s.shape[0])
    return _saturate(col(params.gain)[..., None] * u, params.max_speed)


def derivative(
    t: float, state: ArrayLike, command: ArrayLike, params: HolonomicParams
) -> FloatArray:
    """The right-hand side ``d state / dt``: ``(v_x, v_y, 0, 0)``.

    The command is saturated at ``max_speed`` again (the plant never exceeds its limit,
    whatever it is sent). Heading and speed are algebraic outputs of the command, not
    integrated states, so their derivatives are 0; :func:`step` sets them.

    Args:
        t: time in seconds (unused: the model is time-invariant).
        state: ``[n, 4]``.
        command: ``[n, 2]`` velocities.
        params: the robots' parameters.

    Returns:
        ``[n, 4]``.
    """
    s = np.asarray(state, dtype=np.float64)
    check_state(s)
    n = s.shape[0]
    params.check_n(n)
    vel = _saturate(check_command(command, n, 2, "v_x, v_y"), params.max_speed)
    out = np.zeros_like(s)
    out[:, :2] = vel
    return out


def step(
    state: ArrayLike, u_desired: ArrayLike, dt: float, params: HolonomicParams
) -> FloatArray:
    """Advance ``dt`` seconds with the command held: ``p += dt * velocity``.

    The velocity is constant over the step, so explicit Euler is exact. The new heading is
    the direction of the velocity, or the old heading where ``|velocity| < STOP_SPEED``; the
    new speed is ``|velocity|``.

    Args:
        state: ``[n, 4]`` states ``(x, y, theta, v)``.
        u_desired: ``[n, 2]`` field vectors, world frame.
        dt: seconds, > 0.
        params: the robots' parameters.

    Returns:
        ``[n, 4]`` new states (a new array; the input is not modified).
    """
    d = check_dt(dt)
    s, u = check_inputs(state, u_desired)
    vel = command(s, u, params)
    new = s + d * derivative(0.0, s, vel, params)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    new[:, THETA] = np.where(speed >= STOP_SPEED, np.arctan2(vel[:, 1], vel[:, 0]), s[:, THETA])
    new[:, THETA] = wrap_angle(new[:, THETA])
    new[:, V] = speed
    return new
