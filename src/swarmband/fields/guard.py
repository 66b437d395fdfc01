"""The contact guard of the even mode: a closing-speed limit on sensed neighbours.

Not in the paper. Its repulsion (26) is a field of bounded strength summed with a bounded
attraction, so two robots driving out of a crowd (random headings, cars that cannot turn on
the spot) can still touch. The guard is a discrete barrier on the distance ``d`` to each
sensed neighbour: a robot may close on it at no more than::

    a(d) = min(rate (d - c), sqrt(2 brake max(d - c, 0)))      (m/s)

with ``c`` the clearance (the centre distance it keeps), ``rate`` the barrier's decay rate
and ``brake`` the robot's braking limit (``inf`` for robots whose speed is their command).
``a`` is negative inside the clearance: a holonomic robot there backs away. Both robots of a
pair obey it, so ``d - c`` shrinks at most like ``exp(-2 rate t)`` and never reaches 0 while
``2 rate dt < 1``. Far from every neighbour ``a`` is large and the guard does nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.ops import const, maximum, minimum, sqrt

IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: The smallest share of a steered robot's command the guard leaves: enough that the
#: command keeps its direction (the vehicle turns towards it), too little to move it.
FLOOR = 1e-4


#: Passes of the closing-component removal (a crowd needs more than one).
PASSES = 4

#: A neighbour counts as in front of a car when e.u exceeds this (cos 75 degrees): one beside
#: it is not closed on by driving on, and turning away from it would lock two cars abreast.
AHEAD = 0.26


def closing_speed(d: Any, clearance: Any, rate: Any, brake: Any) -> Any:
    """``a(d)`` of the module docstring, a term (``swarmband.fields.ops``; shapes ``[K]`` or
    numbers): ``min(rate (d - c), sqrt(2 brake max(d - c, 0)))``, m/s.

    A braking limit above :data:`BRAKE_CAP` (``inf``: the speed is the command) counts as
    that cap: the square root is then far above any ``rate (d - c)``, and ``inf * 0`` never
    arises where the robot stands at the clearance.
    """
    gap = d - clearance
    zero = const(0.0, gap)
    stop = sqrt(const(2.0, gap) * minimum(brake, const(BRAKE_CAP, gap)) * maximum(gap, zero))
    return minimum(rate * gap, stop)


#: The largest braking limit :func:`closing_speed` distinguishes (m/s^2).
BRAKE_CAP = 1e300


def closing_limit(d: ArrayLike, clearance: ArrayLike, rate: float, brake: ArrayLike) -> FloatArray:
    """``a(d)``, the largest closing speed on a neighbour at distance ``d`` (m/s, ``[K]``):
    :func:`closing_speed` over arrays.

    Args:
        d: ``[K]`` distances (m).
        clearance: c, scalar or ``[K]`` (m).
        rate: the barrier's decay rate (1/s, > 0).
        brake: scalar or ``[K]`` braking limits (m/s^2; ``inf``: the speed is the command).
    """
    out = closing_speed(
        np.asarray(d, dtype=np.float64), np.asarray(clearance, dtype=np.float64), rate,
        np.asarray(brake, dtype=np.float64),
    )  # fmt: skip
    return np.asarray(out, dtype=np.float64)


@dataclass(frozen=True)
class Barrier:
    """The guard's distances and speeds, one for every robot.

    Attributes:
        clearance: the centre distance kept (m, > contact).
        contact: the centre distance no steered robot closes below (m, > touch).
        touch: the centre distance at which two robots touch (m, > 0): a car may turn away
            from a neighbour where the turn keeps it farther than this.
        rate: the barrier's decay rate (1/s, > 0).
        crawl: the closing speed left to steered robots inside the clearance (m/s, >= 0).
    """

    clearance: float
    contact: float
    touch: float
    rate: float
    crawl: float


@dataclass(frozen=True)
class Movers:
    """How each robot moves, as the guard needs it (scalars or ``[n]`` each).

    Attributes:
        gain: m/s per field unit.
        brake: braking limits (m/s^2, ``inf`` for none).
        steered: ``[n]`` booleans, robots that move along their heading.
        heading: ``[n]`` headings (rad; used for steered robots).
        turn_radius: each robot's smallest turning radius (m; 0 for robots that turn on the
            spot).
        reverse: how fast each robot may back up (m/s; 0: it cannot).
    """

    gain: ArrayLike
    brake: ArrayLike
    steered: ArrayLike
    heading: ArrayLike
    turn_radius: ArrayLike = 0.0
    reverse: ArrayLike = 0.0


@dataclass(frozen=True)
class _Pairs:
    """The sensing pairs the guard works through, ``[K]`` each: the robot (``rows``), the unit
    vector to the neighbour, its gain, closing limit ``a``, whether it is steered, ``e.u``
    (``ahead``), its turning radius, the distance when it turns away (``d_turn``) and ``d``."""

    rows: IntArray
    u: FloatArray
    g: FloatArray
    a: FloatArray
    steer: BoolArray
    ahead: FloatArray
    R: FloatArray
    d_turn: FloatArray
    d: FloatArray

    def take(self, k: IntArray) -> _Pairs:
        return _Pairs(*(getattr(self, f.name)[k] for f in fields(self)))


def contact_guard(
    v: ArrayLike,
    p: ArrayLike,
    i: ArrayLike,
    q: ArrayLike,
    *,
    barrier: Barrier,
    movers: Movers,
    prefilter: bool = True,
) -> FloatArray:
    """Each robot's field vector with its closing speed on every sensed neighbour limited.

    With ``u`` the unit vector from robot i to a neighbour it senses at ``q`` (``d`` away)
    and ``a`` the :func:`closing_limit`:

    - a holonomic robot moves along its command, at ``gain |v|``: the part of ``v`` that
      closes faster than ``a`` is removed, ``v -= max(gain v.u - a, 0) / gain u``, summed
      over its neighbours (it still slides past them);
    - a steered robot (unicycle, car) moves along its heading ``e`` and must move to turn:
      inside the clearance it may still close at ``crawl`` m/s, falling to 0 at ``contact``
      (``a_s = max(a, crawl clip((d - contact) / (clearance - contact), 0, 1))``). The part of
      its command closing faster than ``a_s`` is removed as above (so that it steers away),
      and the command is scaled so that ``gain |v| (e.u) <= a_s`` for every neighbour ahead
      (``e.u > 0``), never below :data:`FLOOR` of itself (it keeps its direction).
    - a car that may not move on (a neighbour ahead inside the contact distance and no turn
      away from it: nose to nose, the deadlock of a vehicle that must move to turn) backs up
      straight at ``crawl`` where it has a reverse gear (``reverse > 0``) and nobody within
      the clearance behind it.

    Args:
        v: ``[n, 2]`` field vectors (world frame).
        p: ``[n, 2]`` each robot's own position.
        i: ``[K]`` the robot of each sensing pair.
        q: ``[K, 2]`` where that robot believes the neighbour is.
        barrier, movers: the guard's settings and the robots' motion.
        prefilter: work through only the pairs that can bind (the same result, faster);
            False: every pair.

    Returns:
        ``[n, 2]`` guarded field vectors (a new array).
    """
    out = np.array(v, dtype=np.float64)
    if np.asarray(i).size == 0:
        return out
    pairs = _pairs(out, p, i, q, barrier, movers)
    # Only pairs that can bind are worked through: within the clearance (or turning
    # distance), or whose closing limit is below twice the robot's speed. The others are
    # checked afterwards against the fastest the robot's command became; should one have
    # bound after all, every pair is worked through (the result is the same either way).
    rows, a, g, c = pairs.rows, pairs.a, pairs.g, barrier.clearance
    speed = g * np.hypot(out[rows, 0], out[rows, 1])
    live = (a < 2.0 * speed) | (pairs.d < c) | (pairs.d_turn < c)
    args = (barrier, movers.reverse, v, np.asarray(movers.heading, dtype=np.float64))
    if not prefilter or np.all(live):
        return _work_through(out, pairs, *args)[0]
    done, peak = _work_through(out.copy(), pairs.take(np.flatnonzero(live)), *args)
    if np.any(~live & (a < g * peak[rows])):
        return _work_through(out, pairs, *args)[0]
    return done


def _pairs(out: FloatArray, p: ArrayLike, i: ArrayLike, q: ArrayLike, barrier: Barrier,
           movers: Movers) -> _Pairs:
    """The pairs of :func:`contact_guard` at a distance (> 0: a neighbour at the very
    position gives no direction to guard), with their closing limits."""
    n = out.shape[0]
    rows = np.asarray(i, dtype=np.intp)
    off = np.asarray(q, dtype=np.float64) - np.asarray(p, dtype=np.float64)[rows]
    d = np.hypot(off[:, 0], off[:, 1])
    near = d > 0.0
    rows, off, d = rows[near], off[near], d[near]
    u = off / d[:, None]
    g = _of_pairs(movers.gain, n, rows, np.float64)
    brk = _of_pairs(movers.brake, n, rows, np.float64)
    steer = _of_pairs(movers.steered, n, rows, np.bool_)
    if not np.any(steer):  # every robot holonomic: no heading, no turn (fewer operations)
        a = closing_limit(d, barrier.clearance, barrier.rate, brk)
        return _Pairs(rows, u, g, a, steer, np.zeros_like(d), np.zeros_like(d), d, d)
    # A steered robot's distance is the closest it comes when it turns away at its smallest
    # radius R: the circle of radius R tangent to its heading, on the side away from the
    # neighbour, passes sqrt(d^2 + 2 d b R + R^2) - R from it, b = sqrt(1 - (e.u)^2) (d
    # itself for robots that turn on the spot, or with the neighbour behind).
    th = np.asarray(movers.heading, dtype=np.float64)[rows]
    ahead = np.cos(th) * u[:, 0] + np.sin(th) * u[:, 1]
    R = _of_pairs(movers.turn_radius, n, rows, np.float64)
    b = np.where(ahead > 0.0, np.sqrt(np.maximum(1.0 - ahead**2, 0.0)), 1.0)
    d_turn = np.where(steer, np.sqrt(d**2 + 2.0 * d * b * R + R**2) - R, d)
    a = np.where(
        steer,
        closing_limit(d_turn, barrier.contact, barrier.rate, brk),
        closing_limit(d, barrier.clearance, barrier.rate, brk),
    )
    return _Pairs(rows, u, g, a, steer, ahead, R, d_turn, d)


def _of_pairs(x: ArrayLike, n: int, rows: IntArray, dtype: type) -> npt.NDArray[Any]:
    """A per-robot setting (scalar or ``[n]``) at each pair's robot, ``[K]``."""
    a: npt.NDArray[Any] = np.asarray(x, dtype=dtype)
    return a[rows] if a.shape == (n,) else np.broadcast_to(a, (n,))[rows]


