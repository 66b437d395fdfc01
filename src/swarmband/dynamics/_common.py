"""What every vehicle model shares: the state layout, the desired-velocity mapping, parameters.

The state of ``n`` robots is one ``[n, 4]`` array of columns ``(x, y, theta, v)``: world
position in metres, heading in radians (counter-clockwise from the world x-axis) and forward
speed in m/s. Every model reads and writes this layout, so that a fleet of mixed vehicles is
one array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import vehicle
from swarmband.fields._types import ArrayLike, FloatArray

X, Y, THETA, V = 0, 1, 2, 3
"""Column indices of the state array."""

STATE_COLUMNS: tuple[str, ...] = ("x", "y", "theta", "v")
"""Names of the state columns, in order."""

STATE_DIM = 4

STOP_SPEED = 1e-6
"""m/s. Below this desired speed the direction of u is meaningless: the heading is kept."""

ParamValue = float | FloatArray
"""A parameter: one float for every robot, or one value per robot, ``[n]``."""


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Angles wrapped into ``[-pi, pi)`` (:func:`swarmband.fields.vehicle.wrap`), same shape as
    the input; angles already there are returned unchanged (bit for bit)."""
    return np.asarray(vehicle.wrap(np.asarray(angle, dtype=np.float64)), dtype=np.float64)


def make_state(
    positions: ArrayLike, heading: ArrayLike = 0.0, speed: ArrayLike = 0.0
) -> FloatArray:
    """A state array from positions, headings and speeds.

    Args:
        positions: ``[n, 2]`` world positions in metres.
        heading: radians, a scalar or ``[n]``.
        speed: m/s, a scalar or ``[n]``; must be >= 0.

    Returns:
        ``[n, 4]`` state ``(x, y, theta, v)`` with theta wrapped into ``[-pi, pi)``.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInput(f"positions must have shape [n, 2], got {p.shape}")
    n = p.shape[0]
    state = np.empty((n, STATE_DIM), dtype=np.float64)
    state[:, X:Y + 1] = p
    state[:, THETA] = wrap_angle(np.broadcast_to(np.asarray(heading, dtype=np.float64), (n,)))
    v = np.broadcast_to(np.asarray(speed, dtype=np.float64), (n,))
    if np.any(v < 0.0) or not np.all(np.isfinite(v)):
        raise InvalidInput(f"speed = {speed!r} is not allowed: must be finite and >= 0")
    state[:, V] = v
    return state


def check_inputs(state: ArrayLike, u_desired: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``state`` as ``[n, 4]`` and ``u_desired`` as ``[n, 2]`` float arrays, shapes checked."""
    s = np.asarray(state, dtype=np.float64)
    u = np.asarray(u_desired, dtype=np.float64)
    check_state(s)
    if u.shape != (s.shape[0], 2):
        raise InvalidInput(
            f"u_desired must have shape [n, 2] = {(s.shape[0], 2)} to match the state, "
            f"got {u.shape}"
        )
    return s, u


def check_state(state: FloatArray) -> None:
    """Raise ValueError unless ``state`` has shape ``[n, 4]``."""
    if state.ndim != 2 or state.shape[1] != STATE_DIM:
        raise InvalidInput(f"state must have shape [n, 4] = (x, y, theta, v), got {state.shape}")


def check_command(command: ArrayLike, n: int, k: int, what: str) -> FloatArray:
    """``command`` as an ``[n, k]`` float array; ``what`` names its columns in the message."""
    c = np.asarray(command, dtype=np.float64)
    if c.shape != (n, k):
        raise InvalidInput(f"command must have shape [n, {k}] = {(n, k)} ({what}), got {c.shape}")
    return c


def heading_error(
    state: FloatArray, u_desired: FloatArray, gain: ParamValue, max_speed: ParamValue
) -> tuple[FloatArray, FloatArray]:
    """``(v_des [n], err [n])``: the desired speed of :func:`desired_speed_heading` and the
    heading error ``wrap(theta_des - theta)`` of a robot steered by its heading."""
    v_des, theta_des = desired_speed_heading(state, u_desired, gain, max_speed)
    return v_des, wrap_angle(theta_des - state[:, THETA])


def heading_rates(state: FloatArray, speed: FloatArray, turn: FloatArray,
                  accel: ArrayLike) -> FloatArray:
    """``[n, 4]`` ``d state / dt`` of a robot moving along its heading: ``(speed cos theta,
    speed sin theta, turn, accel)``."""
    out = np.empty_like(state)
    out[:, X] = speed * np.cos(state[:, THETA])
    out[:, Y] = speed * np.sin(state[:, THETA])
    out[:, THETA] = turn
    out[:, V] = accel
    return out


def check_dt(dt: float) -> float:
    """``dt`` as a float; ValueError unless finite and > 0."""
    d = float(dt)
    if not (math.isfinite(d) and d > 0.0):
        raise InvalidInput(f"dt = {dt!r} is not allowed: must be finite and > 0 (seconds)")
    return d


