"""Convoy protection (Section V-C): vehicles on a road, and the ellipse that encloses them.

The convoy vehicles follow road waypoints; the lead vehicle slows down in turns and each
follower keeps a time gap behind its predecessor, so the convoy bunches up in a turn and
the enclosing ellipse becomes rounder (Figs. 14, 15).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Convoy:
    """Convoy vehicles driving along a road (a polyline), one behind the other.

    Attributes:
        road: ``[K, 2]`` waypoints (m), K >= 2.
        n_vehicles: number of vehicles.
        speed: cruise speed of the lead vehicle (m/s).
        turn_speed: speed within ``turn_zone`` metres of a corner sharper than 20 degrees.
        time_gap: seconds each vehicle keeps behind its predecessor.
        turn_zone: metres before and after a corner where the convoy drives at turn speed.
        vehicle_radius: metres; the robots avoid the vehicles as obstacles.
        timing: ``(t [K], s [K])`` the lead vehicle's recorded distance along the road over
            time (a GPX drive); None to drive at ``speed``, slowing to ``turn_speed`` in turns.
    """

    road: Array
    n_vehicles: int = 3
    speed: float = 1.0
    turn_speed: float = 0.4
    time_gap: float = 12.0
    turn_zone: float = 20.0
    vehicle_radius: float = 1.5
    timing: tuple[Array, Array] | None = None

    def __post_init__(self) -> None:
        road = np.asarray(self.road, dtype=np.float64).reshape(-1, 2)
        keep = np.r_[True, np.hypot(*np.diff(road, axis=0).T) > 0]
        road = road[keep]
        if road.shape[0] < 2:
            raise InvalidInput("convoy.road: at least two distinct waypoints are needed")
        object.__setattr__(self, "road", road)
        for name in ("speed", "turn_speed", "time_gap", "vehicle_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"convoy.{name} = {v!r} is not allowed: must be > 0")
        if self.n_vehicles < 1:
            raise InvalidInput(
                f"convoy.n_vehicles = {self.n_vehicles!r} is not allowed: must be >= 1"
            )

    # The road as arc length s -> point, and the lead vehicle's s(t).
    def _arc(self) -> Array:
        arc: Array = np.r_[0.0, np.cumsum(np.hypot(*np.diff(self.road, axis=0).T))]
        return arc

    def _speed_at(self, s: Array) -> Array:
        arc = self._arc()
        seg = np.diff(self.road, axis=0)
        ang = np.arctan2(seg[:, 1], seg[:, 0])
        turn = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi)
        corners = arc[1:-1][turn > math.radians(20.0)]
        v = np.full(np.shape(s), self.speed)
        for c in corners:
            v = np.where(np.abs(s - c) < self.turn_zone, self.turn_speed, v)
        return v

    def lead_arc_length(self, t: Array) -> Array:
        """``[T]`` the lead vehicle's distance along the road at times t (negative before 0:
        the convoy comes in along the first segment at cruise speed)."""
        t = np.asarray(t, dtype=np.float64)
        if self.timing is not None:
            tt, ss = self.timing
            return np.where(t < 0, self.speed * t, np.interp(t, tt, ss))
        tmax = float(max(np.max(t), 0.0))
        dt = 0.05
        grid = np.arange(0.0, tmax + 2 * dt, dt)
        s = np.zeros_like(grid)
        for k in range(1, grid.size):  # integrate ds/dt = v(s); sequential by nature
            s[k] = s[k - 1] + dt * float(self._speed_at(np.array(s[k - 1])))
        return np.where(t < 0, self.speed * t, np.interp(t, grid, s))

    def point(self, s: Array) -> tuple[Array, Array]:
        """Road points ``[.., 2]`` and headings at arc lengths s (straight on past both ends)."""
        arc = self._arc()
        s = np.asarray(s, dtype=np.float64)
        k = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, arc.size - 2)
        seg = self.road[k + 1] - self.road[k]
        seglen = np.hypot(seg[..., 0], seg[..., 1])
        u = (s - arc[k]) / seglen
        p = self.road[k] + u[..., None] * seg
        return p, np.arctan2(seg[..., 1], seg[..., 0])

    def positions(self, t: npt.ArrayLike) -> tuple[Array, Array]:
        """Vehicle positions ``[T, k, 2]`` and headings ``[T, k]`` at times ``[T]``.

        Vehicle 0 leads; vehicle j follows the same road ``j * time_gap`` seconds behind.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        lag = np.arange(self.n_vehicles) * self.time_gap
        tt = t[:, None] - lag[None, :]
        s = self.lead_arc_length(tt.ravel()).reshape(tt.shape)
        return self.point(s)


def enclosing_ellipse(
    vehicles: Array, heading: float, margin: float
) -> tuple[Array, float, float, float]:
    """The ellipse around the convoy (Section II-B, Figs. 1-2): centre, orientation, axes.

    Orientation: the direction of travel. Centre: the middle of the vehicles' extent along
    and across it. Axes: the smallest ellipse of the extent's aspect ratio that contains
    every vehicle (half the extent when the vehicles are in a line, up to sqrt(2) times it
    for an L-shaped convoy in a turn), plus ``margin`` on both semi-axes, so every vehicle is
    at least ``margin`` inside the R* ellipse along each axis.

    Args:
        vehicles: ``[k, 2]`` positions.
        heading: direction of travel (radians).
        margin: metres added to both semi-axes.

    Returns:
        ``(center [2], heading, A, B)``.
    """
    c, s = math.cos(heading), math.sin(heading)
    u, w = np.array([c, s]), np.array([-s, c])
    along, across = vehicles @ u, vehicles @ w
    a0 = 0.5 * float(along.max() - along.min())
    b0 = 0.5 * float(across.max() - across.min())
    mid_along, mid_across = 0.5 * (along.max() + along.min()), 0.5 * (across.max() + across.min())
    mid = mid_along * u + mid_across * w
    # Scale of the extent's ellipse that reaches the farthest vehicle (1 for a line).
    q = np.zeros(vehicles.shape[0])
    if a0 > 1e-9:
        q += ((along - mid_along) / a0) ** 2
    if b0 > 1e-9:
        q += ((across - mid_across) / b0) ** 2
    scale = max(1.0, math.sqrt(float(q.max())))
    return mid, heading, scale * a0 + margin, scale * b0 + margin
