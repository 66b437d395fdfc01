"""The even-spacing mode of a run (``[formation] spacing = "even"``): its settings, the gap
it aims for, and every robot's command from one snapshot, for both step backends.

The mathematics is :mod:`swarmband.fields.even`; this module gathers what it needs from a
step: each robot's arc coordinate in its own formation, its sensed neighbours' (the same
neighbours the repulsion uses, as each robot heard them), and the arc's walls.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import even as terms
from swarmband.fields.even import EvenWeights, arc_coordinate, arc_offsets, even_field
from swarmband.fields.guard import Barrier, Movers, contact_guard
from swarmband.formations import Formation
from swarmband.sim.targets import Targets

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Correction = Callable[..., tuple[Array, BoolArray]]


@dataclass(frozen=True)
class EvenSpacing:
    """The even-spacing controller's settings (docs/spacing.md).

    Attributes:
        neighbours: m, the neighbours per side a robot's window takes (>= 1).
        gain: k_s, field units per metre of spacing error.
        centring: weight of the spring to the R* ellipse inside the band.
        circulation: a constant counter-clockwise command along the band (field units);
            vehicles that cannot reverse (unicycles, cars) ride the ring with it.
        reverse: the largest backward spacing command (field units).
        safety: dR_avoid is at most this fraction of the even gap (the repulsion only keeps
            robots from touching; the spacing term spreads them).
        arc_fraction: for an arc, the share of the perimeter from the first robot to the
            last, centred on the front; None for a closed ellipse.
        clearance: the centre distance the contact guard keeps between robots (metres,
            :mod:`swarmband.fields.guard`); None: twice the largest vehicle radius plus
            :data:`MARGIN`.
        guard_rate: the guard's decay rate (1/s): how fast a robot may close on the
            clearance.
    """

    neighbours: int = 4
    gain: float = 2.0
    centring: float = 0.5
    circulation: float = 0.0
    reverse: float = 1.0
    safety: float = 0.5
    arc_fraction: float | None = None
    clearance: float | None = None
    guard_rate: float = 1.0

    def __post_init__(self) -> None:
        checks = {
            "neighbours": (self.neighbours >= 1, "an integer >= 1"),
            "gain": (math.isfinite(self.gain) and self.gain > 0, "> 0"),
            "centring": (math.isfinite(self.centring) and self.centring >= 0, ">= 0"),
            "circulation": (0 <= self.circulation < 1, "in [0, 1)"),
            "reverse": (math.isfinite(self.reverse) and self.reverse >= 0, ">= 0"),
            "safety": (0 < self.safety <= 1, "in (0, 1]"),
            "guard_rate": (math.isfinite(self.guard_rate) and self.guard_rate > 0, "> 0"),
        }
        for key, (ok, allowed) in checks.items():
            if not ok:
                raise InvalidInput(
                    f"formation.spacing_{key} = {getattr(self, key)!r} is not allowed: "
                    f"must be {allowed}"
                )
        c = self.clearance
        if c is not None and not (math.isfinite(c) and c > 0):
            raise InvalidInput(f"formation.clearance = {c!r} is not allowed: must be > 0 (metres)")
        f = self.arc_fraction
        if f is not None and not 0 < f < 1:
            raise InvalidInput(f"formation.arc_fraction = {f!r} is not allowed: must be in (0, 1)")

    def gap(self, f: Formation, n_known: int) -> float:
        """The even gap (metres of arc) for n members: ``P / N`` around a closed ellipse,
        ``arc_fraction P / (N - 1)`` along an arc."""
        n = max(n_known, 1)
        if self.arc_fraction is None:
            return f.perimeter / n
        return self.arc_fraction * f.perimeter / max(n - 1, 1)

    def shaped(self, f: Formation, n_known: int) -> Formation:
        """The formation with dR_avoid re-chosen for the members known: at most ``safety``
        times the even gap."""
        cap = self.safety * self.gap(f, n_known)
        return f if f.dR_avoid <= cap else f.replace(dR_avoid=cap)

    def spacing_range(self, gaps: list[float], sensing_radius: float) -> float:
        """How far a robot listens for its spacing neighbours (metres): its sensing radius,
        or ``m + 1`` even gaps where that is farther (members it hears over the radio)."""
        return max(sensing_radius, (self.neighbours + 1) * max(gaps, default=0.0))

    def walls(self, f: Formation, n_known: int) -> float:
        """The arc's walls' distance from the front (metres of arc): half an even gap beyond
        the end robots' places ``+- arc_fraction P / 2``; inf for a closed ellipse."""
        if self.arc_fraction is None:
            return math.inf
        half = 0.5 * self.arc_fraction * f.perimeter
        return half + (0.5 * self.gap(f, n_known) if n_known >= 2 else 0.0)


