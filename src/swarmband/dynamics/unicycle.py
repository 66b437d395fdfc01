"""The unicycle (differential-drive) robot: forward speed and turn rate.

Kinematics::

    dx/dt = v cos(theta),  dy/dt = v sin(theta),  dtheta/dt = omega

with the command ``(v_c, omega)``, ``0 <= v_c <= max_speed``, ``|omega| <= max_turn_rate``.
With ``max_accel = inf`` (the default) the speed is the command itself, as in the classic
kinematic unicycle; with a finite ``max_accel`` the speed state ramps towards ``v_c`` at no more
than ``max_accel`` (the motor controller's rate limit).

A desired velocity becomes a command by heading control: ``err = wrap(theta_des - theta)``,
``omega = clip(k_heading * err, +-max_turn_rate)``, and ``v_c = v_des * max(cos(err), 0)`` so
that the robot slows while it turns and turns on the spot when the goal is behind it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from swarmband.dynamics._common import (
    POSITIVE_OR_INF,
    THETA,
    Interval,
    ModelParams,
    ParamValue,
    V,
    X,
    Y,
    check_dt,
    col,
    heading_error,
    heading_rates,
)
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.vehicle import VehicleLimits, heading_control, unicycle_move

__all__ = ["UnicycleParams", "command", "derivative", "step"]


@dataclass(frozen=True, eq=False)
class UnicycleParams(ModelParams):
    """Parameters of the unicycle; each a float or an ``[n]`` per-robot array.

    Attributes:
        gain: m/s per unit of the field vector; desired speed ``min(gain |u|, max_speed)``.
        max_speed: m/s.
        max_turn_rate: rad/s, the limit of ``|omega|``.
        k_heading: 1/s, proportional gain from heading error to turn rate.
        max_accel: m/s^2, the limit of ``|dv/dt|``; ``inf`` (default) for none.
    """

    KIND: ClassVar[str] = "unicycle"
    # (every other parameter: > 0, finite; ModelParams' default)
    LIMITS: ClassVar[dict[str, Interval]] = {
        "max_accel": POSITIVE_OR_INF,
    }

    gain: ParamValue = 1.0
    max_speed: ParamValue = 2.0
    max_turn_rate: ParamValue = 2.0
    k_heading: ParamValue = 2.0
    max_accel: ParamValue = float("inf")

    @property
    def limits(self) -> VehicleLimits:
        """The parameters as the vehicle terms read them (``[n]`` arrays or floats)."""
        return VehicleLimits(col(self.gain), col(self.max_speed), col(self.max_turn_rate),
                             col(self.k_heading), col(self.max_accel), self.STOP_SPEED)


def _clip_command(cmd: FloatArray, params: UnicycleParams) -> tuple[FloatArray, FloatArray]:
    """``(v_c [n], omega [n])`` clipped to the robot's limits."""
    v_c = np.clip(cmd[:, 0], 0.0, col(params.max_speed))
    w_max = col(params.max_turn_rate)
    omega = np.clip(cmd[:, 1], -w_max, w_max)
    return np.asarray(v_c, dtype=np.float64), np.asarray(omega, dtype=np.float64)


def command(state: ArrayLike, u_desired: ArrayLike, params: UnicycleParams) -> FloatArray:
    """The ``(v_c, omega)`` command for a desired velocity (see the module docstring and
    :func:`swarmband.fields.vehicle.heading_control`).

    Takes the arguments of every model's ``command`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame.

    Returns:
        ``[n, 2]`` columns ``(v_c, omega)``: speed in ``[0, max_speed]`` m/s and turn rate in
        ``[-max_turn_rate, max_turn_rate]`` rad/s.
    """
    s, u = params.inputs(state, u_desired)
    cmd = np.empty((s.shape[0], 2), dtype=np.float64)
    cmd[:, 0], cmd[:, 1] = heading_control(
        *heading_error(s, u, params.gain, params.max_speed), params.limits
    )
    return cmd


def derivative(
    t: float, state: ArrayLike, command: ArrayLike, params: UnicycleParams
) -> FloatArray:
    """The right-hand side ``d state / dt`` for a held command ``(v_c, omega)``.

    The command is clipped to the limits first. With a finite ``max_accel`` the speed is a
    state: ``dv/dt = max_accel * sign(v_c - v)`` and the robot moves at ``v``. With
    ``max_accel = inf`` the speed is algebraic (``v = v_c``): the robot moves at ``v_c`` and
    ``dv/dt`` is reported as 0 (:func:`step` sets ``v = v_c``).

    Arguments as every model's ``derivative`` (:mod:`swarmband.dynamics`), the command
    ``(v_c, omega)``; returns ``[n, 4]`` ``(dx, dy, dtheta, dv)``.
    """
    s, cmd = params.command_inputs(state, command, "v, omega")
    v_c, omega = _clip_command(cmd, params)
    accel = np.broadcast_to(col(params.max_accel), (s.shape[0],))
    instant = np.isinf(accel)
    speed = np.where(instant, v_c, s[:, V])
    # no inf * 0:
    return heading_rates(s, speed, omega, np.where(instant, 0.0, accel) * np.sign(v_c - s[:, V]))


def step(
    state: ArrayLike, u_desired: ArrayLike, dt: float, params: UnicycleParams
) -> FloatArray:
    """Advance ``dt`` seconds with the command of :func:`command` held over the step.

    Integration (:func:`swarmband.fields.vehicle.unicycle_move`): explicit midpoint (RK2) for
    the pose, ``p += dt * v_mid (cos, sin)(theta_mid)``
    with ``theta_mid = theta + omega dt / 2``, which follows the arc of a turning robot to
    second order (Euler cuts every corner by the full turn of a step); the speed ramp is
    piecewise linear in time and is integrated exactly (no overshoot of ``v_c``).

    Takes the arguments of every model's ``step`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame,
    ``dt`` seconds > 0.

    Returns:
        ``[n, 4]`` new states (a new array), heading wrapped into ``[-pi, pi)``.
    """
    d = check_dt(dt)
    s, u = params.inputs(state, u_desired)
    new = np.empty_like(s)
    new[:, X], new[:, Y], new[:, THETA], new[:, V] = unicycle_move(
        s[:, X], s[:, Y], s[:, THETA], s[:, V], u[:, 0], u[:, 1], params.limits, d
    )
    return new