def desired_speed_heading(
    state: ArrayLike, u_desired: ArrayLike, gain: ArrayLike, max_speed: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The speed and heading a robot is asked for by its field vector.

    ``speed = min(gain * |u|, max_speed)``, ``heading = atan2(u_y, u_x)``; where the speed is
    below :data:`STOP_SPEED` the direction of u carries no information and the robot's own
    heading is returned instead (so a stopped robot does not spin to a noise direction).

    Args:
        state: ``[n, 4]`` states ``(x, y, theta, v)``.
        u_desired: ``[n, 2]`` desired velocity vectors in the world frame (the controller's
            field vector).
        gain: scalar or ``[n]``, m/s per unit of |u|.
        max_speed: scalar or ``[n]``, m/s.

    Returns:
        ``(speed [n], heading [n])``, speed in ``[0, max_speed]``, heading in ``[-pi, pi)``.
    """
    s, u = check_inputs(state, u_desired)
    speed, heading = vehicle.desired_speed_heading(
        u[:, 0], u[:, 1], s[:, THETA], np.asarray(gain, dtype=np.float64),
        np.asarray(max_speed, dtype=np.float64), STOP_SPEED,
    )
    return np.asarray(speed, dtype=np.float64), np.asarray(heading, dtype=np.float64)


@dataclass(frozen=True)
class Interval:
    """The allowed values of one parameter: ``low < value <= high`` (or ``< high``)."""

    low: float = 0.0
    high: float = math.inf
    high_closed: bool = False
    """Whether ``high`` itself is allowed (``math.inf`` with this set means "no limit")."""
    low_closed: bool = False
    """Whether ``low`` itself is allowed."""

    def contains(self, value: npt.NDArray[np.float64]) -> bool:
        finite_ok = np.isfinite(value) | (self.high_closed & (value == self.high))
        upper_ok = value <= self.high if self.high_closed else value < self.high
        lower_ok = value >= self.low if self.low_closed else value > self.low
        return bool(np.all(finite_ok & lower_ok & upper_ok))

    def describe(self) -> str:
        def fmt(x: float) -> str:
            return "inf" if math.isinf(x) else f"{x:g}"

        left = "[" if self.low_closed else "("
        right = "]" if self.high_closed else ")"
        finite = "" if self.high_closed and math.isinf(self.high) else "finite and "
        return f"{finite}in {left}{fmt(self.low)}, {fmt(self.high)}{right}"


POSITIVE = Interval()
POSITIVE_OR_INF = Interval(high_closed=True)
NON_NEGATIVE = Interval(low_closed=True)


@dataclass(frozen=True, eq=False)
class ModelParams:
    """Base of the models' frozen parameter dataclasses.

    Each field is one float shared by all robots or a 1-D array with one value per robot;
    ``__post_init__`` validates every field against the class's ``LIMITS`` and stores scalars
    as ``float`` and arrays as read-only ``float64`` copies. Two params compare equal when
    every field holds the same values.
    """

    LIMITS: ClassVar[dict[str, Interval]] = {}
    #: The model's name in a fleet (``"holonomic"``, ``"unicycle"``, ``"ackermann"``).
    KIND: ClassVar[str] = ""
    #: m/s: below this desired speed the heading is kept (:data:`STOP_SPEED`).
    STOP_SPEED: ClassVar[float] = STOP_SPEED

    def __post_init__(self) -> None:
        cls = type(self).__name__
        for f in fields(self):
            raw = getattr(self, f.name)
            value = np.array(raw, dtype=np.float64)
            if value.ndim > 1:
                raise InvalidInput(
                    f"{cls}.{f.name} must be a scalar or a 1-D per-robot array, "
                    f"got shape {value.shape}"
                )
            limit = self.LIMITS.get(f.name, POSITIVE)
            if not limit.contains(value):
                raise InvalidInput(
                    f"{cls}.{f.name} = {raw!r} is not allowed: must be {limit.describe()}"
                )
            if value.ndim == 0:
                object.__setattr__(self, f.name, float(value))
            else:
                value.setflags(write=False)
                object.__setattr__(self, f.name, value)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    def check_n(self, n: int) -> None:
        """Raise ValueError if a per-robot field does not have ``n`` values."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.shape != (n,):
                raise InvalidInput(
                    f"{type(self).__name__}.{f.name} has {value.shape[0]} per-robot values "
                    f"but there are {n} robots"
                )

    def inputs(self, state: ArrayLike, u_desired: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``state`` ``[n, 4]`` and ``u_desired`` ``[n, 2]`` as float arrays for a model's
        ``command`` or ``step``: shapes and the per-robot fields' lengths checked."""
        s, u = check_inputs(state, u_desired)
        self.check_n(s.shape[0])
        return s, u

    def command_inputs(
        self, state: ArrayLike, command: ArrayLike, what: str
    ) -> tuple[FloatArray, FloatArray]:
        """``state`` ``[n, 4]`` and ``command`` ``[n, 2]`` as float arrays for a model's
        ``derivative``, checked as :meth:`inputs`; ``what`` names the command's columns."""
        s = np.asarray(state, dtype=np.float64)
        check_state(s)
        self.check_n(s.shape[0])
        return s, check_command(command, s.shape[0], 2, what)

    def per_robot(self, name: str, n: int) -> FloatArray:
        """Field ``name`` as an ``[n]`` array (a scalar is repeated)."""
        self.check_n(n)
        return np.array(np.broadcast_to(getattr(self, name), (n,)), dtype=np.float64)

    def take(self, index: ArrayLike) -> Self:
        """The params of a subset of robots: per-robot arrays indexed, scalars kept."""
        idx = np.asarray(index)
        changes: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            changes[f.name] = value[idx] if isinstance(value, np.ndarray) else value
        return type(self)(**changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The names of the parameters, in declaration order."""
        return tuple(f.name for f in fields(cls))


def col(value: ParamValue) -> FloatArray:
    """A parameter as a float64 array (0-d or ``[n]``) for broadcasting against ``[n]``."""
    return np.asarray(value, dtype=np.float64)