#: The default clearance's margin over touching (metres): room for what a robot heard being a
#: comms period old, and for one step's motion.
MARGIN = 0.4
#: How far from touching a steered robot stops (metres): what it moves in a step at crawl.
CONTACT_MARGIN = 0.1
#: The closing speed left to a steered robot inside the clearance (m/s): it must move to turn.
CRAWL = 0.2


@dataclass(frozen=True)
class Guard:
    """What the contact guard needs of the fleet (:func:`swarmband.fields.guard.contact_guard`).

    Attributes:
        clearance: the centre distance kept (metres).
        contact: the centre distance no steered robot closes below (touching plus
            :data:`CONTACT_MARGIN`, metres).
        touch: twice the largest vehicle radius (metres): robots closer touch.
        rate: the decay rate (1/s).
        gain: ``[n]`` m/s per field unit.
        brake: ``[n]`` braking limits (m/s^2; inf where the speed is the command).
        steered: ``[n]`` robots that move along their heading (unicycles, cars).
        turn_radius: ``[n]`` smallest turning radii (m; 0 where a robot turns on the spot).
        reverse: ``[n]`` how fast each robot backs up (m/s; 0 without a reverse gear).
        top_speed: ``[n]`` each robot's top speed (m/s): the even field's pull far from the
            band brings it in at that speed.
    """

    clearance: float
    contact: float
    touch: float
    rate: float
    gain: Array
    brake: Array
    steered: BoolArray
    turn_radius: Array
    reverse: Array
    top_speed: Array

    @classmethod
    def of(cls, even: EvenSpacing, fleet: Any, vehicle_radius: Any) -> Guard:
        """The guard for a fleet (:class:`swarmband.dynamics.Fleet`) and its radii ``[n]``."""
        n = fleet.n
        brake = np.full(n, np.inf)
        steered = np.zeros(n, dtype=bool)
        turn = np.zeros(n)
        reverse = np.zeros(n)
        for model in fleet.kinds:
            idx = fleet.indices(model)
            if model != "holonomic":
                steered[idx] = True
            group = fleet.params(model)
            if hasattr(group, "max_accel"):
                brake[idx] = group.per_robot("max_accel", idx.size)
            if hasattr(group, "min_turn_radius"):
                turn[idx] = np.broadcast_to(group.min_turn_radius, (idx.size,))
            if hasattr(group, "max_reverse"):
                reverse[idx] = group.per_robot("max_reverse", idx.size)
        touch = 2.0 * float(np.max(vehicle_radius, initial=0.0))
        c = touch + MARGIN if even.clearance is None else even.clearance
        contact = min(touch + CONTACT_MARGIN, 0.75 * c)
        gain = np.asarray(fleet.gain, np.float64)
        top = np.asarray(fleet.max_speed, np.float64)
        return cls(c, contact, touch, even.guard_rate, gain, brake, steered, turn, reverse, top)


def _per_robot(x: Any, n: int, tail: tuple[int, ...] = ()) -> Array:
    return np.broadcast_to(np.asarray(x, dtype=np.float64), (n, *tail))


def sensed_pairs(
    neighbours: tuple[Any, ...],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], Array]:
    """``(i, j, q)``: every sensing pair (robot i senses j) and where i believes j is
    (``[K, 2]``), from the reference neighbour search (dense mask, per-receiver table or
    sparse pairs; see :func:`swarmband.sim.backends.reference_neighbours`)."""
    if len(neighbours) == 2:
        q, mask = neighbours
        i, j = np.nonzero(mask)
        pos = q[i, j] if q.ndim == 3 else q[j]
        return i, j, pos
    q, i, j = neighbours
    return i, j, q[j]


def _shared_picture(neighbours: tuple[Any, ...]) -> Array | None:
    """The positions ``[n, 2]`` every robot believes of every other, where they share one
    picture (not per-receiver tables); None otherwise."""
    q = neighbours[0]
    return q if q.ndim == 2 else None


def _one_formation(fp: Any, center: Any, heading: Any) -> bool:
    """Whether the formation terms are one formation's, shared by every robot."""
    return (
        np.ndim(fp.R_star) == 0
        and np.ndim(fp.gamma) == 0
        and np.ndim(heading) == 0
        and np.shape(center) == (2,)
    )


