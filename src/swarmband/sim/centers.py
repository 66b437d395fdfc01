"""Paths of the formation's virtual centre: fixed, waypoints at a speed, a time-stamped track."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CenterPath:
    """A time-stamped path of the centre, linearly interpolated, held at its ends.

    Every kind of path (fixed, waypoints, track, GPX) becomes one of these, so the engine
    sees one interface.

    Attributes:
        t: ``[K]`` strictly increasing times in seconds (K >= 1).
        xy: ``[K, 2]`` positions in the local metric frame.
        fixed_heading: the formation heading in radians; None to follow the direction of
            travel.
        heading_window: seconds over which the direction of travel is measured (a central
            difference), so GPS jitter does not spin the formation.
        log: what was noticed while building the path (GPS glitches and how they were handled).
    """

    t: Array
    xy: Array
    fixed_heading: float | None = None
    heading_window: float = 4.0
    log: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.t.ndim != 1 or self.xy.shape != (self.t.shape[0], 2) or self.t.shape[0] < 1:
            raise InvalidInput("a centre path needs t [K] and xy [K, 2] with K >= 1")
        if self.t.shape[0] > 1 and not np.all(np.diff(self.t) > 0):
            raise InvalidInput("centre path times must be strictly increasing")
        if not (np.all(np.isfinite(self.t)) and np.all(np.isfinite(self.xy))):
            raise InvalidInput("centre path has non-finite values")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def position(self, t: float) -> Array:
        """``[2]`` the centre at time t (seconds from the start of the path)."""
        if self.t.shape[0] == 1:
            first: Array = self.xy[0].copy()
            return first
        return np.array([np.interp(t, self.t, self.xy[:, 0]), np.interp(t, self.t, self.xy[:, 1])])

    def heading(self, t: float) -> float:
        """The formation heading at time t: fixed, or the direction of travel."""
        if self.fixed_heading is not None:
            return self.fixed_heading
        if self.t.shape[0] == 1:
            return 0.0
        h = 0.5 * self.heading_window
        lo, hi = max(t - h, self.t[0]), min(t + h, self.t[-1])
        if hi - lo < 1e-9:  # at an end: look inwards
            lo, hi = (
                (self.t[-1] - 2 * h, self.t[-1])
                if t >= self.t[-1]
                else (self.t[0], self.t[0] + 2 * h)
            )
        d = self.position(hi) - self.position(lo)
        if math.hypot(d[0], d[1]) < 1e-9:
            # Not moving: keep the heading of the last motion before t (or the first after).
            idx = np.nonzero(np.hypot(*np.diff(self.xy, axis=0).T) > 1e-9)[0]
            if idx.size == 0:
                return 0.0
            k = (
                idx[np.searchsorted(self.t[idx], t, side="right") - 1]
                if t > self.t[idx[0]]
                else idx[0]
            )
            d = self.xy[k + 1] - self.xy[k]
        return math.atan2(d[1], d[0])

    def velocity(self, t: float, dt: float = 0.5) -> Array:
        """``[2]`` the centre's velocity (finite difference over dt)."""
        return (self.position(t + 0.5 * dt) - self.position(t - 0.5 * dt)) / dt


def fixed(position: tuple[float, float] = (0.0, 0.0), heading: float = 0.0) -> CenterPath:
    """A centre that does not move."""
    return CenterPath(np.zeros(1), np.asarray([position], dtype=np.float64), fixed_heading=heading)


def waypoints(
    points: npt.ArrayLike, speed: float, heading: float | None = None, start_time: float = 0.0
) -> CenterPath:
    """A centre that travels through the waypoints ``[K, 2]`` at a constant speed (m/s).

    Repeated consecutive waypoints are dropped. The formation heading follows the direction
    of travel unless ``heading`` is given.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise InvalidInput(f"speed = {speed!r} is not allowed: must be > 0 (m/s)")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        raise InvalidInput("waypoints: at least one point is needed")
    keep = np.r_[True, np.hypot(*np.diff(p, axis=0).T) > 0]
    p = p[keep]
    seg = np.hypot(*np.diff(p, axis=0).T) if p.shape[0] > 1 else np.zeros(0)
    t = start_time + np.r_[0.0, np.cumsum(seg)] / speed
    if p.shape[0] == 1:
        return CenterPath(t, p, fixed_heading=0.0 if heading is None else heading)
    # Hold the first point until start_time.
    if start_time > 0:
        t = np.r_[0.0, t]
        p = np.vstack([p[:1], p])
    return CenterPath(t, p, fixed_heading=heading)


def track(
    t: npt.ArrayLike, xy: npt.ArrayLike, heading: float | None = None, log: tuple[str, ...] = ()
) -> CenterPath:
    """A time-stamped track (seconds, metres); time is shifted to start at 0."""
    ta = np.asarray(t, dtype=np.float64)
    return CenterPath(
        ta - ta[0], np.asarray(xy, dtype=np.float64).reshape(-1, 2), fixed_heading=heading, log=log
    )
