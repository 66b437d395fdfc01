"""The vehicle models' equations, each written once, as terms (``swarmband.fields.ops``).

``swarmband.dynamics`` evaluates them over ``[n]`` state columns, the kernels inline them for
one robot (``swarmband.kernels._lift.lift``): every argument is a number or an ``[n]`` array
(per-robot parameters broadcast), angles in radians, speeds in m/s, ``dt`` in seconds. They
live here, below both, because the kernels may not import ``swarmband.dynamics``.

- :func:`wrap`: an angle into ``[-pi, pi)``;
- :func:`saturated`: a velocity limited to a top speed, its direction kept;
- :func:`desired_speed_heading`: the speed and heading a field vector asks for;
- :func:`ramp`: a speed moved towards its target at a bounded acceleration;
- :func:`holonomic_move`: one step of the holonomic robot (the paper's Section V);
- :func:`heading_control` and :func:`unicycle_move`: the unicycle's command and step;
- :func:`car_command` and :func:`car_move`: the Ackermann UGV's (the paper's Section VI).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from swarmband.fields.ops import (
    absolute,
    arctan,
    arctan2,
    clip,
    const,
    magnitude,
    maximum,
    minimum,
    remainder,
    select,
    sincos,
    tan,
)

#: The float64 tiny: a floor for a norm that is divided by (0 where the kernels run float32,
#: whose ``min`` then takes the 1 of :func:`saturated`).
TINY = 2.2250738585072014e-308


class VehicleLimits(NamedTuple):
    """A vehicle's parameters as the terms read them (floats or ``[n]`` arrays each).

    The kernels pass their own record with the same fields (``kernels._core.VehicleTerms``).
    """

    gain: Any
    """m/s per unit of the field vector."""
    max_speed: Any
    """m/s."""
    max_turn: Any
    """rad/s, the limit of ``|omega|``."""
    k_heading: Any
    """1/s, heading error to turn rate."""
    max_accel: Any
    """m/s^2, the limit of ``|dv/dt|`` (``inf``: none)."""
    stop_speed: Any
    """m/s: below this desired speed the heading is kept."""


def wrap(a: Any) -> Any:
    """``a`` wrapped into ``[-pi, pi)``; angles already there are returned unchanged (bit for
    bit). Shape of ``a``.

    ``(a + pi) mod 2 pi - pi``, corrected where rounding lands on ``pi`` (or, in the kernels'
    floor form of the remainder, below ``-pi``).
    """
    pi = const(math.pi, a)
    two_pi = const(2.0 * math.pi, a)
    w = remainder(a + pi, two_pi) - pi
    w = select(w >= pi, w - two_pi, w)
    w = select(w < -pi, w + two_pi, w)
    return select((a >= -pi) & (a < pi), a, w)


def saturated(vx: Any, vy: Any, max_speed: Any) -> tuple[Any, Any]:
    """The velocity ``(vx, vy)`` scaled down, direction kept, to at most ``max_speed``.

    ``scale = min(1, max_speed / |v|)`` (the same as "``max_speed / |v|`` where ``|v|`` exceeds
    it, else 1" for every ``|v|``, and branch-free). Shapes of ``vx``.
    """
    norm = magnitude(vx, vy)
    scale = minimum(const(1.0, norm), max_speed / maximum(norm, const(TINY, norm)))
    return vx * scale, vy * scale


def desired_speed_heading(ux: Any, uy: Any, th: Any, gain: Any, max_speed: Any,
                          stop_speed: Any) -> tuple[Any, Any]:
    """``(speed, heading)`` a field vector ``(ux, uy)`` asks of a robot heading ``th``.

    ``speed = min(gain |u|, max_speed)``, ``heading = atan2(u_y, u_x)`` wrapped; where the
    speed is below ``stop_speed`` the direction of u carries no information and ``th`` is
    kept. Shapes of ``ux``.
    """
    speed = minimum(gain * magnitude(ux, uy), max_speed)
    return speed, wrap(select(speed >= stop_speed, arctan2(uy, ux), th))


def ramp(v: Any, target: Any, dv_max: Any) -> Any:
    """The speed moved from ``v`` towards ``target`` by at most ``dv_max`` (``inf``: the
    target): ``v + clip(target - v, -dv_max, dv_max)``."""
    return v + clip(target - v, -dv_max, dv_max)


def holonomic_move(px: Any, py: Any, th: Any, ux: Any, uy: Any, gain: Any, max_speed: Any,
                   stop_speed: Any, dt: Any) -> tuple[Any, Any, Any, Any]:
    """One step of the holonomic robot: ``(x, y, theta, v)`` after ``dt``.

    The command is ``gain u`` saturated at ``max_speed`` (:func:`saturated`), which the
    plant saturates once more (it never exceeds its limit, whatever it is sent); the
    position moves ``dt`` times it (exact: the velocity is constant over the step), the
    heading is its direction (kept below ``stop_speed``) and the speed its length.
    """
    vx, vy = saturated(gain * ux, gain * uy, max_speed)
    mx, my = saturated(vx, vy, max_speed)
    speed = magnitude(vx, vy)
    heading = select(speed >= stop_speed, arctan2(vy, vx), th)
    return px + dt * mx, py + dt * my, wrap(heading), speed


def heading_control(v_des: Any, err: Any, vp: Any) -> tuple[Any, Any]:
    """The unicycle's command ``(v_c, omega)`` for a desired speed and heading error.

    ``v_c = clip(v_des max(cos err, 0), 0, max_speed)`` (it slows while it turns and turns on
    the spot when the goal is behind it), ``omega = clip(k_heading err, +-max_turn)``; ``vp``
    a :class:`VehicleLimits`. Shapes of ``v_des``.
    """
    zero = const(0.0, err)
    v_c = clip(v_des * maximum(sincos(err)[1], zero), zero, vp.max_speed)
    omega = clip(vp.k_heading * err, -vp.max_turn, vp.max_turn)
    return v_c, omega


def unicycle_move(px: Any, py: Any, th: Any, v: Any, ux: Any, uy: Any, vp: Any,
                  dt: Any) -> tuple[Any, Any, Any, Any]:
    """One step of the unicycle with the command of :func:`heading_control` held:
    ``(x, y, theta, v)`` after ``dt``.

    Explicit midpoint (RK2) for the pose, ``p += dt v_mid (cos, sin)(theta + omega dt / 2)``
    (a turning robot follows its arc to second order), the speed ramp integrated exactly
    (:func:`ramp`, no overshoot of ``v_c``); ``vp`` a :class:`VehicleLimits`.
    """
    v_des, th_des = desired_speed_heading(ux, uy, th, vp.gain, vp.max_speed, vp.stop_speed)
    v_c, omega = heading_control(v_des, wrap(th_des - th), vp)
    half = const(0.5, px)
    v_mid = ramp(v, v_c, vp.max_accel * (half * dt))
    th_mid = th + half * dt * omega
    s_mid, c_mid = sincos(th_mid)
    step = dt * v_mid
    return (px + step * c_mid, py + step * s_mid, wrap(th + dt * omega),
            ramp(v, v_c, vp.max_accel * dt))


#: rad: a creeping command within this angle of straight behind a car that has a reverse gear
#: is driven backwards.
REVERSE_CONE = math.pi / 6


class CarLimits(NamedTuple):
    """An Ackermann UGV's parameters as :func:`car_command` and :func:`car_move` read them
    (floats or ``[n]`` arrays each; ``swarmband.dynamics.AckermannParams`` explains them)."""

    gain: Any
    max_speed: Any
    stop_speed: Any
    wheelbase: Any
    max_steer: Any
    max_accel: Any
    k_heading: Any
    k_speed: Any
    v_min: Any
    max_reverse: Any


def car_command(th: Any, v: Any, ux: Any, uy: Any, cp: Any) -> tuple[Any, Any]:
    """The car's command ``(a, delta)`` for the field vector ``(ux, uy)`` (the steering law of
    ``swarmband.dynamics.ackermann``): acceleration clipped to ``+-max_accel``, steering angle
    to ``+-max_steer``; ``cp`` a :class:`CarLimits`. Shapes of ``th``."""
    zero = const(0.0, v)
    pi = const(math.pi, v)
    v_des, th_des = desired_speed_heading(ux, uy, th, cp.gain, cp.max_speed, cp.stop_speed)
    err = wrap(th_des - th)
    v_target = maximum(v_des * maximum(sincos(err)[1], zero), minimum(cp.v_min, v_des))
    back = (
        (cp.max_reverse > zero) & (absolute(err) > const(math.pi - REVERSE_CONE, v))
        & (v_des <= cp.v_min)
    )  # fmt: skip
    backwards = back | (v < zero)  # the way the car moves (or is about to): the yaw's sign
    v_target = select(back, -minimum(v_des, cp.max_reverse), v_target)
    err = select(back, wrap(err - pi), err)
    a = cp.k_speed * (v_target - v)
    delta = arctan(cp.wheelbase * cp.k_heading * err / maximum(absolute(v), cp.v_min))
    delta = select(backwards, -delta, delta)
    return clip(a, -cp.max_accel, cp.max_accel), clip(delta, -cp.max_steer, cp.max_steer)


def car_move(px: Any, py: Any, th: Any, v: Any, ux: Any, uy: Any, cp: Any,
             dt: Any) -> tuple[Any, Any, Any, Any]:
    """One step of the car with the command of :func:`car_command` held: ``(x, y, theta, v)``
    after ``dt`` (explicit midpoint, ``swarmband.dynamics.ackermann.step``)."""
    a, delta = car_command(th, v, ux, uy, cp)
    v_rev = -cp.max_reverse
    vv = clip(v, v_rev, cp.max_speed)
    curvature = tan(delta) / cp.wheelbase
    half = const(0.5, px)
    ds = dt * clip(vv + half * dt * a, v_rev, cp.max_speed)
    dtheta = ds * curvature
    s_mid, c_mid = sincos(th + half * dtheta)
    return (px + ds * c_mid, py + ds * s_mid, wrap(th + dtheta),
            clip(vv + dt * a, v_rev, cp.max_speed))