def even_commands(
    even: EvenSpacing,
    own: Array,
    targets: Targets,
    perp: float,
    flow: float,
    active: BoolArray,
    neighbours: tuple[Any, ...],
    repulsion: Array,
    correction: Correction,
    guard: Guard | None = None,
    heading_now: Array | None = None,
) -> Array:
    """Every robot's even-spacing field vector from one snapshot (zero for inactive robots).

    Args:
        even: the settings.
        own: ``[n, 2]`` each robot's own position.
        targets: the step's :class:`~swarmband.sim.targets.Targets` (with ``wall``; with
            several surfaces, ``group``: a robot's spacing window takes the robots of its own
            surface only, its repulsion and contact guard every robot it senses).
        perp, flow: the paper's N_perp switch and flow direction (used by lone robots).
        active: ``[n]``.
        neighbours: whom each robot hears within ``targets.spacing_range`` (as the reference
            neighbour search gives it).
        repulsion: ``[n, 2]`` each robot's repulsion (robots and obstacles).
        correction: :func:`swarmband.fields.even.spacing_correction` or its compiled twin.
        guard: the contact guard's settings, None for none.
        heading_now: ``[n]`` the robots' headings (rad), for the guard's steered robots.
    """
    n = own.shape[0]
    fp, center, heading = targets.fp, targets.center, targets.heading
    i, j, q = sensed_pairs(neighbours)
    i_all, q_all = i, q  # the guard keeps clear of every robot sensed, of any surface
    group = targets.group
    if group is not None:  # several surfaces: spaced among the robots of one's own surface
        same = group[i] == group[j]
        i, j, q = i[same], j[same], q[same]
    s_own, s_q, P = _arc_coordinates(own, targets, i, j, q, _shared_picture(neighbours))
    closed = even.arc_fraction is None
    d = arc_offsets(s_own[i], s_q, P[i], closed)
    reach = targets.spacing_range if targets.spacing_reach is None else targets.spacing_reach
    cap = np.minimum(reach, 0.5 * P)
    wall = None if closed else _per_robot(targets.wall, n)
    walls = None if wall is None else terms.Walls(ahead=wall - s_own, behind=wall + s_own)
    pairs = terms.ArcPairs(i=i, d=d, tie=j > i)
    delta, lone = correction(n, pairs, even.neighbours, cap, walls)
    weights = EvenWeights(
        gain=even.gain, centring=even.centring, circulation=even.circulation,
        reverse=even.reverse, perp=perp, flow=flow,
        approach=1.0 if guard is None else np.maximum(1.0, guard.top_speed / guard.gain),
    )  # fmt: skip
    v = even_field(own, center, heading, fp, repulsion, delta, lone, weights=weights)
    if guard is not None:
        barrier = Barrier(guard.clearance, guard.contact, guard.touch, guard.rate, CRAWL)
        movers = Movers(guard.gain, guard.brake, guard.steered,
                        np.zeros(n) if heading_now is None else heading_now,
                        guard.turn_radius, guard.reverse)  # fmt: skip
        v = contact_guard(v, own, i_all, q_all, barrier=barrier, movers=movers)
    out: Array = np.where(active[:, None], v, 0.0)
    return out


def _arc_coordinates(
    own: Array,
    targets: Targets,
    i: npt.NDArray[np.intp],
    j: npt.NDArray[np.intp],
    q: Array,
    shared: Array | None,
) -> tuple[Array, Array, Array]:
    """``(s_own [n], s_q [K], P [n])``: each robot's arc coordinate in its own formation,
    that of each sensed pair's neighbour ``j`` where robot ``i`` believes it is (``q``
    ``[K, 2]``) in robot i's formation, and each robot's formation perimeter.

    ``shared``: the positions ``[n, 2]`` every robot believes of every other, where they
    share one picture (None: per-receiver tables)."""
    n = own.shape[0]
    fp, center, heading = targets.fp, targets.center, targets.heading
    R, g = _per_robot(fp.R_star, n), _per_robot(fp.gamma, n)
    c, h = _per_robot(center, n, (2,)), _per_robot(heading, n)
    if shared is not None and _one_formation(fp, center, heading):
        # Everyone believes the same positions of everyone and steers to one formation:
        # each member's arc coordinate once (n points), not once per pair (K, about 8 n);
        # where that picture is the robots' own positions, it is their own coordinate too.
        s_all, P_one = arc_coordinate(shared, center, heading, fp.R_star, fp.gamma)
        if shared is own or np.array_equal(shared, own):
            return s_all, s_all[j], _per_robot(P_one, n)
        s_own, P = arc_coordinate(own, c, h, R, g)
        return s_own, s_all[j], P
    s_own, P = arc_coordinate(own, c, h, R, g)
    s_q, _ = arc_coordinate(q, c[i], h[i], R[i], g[i])
    return s_own, s_q, P
