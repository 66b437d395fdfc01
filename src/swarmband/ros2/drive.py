"""Between the controller's field vector and a ROS 2 ``cmd_vel``: the body-frame velocity a
robot is sent, and, for the stand-in fleet, how a vehicle model moves under one.

``cmd_vel`` is a ``geometry_msgs/Twist`` in the body frame (REP 103: x forward, y left, z
up): for a unicycle and a car ``linear.x`` (m/s) and ``angular.z`` (rad/s), for a holonomic
robot ``linear.x`` and ``linear.y``. What is sent is what the scenario's vehicle model would
command (:mod:`swarmband.dynamics`): the holonomic velocity ``gain * u`` saturated; the
unicycle's ``(v_c, omega)``; for a car, the speed its acceleration reaches over the control
period and the yaw rate of its steering angle at that speed, ``v tan(delta) / wheelbase``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from swarmband.dynamics import ackermann, holonomic, unicycle
from swarmband.dynamics._common import ModelParams

Array = npt.NDArray[np.float64]
#: A planar body-frame velocity: (forward m/s, left m/s, turn rad/s).
BodyVelocity = tuple[float, float, float]


def to_body(vx: float, vy: float, yaw: float) -> tuple[float, float]:
    """A world-frame velocity in the body frame of a robot heading ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx + s * vy, -s * vx + c * vy


def to_world(forward: float, left: float, yaw: float) -> tuple[float, float]:
    """A body-frame velocity in the world frame (the inverse of :func:`to_body`)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * forward - s * left, s * forward + c * left


def command_velocity(
    model: str, params: ModelParams, state: Array, u: Array, dt: float
) -> BodyVelocity:
    """The body-frame velocity to send a robot of ``model`` in ``state`` ``[4]`` ``(x, y,
    theta, v)`` for the field vector ``u`` ``[2]`` (world frame), held ``dt`` seconds."""
    s, uu = np.reshape(state, (1, 4)), np.reshape(u, (1, 2))
    yaw, v = float(s[0, 2]), float(s[0, 3])
    if model == "holonomic":
        vx, vy = holonomic.command(s, uu, params)[0]  # type: ignore[arg-type]
        forward, left = to_body(float(vx), float(vy), yaw)
        return forward, left, 0.0
    if model == "unicycle":
        v_c, omega = unicycle.command(s, uu, params)[0]  # type: ignore[arg-type]
        return float(v_c), 0.0, float(omega)
    if model == "ackermann":
        p: ackermann.AckermannParams = params  # type: ignore[assignment]
        a, delta = ackermann.command(s, uu, p)[0]
        speed = min(max(v + float(a) * dt, -float(p.max_reverse)), float(p.max_speed))
        return speed, 0.0, speed * math.tan(float(delta)) / float(p.wheelbase)
    raise ValueError(f"model {model!r} is not allowed: holonomic, unicycle or ackermann")


def move(
    model: str, params: ModelParams, state: Array, velocity: BodyVelocity, dt: float
) -> Array:
    """``state`` ``[4]`` after ``dt`` seconds of a robot of ``model`` sent the body-frame
    ``velocity``, within its model's limits (what the stand-in fleet does with a
    ``cmd_vel``): one explicit Euler step of the model's own right-hand side."""
    forward, left, turn = velocity
    s = np.asarray(state, dtype=np.float64).reshape(1, 4).copy()
    yaw, v = float(s[0, 2]), float(s[0, 3])
    if model == "holonomic":
        cmd = np.array([to_world(forward, left, yaw)])
        d = holonomic.derivative(0.0, s, cmd, params)  # type: ignore[arg-type]
        out: Array = s + dt * d
        out[0, 3] = float(np.hypot(*d[0, :2]))
        return np.asarray(out[0], dtype=np.float64)
    if model == "unicycle":
        up: unicycle.UnicycleParams = params  # type: ignore[assignment]
        d = unicycle.derivative(0.0, s, np.array([[forward, turn]]), up)
        out = np.asarray(s + dt * d, dtype=np.float64)
        if math.isinf(float(up.max_accel)):  # the speed is the command's (the model's step)
            out[0, 3] = min(max(forward, 0.0), float(up.max_speed))
        return np.asarray(out[0], dtype=np.float64)
    if model == "ackermann":
        p: ackermann.AckermannParams = params  # type: ignore[assignment]
        a = (forward - v) / dt
        moving = max(abs(v), 1e-3)
        delta = math.atan(float(p.wheelbase) * turn / moving) * (1.0 if v >= 0 else -1.0)
        d = ackermann.derivative(0.0, s, np.array([[a, delta]]), p)
        moved: Array = np.asarray(s + dt * d, dtype=np.float64)
        return np.asarray(moved[0], dtype=np.float64)
    raise ValueError(f"model {model!r} is not allowed: holonomic, unicycle or ackermann")