def _work_through(
    out: FloatArray,
    pairs: _Pairs,
    barrier: Barrier,
    reverse: ArrayLike,
    v: ArrayLike,
    th_all: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """:func:`contact_guard`'s limits over the pairs given, applied to ``out`` in place;
    returns it and the largest ``|out|`` of each robot on the way (``[n]``)."""
    # The excess closing component, removed pair by pair (summed), a few passes: in a crowd
    # what one pair removes can push the robot at another.
    rows, u, g, a = pairs.rows, pairs.u, pairs.g, pairs.a
    peak = np.hypot(out[:, 0], out[:, 1])
    for _ in range(PASSES):
        excess = np.maximum(g * np.sum(out[rows] * u, axis=1) - a, 0.0)
        if not np.any(excess > 0.0):
            break
        np.add.at(out, rows, -(excess / g)[:, None] * u)
        peak = np.maximum(peak, np.hypot(out[:, 0], out[:, 1]))
    if not np.any(pairs.steer):
        return out, peak
    share, escape, back = _steered_limits(out, pairs.take(np.flatnonzero(pairs.steer)),
                                          barrier, reverse, v, th_all)  # fmt: skip
    peak = np.maximum(peak, np.hypot(out[:, 0], out[:, 1]))
    scale = np.ones(out.shape[0])
    r = rows[pairs.steer]
    np.minimum.at(scale, r, np.maximum(np.where(escape | back[r], 1.0, share), FLOOR))
    out *= scale[:, None]
    return out, peak


def _steered_limits(
    out: FloatArray,
    sp: _Pairs,
    barrier: Barrier,
    reverse: ArrayLike,
    v: ArrayLike,
    th_all: FloatArray,
) -> tuple[FloatArray, BoolArray, BoolArray]:
    """The steered robots' pairs ``sp``: the escapes and reversing set in ``out`` (in place);
    returns each pair's share of the command left, which pairs escape, and ``[n]`` which
    robots back up."""
    n = out.shape[0]
    r, us, ast, gs = sp.rows, sp.u, sp.a, sp.g
    ahead, R, turn, crawl, clearance = sp.ahead, sp.R, sp.d_turn, barrier.crawl, barrier.clearance
    e = np.stack([np.cos(th_all[r]), np.sin(th_all[r])], axis=1)
    # A car inside the clearance facing a neighbour turns away at crawl, along the
    # perpendicular on its heading's side, where that turn does not touch. Facing: well in
    # front, or a little to the side where the field drives it at the neighbour (two cars
    # abreast would otherwise turn away from each other side by side for good).
    at = np.sum(np.asarray(v, dtype=np.float64)[r] * us, axis=1) > 0.0
    front = (ahead > AHEAD) | ((ahead > 0.0) & at)
    threat = np.where(
        (turn < clearance) & front & (R > 0.0) & (turn > barrier.touch), ahead, 0.0
    )
    worst = np.zeros(n)
    np.maximum.at(worst, r, threat)
    escape = (threat > 0.0) & (threat == worst[r])
    if np.any(escape):
        side = e[escape] - ahead[escape, None] * us[escape]
        side /= np.maximum(np.hypot(side[:, 0], side[:, 1]), 1e-12)[:, None]
        out[r[escape]] = (crawl / gs[escape])[:, None] * side
    # Then one scale each, the tightest over the neighbours ahead (the escape's own excepted).
    closing = gs * np.hypot(out[r, 0], out[r, 1]) * ahead
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where((closing > ast) & (closing > 0.0), np.maximum(ast, 0.0) / closing, 1.0)
    # A car that may not move on (it would close on a neighbour ahead inside the contact
    # distance, and has no turn away: nose to nose) backs up straight at crawl, where it has
    # a reverse gear and nobody stands within the clearance behind it.
    escaping = np.zeros(n, dtype=bool)
    escaping[r[escape]] = True
    rev = np.broadcast_to(np.asarray(reverse, dtype=np.float64), (n,))[r] > 0.0
    blocked = rev & (ahead > 0.0) & (closing > 0.0) & (ast <= 0.0) & ~escaping[r]
    back = np.zeros(n, dtype=bool)
    if np.any(blocked):
        back[r[blocked]] = True
        back[r[(ahead <= 0.0) & (sp.d < clearance)]] = False
        backing = back[r]
        out[r[backing]] = -(crawl / gs[backing])[:, None] * e[backing]
    return share, escape, back
