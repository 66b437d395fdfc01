"""The Ackermann-steered UGV as a kinematic bicycle (the paper's Section VI Traxxas E-Maxx).

Kinematics, rear-axle reference point::

    dx/dt = v cos(theta),  dy/dt = v sin(theta),  dtheta/dt = v tan(delta) / wheelbase,
    dv/dt = a

with the command ``(a, delta)``: ``|a| <= max_accel``, ``|delta| <= max_steer`` and the speed
kept in ``[-max_reverse, max_speed]``. The paper's UGVs get two servo commands, speed and
heading; here the speed servo is the acceleration loop and the heading servo the steering
angle. The paper's vehicles drive forward in formation (``max_reverse = 0``, the default): a
goal behind the vehicle is reached by a forward U-turn, whose radius is never below
:attr:`AckermannParams.min_turn_radius` ``= wheelbase / tan(max_steer)``. With a reverse gear
(``max_reverse > 0``) a car asked to creep (at most ``v_min``) in a direction within
:data:`REVERSE_CONE` of straight behind it backs up instead, as a driver does who has come
nose to nose with another car.

A desired velocity becomes a command as follows, with ``err = wrap(theta_des - theta)``:

- steering, pure-pursuit-like: the yaw rate ``k_heading * err`` is asked of the bicycle,
  ``delta = clip(atan(wheelbase * k_heading * err / max(v, v_min)), +-max_steer)``;
- target speed, reduced for large heading errors: ``v_t = max(v_des * max(cos(err), 0),
  min(v_min, v_des))`` (a car cannot turn on the spot, so it keeps crawling at ``v_min``
  while it turns round, unless it is asked to stop);
- acceleration from the speed error: ``a = clip(k_speed * (v_t - v), +-max_accel)``;
- backing up (``max_reverse > 0``, ``|err| > pi - REVERSE_CONE``, ``v_des <= v_min``):
  ``v_t = -min(v_des, max_reverse)``, and the steering aims the tail, ``err_b = wrap(theta_des -
  theta - pi)``, with the sign of the yaw rate reversed (``dtheta/dt = v tan(delta) / L``, v < 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from swarmband.dynamics._common import (
    NON_NEGATIVE,
    THETA,
    Interval,
    ModelParams,
    ParamValue,
    V,
    check_dt,
    col,
    heading_rates,
)
from swarmband.fields import vehicle
from swarmband.fields._types import ArrayLike, FloatArray

__all__ = ["REVERSE_CONE", "AckermannParams", "command", "derivative", "step"]

#: rad: a creeping command within this angle of straight behind a car that has a reverse gear
#: is driven backwards (:data:`swarmband.fields.vehicle.REVERSE_CONE`).
REVERSE_CONE = vehicle.REVERSE_CONE


@dataclass(frozen=True, eq=False)
class AckermannParams(ModelParams):
    """Parameters of the kinematic bicycle; each a float or an ``[n]`` per-robot array.

    Defaults fit the paper's Traxxas E-Maxx UGVs: wheelbase 0.33 m, steering lock 0.5 rad
    (minimum turning radius about 0.6 m), field speed 2 m/s, acceleration 2 m/s^2.

    Attributes:
        wheelbase: m, axle to axle.
        max_steer: rad, the steering lock, in (0, pi/2).
        max_speed: m/s.
        max_accel: m/s^2, the limit of ``|a|`` (braking included).
        gain: m/s per unit of the field vector; desired speed ``min(gain |u|, max_speed)``.
        k_heading: 1/s, heading error to desired yaw rate.
        k_speed: 1/s, speed error to acceleration; the default 4 = 4 * gain critically damps a
            straight approach to a point (``d'' + k d' + k gain d = 0``).
        v_min: m/s, the speed used in the steering law at low speed and the crawl speed while
            turning round.
        max_reverse: m/s, the fastest the car backs up (0: no reverse gear, the paper's
            vehicles).
    """

    KIND: ClassVar[str] = "ackermann"
    # (every other parameter: > 0, finite; ModelParams' default)
    LIMITS: ClassVar[dict[str, Interval]] = {
        "max_steer": Interval(0.0, float(np.pi / 2)),
        "max_reverse": NON_NEGATIVE,
    }

    wheelbase: ParamValue = 0.33
    max_steer: ParamValue = 0.5
    max_speed: ParamValue = 2.0
    max_accel: ParamValue = 2.0
    gain: ParamValue = 1.0
    k_heading: ParamValue = 2.0
    k_speed: ParamValue = 4.0
    v_min: ParamValue = 0.5
    max_reverse: ParamValue = 0.0

    @property
    def min_turn_radius(self) -> ParamValue:
        """m, ``wheelbase / tan(max_steer)``: the tightest circle the vehicle can drive."""
        r = col(self.wheelbase) / np.tan(col(self.max_steer))
        return float(r) if r.ndim == 0 else np.asarray(r, dtype=np.float64)


def _clip_command(cmd: FloatArray, params: AckermannParams) -> tuple[FloatArray, FloatArray]:
    """``(a [n], delta [n])`` clipped to ``+-max_accel`` and ``+-max_steer``."""
    a_max = col(params.max_accel)
    d_max = col(params.max_steer)
    a = np.clip(cmd[:, 0], -a_max, a_max)
    delta = np.clip(cmd[:, 1], -d_max, d_max)
    return np.asarray(a, dtype=np.float64), np.asarray(delta, dtype=np.float64)


def command(state: ArrayLike, u_desired: ArrayLike, params: AckermannParams) -> FloatArray:
    """The ``(a, delta)`` command for a desired velocity (see the module docstring).

    Takes the arguments of every model's ``command`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame.

    Returns:
        ``[n, 2]`` columns ``(a, delta)``: acceleration in ``[-max_accel, max_accel]`` m/s^2
        and steering angle in ``[-max_steer, max_steer]`` rad (positive turns left).
    """
    s, u = params.inputs(state, u_desired)
    a, delta = vehicle.car_command(s[:, THETA], s[:, V], u[:, 0], u[:, 1], _limits(params))
    cmd = np.empty((s.shape[0], 2), dtype=np.float64)
    cmd[:, 0] = a
    cmd[:, 1] = delta
    return cmd


def _limits(params: AckermannParams) -> vehicle.CarLimits:
    """The parameters as the terms of ``swarmband.fields.vehicle`` read them."""
    return vehicle.CarLimits(
        gain=col(params.gain), max_speed=col(params.max_speed), stop_speed=params.STOP_SPEED,
        wheelbase=col(params.wheelbase), max_steer=col(params.max_steer),
        max_accel=col(params.max_accel), k_heading=col(params.k_heading),
        k_speed=col(params.k_speed), v_min=col(params.v_min),
        max_reverse=col(params.max_reverse),
    )  # fmt: skip


def derivative(
    t: float, state: ArrayLike, command: ArrayLike, params: AckermannParams
) -> FloatArray:
    """The right-hand side ``d state / dt`` for a held command ``(a, delta)``.

    The command is clipped to the limits, the speed read as ``clip(v, -max_reverse,
    max_speed)``, and the acceleration is 0 where it would push the speed out of that range.

    Arguments as every model's ``derivative`` (:mod:`swarmband.dynamics`), the command
    ``(a, delta)``; returns ``[n, 4]`` ``(dx, dy, dtheta, dv)``.
    """
    s, cmd = params.command_inputs(state, command, "a, delta")
    a, delta = _clip_command(cmd, params)
    v_max, v_rev = col(params.max_speed), -col(params.max_reverse)
    v = np.clip(s[:, V], v_rev, v_max)
    a = np.where(((v >= v_max) & (a > 0.0)) | ((v <= v_rev) & (a < 0.0)), 0.0, a)
    return heading_rates(s, v, v * np.tan(delta) / col(params.wheelbase), a)


def step(
    state: ArrayLike, u_desired: ArrayLike, dt: float, params: AckermannParams
) -> FloatArray:
    """Advance ``dt`` seconds with the command of :func:`command` held over the step.

    Integration: explicit midpoint (RK2). The speed of a held acceleration is linear in time
    and is integrated exactly (clipped to ``[-max_reverse, max_speed]``); the path length of
    the step is ``ds = dt * v_mid`` with ``v_mid`` the speed at mid-step; the heading turns by
    ``ds * tan(delta) / L`` and the position moves ``ds`` along the heading at mid-path::

        v_mid = clip(v + a dt/2),  ds = dt v_mid,  dtheta = ds tan(delta) / L,
        p += ds (cos, sin)(theta + dtheta/2),  theta += dtheta,  v = clip(v + a dt)

    This is second order (RK2 takes the mid-step heading from ``v`` instead of ``v_mid``, a
    difference of order dt^2 in the angle), so a turning vehicle follows its arc instead of
    cutting corners; and because every step turns by its own path length times the
    curvature and lays its chord along the mean of its start and end headings, no three
    consecutive positions lie on a circle smaller than ``min_turn_radius``: the discrete path
    honours the steering lock exactly.

    Takes the arguments of every model's ``step`` (:mod:`swarmband.dynamics`): ``state``
    ``[n, 4]`` (x, y, theta, v), ``u_desired`` ``[n, 2]`` field vectors in the world frame,
    ``dt`` seconds > 0.

    Returns:
        ``[n, 4]`` new states (a new array), heading wrapped into ``[-pi, pi)``, speed in
        ``[-max_reverse, max_speed]`` (negative: backing up).
    """
    d = check_dt(dt)
    s, u = params.inputs(state, u_desired)
    x, y, th, v = vehicle.car_move(s[:, 0], s[:, 1], s[:, THETA], s[:, V], u[:, 0], u[:, 1],
                                   _limits(params), d)  # fmt: skip
    return np.stack([x, y, th, v], axis=1)
