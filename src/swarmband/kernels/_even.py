"""The even-spacing mode compiled for batched swarms, one SIMD lane per swarm: every robot's
even-mode command in the swarms of a task (columns ``b0 + q`` of ``[n, B]`` state columns),
from its repulsion.

The reference is :func:`swarmband.sim.spacing.even_commands` with every robot active, exact
positions heard at once and one formation per swarm: each robot's arc coordinate
(:func:`~swarmband.fields.even.arc_coordinate`, with :mod:`._elliptic`'s integral), its
sensing pairs within the listening range (``hypot <= range``), the spacing correction
(:func:`~swarmband.fields.even.spacing_correction`: the m nearest arc offsets ahead and
behind kept by a min/max insertion, as :mod:`.spacing`'s kernel), the field of the lifted term
:func:`~swarmband.fields.even.even_vector` with the repulsion's radial part removed in the
band, and the contact guard (:func:`~swarmband.fields.guard.contact_guard` worked through
every pair: its prefilter only skips pairs that cannot bind) with the lifted
:func:`~swarmband.fields.guard.closing_speed`.

Robot by robot, every phase is a loop over the task's swarms q innermost, with unit stride:
the swarms' robot i are one vector (8 swarms a 512-bit register in float64), each lane with
its own formation, neighbours and terms. What is a branch per robot in the reference is a
mask per lane: a pair that is not sensed (or that the guard skips) enters every sum as a
neutral value (an ``inf`` slot in the rows, a zero unit vector and an ``inf`` closing limit in
the guard), so that a lane's result is the reference's. The rare cases are kept exact
outside the vector loops: a distance within a few ulp of the listening range is decided by
``hypot`` (:func:`~._dense.within`), and an ellipse's arc length by Carlson's integrals.

The packed even terms ``ev`` are ``[N_EVEN, B]`` (:func:`pack_even`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from swarmband.fields.even import EvenTerms, beyond_walls, even_vector, window_middle
from swarmband.fields.guard import AHEAD, FLOOR, PASSES, closing_speed
from swarmband.kernels._core import formation_params
from swarmband.kernels._dense import radius_band
from swarmband.kernels._elliptic import arc_length
from swarmband.kernels._fastmath import fsincos
from swarmband.kernels._jit import block, inline
from swarmband.kernels._lift import fatan2, lift

Arr = Any

# The rows of the packed even terms (one column per swarm).
E_GAMMA, E_DR_IN, E_DR_OUT, E_P, E_CAP, E_WALL, E_RANGE = 0, 1, 2, 3, 4, 5, 6
E_SPIN, E_GAIN, E_CENTRING, E_CIRCULATION, E_REVERSE, E_APPROACH = 7, 8, 9, 10, 11, 12
E_CLEARANCE, E_CONTACT, E_TOUCH, E_RATE, E_CRAWL = 13, 14, 15, 16, 17
E_VGAIN, E_BRAKE, E_STEERED, E_TURN, E_BACK = 18, 19, 20, 21, 22
N_EVEN = 23

_even_vector = lift(even_vector, lanes=True)
_closing_speed = lift(closing_speed, lanes=True)
_window_middle = lift(window_middle, lanes=True)
_beyond_walls = lift(beyond_walls, lanes=True)


def pack_even(columns: dict[str, npt.ArrayLike], B: int) -> npt.NDArray[np.float64]:
    """``[N_EVEN, B]`` from the even terms by name (scalars or ``[B]``): ``gamma, dR_in,
    dR_out, P`` (the R* ellipse's perimeter), ``cap`` (the range assumed on an empty side),
    ``wall`` (inf: closed), ``range`` (the listening range), ``spin`` (N_perp's ``perp flow``
    for lone robots), the weights ``gain, centring, circulation, reverse, approach``, the
    guard's ``clearance, contact, touch, rate, crawl``, and the fleet's ``vgain`` (m/s per
    field unit), ``brake``, ``steered`` (0/1), ``turn`` (radius), ``back`` (reverse speed)."""
    names = ("gamma", "dR_in", "dR_out", "P", "cap", "wall", "range", "spin", "gain",
             "centring", "circulation", "reverse", "approach", "clearance", "contact", "touch",
             "rate", "crawl", "vgain", "brake", "steered", "turn", "back")  # fmt: skip
    out = np.empty((N_EVEN, B))
    for k, name in enumerate(names):
        out[k] = np.broadcast_to(np.asarray(columns[name], dtype=np.float64), (B,))
    return out



class EvenLanes(NamedTuple):
    """Work space of :func:`even_lanes` for a task of mm swarms of n robots, m neighbours a
    side (:func:`even_lanes_work`). Every row is an array of its own, passed in: a loop over
    views of one block taken in its own function was not vectorised (five times slower)."""

    S: Arr  # [n, mm] arc coordinates
    fx: Arr  # [n, mm] formation-frame positions
    fy: Arr
    hx: Arr  # [n, mm] the headings' unit vectors
    hy: Arr
    # robot i's pairs (i, j), [n, mm] each: its offsets to robot j, their lengths, whether j
    # is sensed (1 or 0); the guard's unit vectors, closing limits, e.u, distances when
    # turning away, threats and kept pairs (1 or 0)
    ox: Arr
    oy: Arr
    d: Arr
    sensed: Arr
    ux: Arr
    uy: Arr
    limit: Arr
    ahead: Arr
    turn: Arr
    threat: Arr
    keep: Arr
    ra: Arr  # [m, mm] the m nearest arc offsets ahead, ascending (inf: none)
    rb: Arr  # [m, mm] and behind
    # robot i's values, [mm] each: the insertion's candidates, the counts ahead and behind,
    # the window's sum, Delta and lone (1 or 0), the unguarded and the guarded field, the
    # guarded one at a pass's start, the heading's unit vector, the fastest command, and the
    # steered robots' worst threat, its escape, speed, backing up, neighbour behind and scale
    xa: Arr
    xb: Arr
    ya: Arr
    yb: Arr
    na: Arr
    nb: Arr
    total: Arr
    delta: Arr
    lone: Arr
    vx: Arr
    vy: Arr
    gx: Arr
    gy: Arr
    gx0: Arr
    gy0: Arr
    ex: Arr
    ey: Arr
    fast: Arr
    worst: Arr
    sx: Arr
    sy: Arr
    speed: Arr
    back: Arr
    behind: Arr
    scale: Arr


@inline
def even_lanes_work(n: int, m: int, mm: int) -> EvenLanes:
    """The work space of :func:`even_lanes`."""
    p = np.zeros((11, n, mm))
    v = np.zeros((25, mm))
    return EvenLanes(np.zeros((n, mm)), np.zeros((n, mm)), np.zeros((n, mm)), np.zeros((n, mm)),
                     np.zeros((n, mm)), p[0], p[1],
                     p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], np.zeros((m, mm)),
                     np.zeros((m, mm)), v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8],
                     v[9], v[10], v[11], v[12], v[13], v[14], v[15], v[16], v[17], v[18], v[19],
                     v[20], v[21], v[22], v[23], v[24])  # fmt: skip


@block
def _arc_coordinates(ub0: Any, s: Any, pk: Arr, ev: Arr, w: EvenLanes) -> None:
    """Every robot's formation-frame position ``w.fx, w.fy``, arc coordinate ``w.S``
    (:func:`~swarmband.fields.even.arc_coordinate`) and heading's unit vector ``w.hx, w.hy``
    in swarms ``ub0 + q``. (A call of its own, as :func:`_field`: the polynomials of atan2,
    sin and cos inlined into the other phases made them slower.)"""
    S, fx, fy, x, y = w.S, w.fx, w.fy, s.x, s.y
    n, mm = S.shape
    for i in range(n):
        for q in range(mm):
            b = ub0 + np.uint64(q)
            si, co = fsincos(s.th[i, b])
            w.hx[i, q], w.hy[i, q] = co, si
            fp = formation_params(pk, b)
            dx = x[i, b] - fp.cx
            dy = y[i, b] - fp.cy
            px = fp.cos * dx + fp.sin * dy
            py = -fp.sin * dx + fp.cos * dy
            fx[i, q], fy[i, q] = px, py
            theta = fatan2(py / ev[E_GAMMA, b], px)  # np.mod(theta, 2 pi) for |theta| <= pi:
            S[i, q] = theta + 2.0 * math.pi if theta < 0.0 else theta
    # (Carlson's integrals iterate to convergence: a loop of their own, not vectorised; a
    # circle's arc is its angle times R*, at once)
    for i in range(n):
        for q in range(mm):
            b = ub0 + np.uint64(q)
            R, g, P = formation_params(pk, b).R_star, ev[E_GAMMA, b], ev[E_P, b]
            arc = arc_length(S[i, q], R, g * R)
            S[i, q] = arc - P if arc > 0.5 * P else arc


@inline
def _offsets(i: int, ub0: Any, x: Arr, y: Arr, ev: Arr, w: EvenLanes) -> None:
    """Robot i's offsets to every robot j (``w.ox, w.oy``), their lengths ``w.d`` and whether
    j is sensed (``w.sensed``, 1 or 0: ``hypot <= range``, j != i)."""
    ox, oy, dd, sensed = w.ox, w.oy, w.d, w.sensed
    n, mm = w.S.shape
    unsure = 0
    for j in range(n):
        for q in range(mm):
            b = ub0 + np.uint64(q)
            dx = x[j, b] - x[i, b]
            dy = y[j, b] - y[i, b]
            d2 = dx * dx + dy * dy
            lo, hi = radius_band(ev[E_RANGE, b])
            ox[j, q], oy[j, q] = dx, dy
            dd[j, q] = math.sqrt(d2)
            sensed[j, q] = 1.0 if d2 <= lo else 0.0
            unsure += (d2 > lo) & (d2 <= hi)
    if unsure:  # within a few ulp of the range: hypot decides, as the reference
        for j in range(n):
            for q in range(mm):
                b = ub0 + np.uint64(q)
                d2 = ox[j, q] * ox[j, q] + oy[j, q] * oy[j, q]
                lo, hi = radius_band(ev[E_RANGE, b])
                if lo < d2 <= hi:
                    sensed[j, q] = 1.0 if math.hypot(ox[j, q], oy[j, q]) <= ev[E_RANGE, b] else 0.0
    for q in range(mm):
        sensed[i, q] = 0.0


@inline
def _insert(ra: Arr, xa: Arr, rb: Arr, xb: Arr) -> None:
    """Put each lane's ``xa[q]`` into its ascending column ``ra[:, q]`` and ``xb[q]`` into
    ``rb[:, q]`` (``inf``: an empty slot; the largest falls out; ``xa, xb`` are consumed),
    branch-free: a min/max bubble, both rows in one pass."""
    for k in range(ra.shape[0]):
        for q in range(ra.shape[1]):
            lo = min(ra[k, q], xa[q])
            xa[q] = max(ra[k, q], xa[q])
            ra[k, q] = lo
            lo = min(rb[k, q], xb[q])
            xb[q] = max(rb[k, q], xb[q])
            rb[k, q] = lo


@inline
def _window(i: int, ub0: Any, ev: Arr, closed: bool, w: EvenLanes) -> None:
    """Robot i's spacing correction ``w.delta`` and ``w.lone`` (1: it senses nobody) in every
    swarm: :func:`~swarmband.fields.even.spacing_correction` over its sensed neighbours, with
    an arc's walls' images unless ``closed``."""
    S, sensed, ra, rb = w.S, w.sensed, w.ra, w.rb
    xa, xb, ya, yb = w.xa, w.xb, w.ya, w.yb
    na, nb, total = w.na, w.nb, w.total
    n, mm = S.shape
    m = ra.shape[0]
    inf = np.inf
    ra[:] = inf
    rb[:] = inf
    na[:] = 0.0
    nb[:] = 0.0
    for j in range(n):
        if j == i:
            continue
        for q in range(mm):
            b = ub0 + np.uint64(q)
            P = ev[E_P, b]
            d = S[j, q] - S[i, q]
            if closed:  # np.mod(d + P / 2, P) - P / 2, for |d| < P
                d = d + 0.5 * P
                d = d - P if d >= P else (d + P if d < 0.0 else d)
                d = d - 0.5 * P
            on = sensed[j, q] > 0.0
            ahead = (d > 0.0) | ((d == 0.0) & (j > i))  # a tie: the larger id is ahead
            na[q] += 1.0 if on & ahead else 0.0
            nb[q] += 1.0 if on & (not ahead) else 0.0
            xa[q] = d if on & ahead else inf
            xb[q] = -d if on & (not ahead) else inf
            if not closed:  # the neighbour's images in the walls
                ia = 2.0 * (ev[E_WALL, b] - S[i, q]) - d
                ib = 2.0 * (ev[E_WALL, b] + S[i, q]) + d
                na[q] += 1.0 if on & (ia > 0.0) else 0.0
                nb[q] += 1.0 if on & (ib > 0.0) else 0.0
                ya[q] = ia if on & (ia > 0.0) else inf
                yb[q] = ib if on & (ib > 0.0) else inf
        _insert(ra, xa, rb, xb)
        if not closed:
            _insert(ra, ya, rb, yb)
    if not closed:  # the robot's own images
        for q in range(mm):
            b = ub0 + np.uint64(q)
            wa, wb = ev[E_WALL, b] - S[i, q], ev[E_WALL, b] + S[i, q]
            na[q] += 1.0 if 2.0 * wa > 0.0 else 0.0
            nb[q] += 1.0 if 2.0 * wb > 0.0 else 0.0
            xa[q] = 2.0 * wa if 2.0 * wa > 0.0 else inf
            xb[q] = 2.0 * wb if 2.0 * wb > 0.0 else inf
        _insert(ra, xa, rb, xb)
    total[:] = 0.0
    for k in range(m):  # the window's sum, k < min(m, na, nb)
        for q in range(mm):
            size = min(min(na[q], nb[q]), m)
            total[q] += ra[k, q] - rb[k, q] if k < size else 0.0
    for q in range(mm):
        b = ub0 + np.uint64(q)
        cap = min(ev[E_CAP, b], 0.5 * ev[E_P, b])
        a, c = min(na[q], m), min(nb[q], m)
        out = _window_middle(total[q], min(a, c), a, c, ra[0, q], rb[0, q], cap)
        alone = (a == 0.0) & (c == 0.0)
        if not closed:
            wa, wb = ev[E_WALL, b] - S[i, q], ev[E_WALL, b] + S[i, q]
            out = _beyond_walls(out, wa, wb, cap)
            alone = alone & (wa >= 0.0) & (wb >= 0.0)
        w.delta[q] = out
        w.lone[q] = 1.0 if alone else 0.0


class FieldRows(NamedTuple):
    """What :func:`_field` reads and writes of the work space, ``[mm]`` each (the rows of
    :class:`EvenLanes` of those names)."""

    delta: Arr
    lone: Arr
    vx: Arr
    vy: Arr
    gx: Arr
    gy: Arr


@block
def _field(i: int, ub0: Any, pk: Arr, ev: Arr, ux: Arr, uy: Arr, fx: Arr, fy: Arr,
           w: FieldRows) -> None:
    """Robot i's even field in every swarm (the repulsion ``ux[i], uy[i]`` with its radial
    part removed in the band): ``w.vx, w.vy``, and the guard's start ``w.gx, w.gy``. A call
    of its own, given only the rows it uses: inlined with the other phases, its loop (the
    sigmoids' exp) ran four times slower; and a call increments the reference count of
    every array it is given."""
    for q in range(ux.shape[1]):
        b = ub0 + np.uint64(q)
        fp = formation_params(pk, b)
        g = ev[E_GAMMA, b]
        px, py = fx[i, q], fy[i, q]
        r = math.sqrt(px * px + (py / g) * (py / g))
        # the outward normal unit(x, y / gamma^2), as fields.frame.unit (0 at the centre)
        ax, ay = px, py / (g * g)
        big = max(abs(ax), abs(ay))
        big = big if big > 0.0 else 1.0
        ax, ay = ax / big, ay / big
        size = math.sqrt(ax * ax + ay * ay)
        size = size if size > 0.0 else 1.0
        nx, ny = ax / size, ay / size
        terms = EvenTerms(fp.alpha_in, fp.r_in, fp.alpha_out, fp.r_out, fp.R_star,
                          ev[E_DR_IN, b], ev[E_DR_OUT, b], fp.alpha_perp_in, fp.alpha_perp_out,
                          ev[E_GAIN, b], ev[E_CENTRING, b], ev[E_CIRCULATION, b],
                          ev[E_REVERSE, b], ev[E_APPROACH, b])  # fmt: skip
        spin = ev[E_SPIN, b] if w.lone[q] > 0.0 else 0.0
        vx, vy, beta = _even_vector(r, px, py, nx, ny, w.delta[q], spin, terms)
        cs, sn = fp.cos, fp.sin
        wx, wy = cs * vx - sn * vy, sn * vx + cs * vy
        mx, my = cs * nx - sn * ny, sn * nx + cs * ny
        rx, ry = ux[i, q], uy[i, q]
        rho_n = rx * mx + ry * my
        vx = wx + rx - beta * rho_n * mx
        vy = wy + ry - beta * rho_n * my
        w.vx[q], w.vy[q] = vx, vy
        w.gx[q], w.gy[q] = vx, vy


@inline
def _guard_pairs(i: int, ub0: Any, th: Arr, ev: Arr, w: EvenLanes) -> float:
    """The pairs robot i's guard works through, in every swarm: the unit vector to each
    neighbour ``w.ux, w.uy`` and its closing limit ``w.limit`` where the pair is kept
    (``w.keep``), else 0 and ``inf`` (a pair that changes nothing); for steered robots
    ``w.ahead`` (e.u) and ``w.turn`` (the distance when it turns away). The pairs skipped are
    those that cannot bind: farther than the clearance and, turning, still farther than it,
    with a closing limit above the fastest the robot's command can be (``w.fast``). Returns
    how many pairs are kept in all the swarms (0: the guard changes nothing)."""
    n, mm = w.S.shape
    for q in range(mm):
        b = ub0 + np.uint64(q)
        w.ex[q], w.ey[q] = w.hx[i, q], w.hy[i, q]
        speed = math.sqrt(w.vx[q] * w.vx[q] + w.vy[q] * w.vy[q])
        w.fast[q] = max(ev[E_VGAIN, b] * speed, ev[E_CRAWL, b])
    kept = 0.0
    for j in range(n):
        for q in range(mm):
            b = ub0 + np.uint64(q)
            clear, contact, rate, brake = (ev[E_CLEARANCE, b], ev[E_CONTACT, b],
                                           ev[E_RATE, b], ev[E_BRAKE, b])  # fmt: skip
            R, fast = ev[E_TURN, b], w.fast[q]
            d = w.d[j, q]
            reach = max(clear, contact)  # (the turned distance is > d - R)
            far = (d - R - reach > 0.0) & (_closing_speed(d - R, reach, rate, brake) > fast)
            keep = (w.sensed[j, q] > 0.0) & (not far) & (d > 0.0)
            inv = 1.0 / d if d > 0.0 else 0.0  # (a neighbour at the very position: no
            ux, uy = w.ox[j, q] * inv, w.oy[j, q] * inv  # direction, not kept)
            ahead = w.ex[q] * ux + w.ey[q] * uy
            across = math.sqrt(max(1.0 - ahead * ahead, 0.0)) if ahead > 0.0 else 1.0
            turn = math.sqrt(d * d + 2.0 * d * across * R + R * R) - R
            steered = ev[E_STEERED, b] > 0.0
            limit = _closing_speed(turn if steered else d, contact if steered else clear, rate,
                                   brake)  # fmt: skip
            w.ux[j, q] = ux if keep else 0.0
            w.uy[j, q] = uy if keep else 0.0
            w.limit[j, q] = limit if keep else np.inf
            w.ahead[j, q], w.turn[j, q] = ahead, turn
            w.keep[j, q] = 1.0 if keep else 0.0
            kept += 1.0 if keep else 0.0
    return kept


@inline
def _remove_closing(ub0: Any, ev: Arr, w: EvenLanes) -> None:
    """The excess closing component on each kept pair removed from ``w.gx, w.gy`` (summed
    over the pairs, from the pass's start), a few passes (until no lane has any)."""
    n, mm = w.S.shape
    gx, gy, gx0, gy0 = w.gx, w.gy, w.gx0, w.gy0
    for _ in range(PASSES):
        gx0[:] = gx
        gy0[:] = gy
        again = 0.0
        for j in range(n):
            for q in range(mm):
                g = ev[E_VGAIN, ub0 + np.uint64(q)]
                ux, uy = w.ux[j, q], w.uy[j, q]
                excess = max(g * (gx0[q] * ux + gy0[q] * uy) - w.limit[j, q], 0.0)
                gx[q] += -(excess / g) * ux
                gy[q] += -(excess / g) * uy
                again += excess
        if again == 0.0:
            break


@inline
def _steer(ub0: Any, ev: Arr, w: EvenLanes) -> None:
    """The steered robots' part of the guard on ``w.gx, w.gy`` (lanes of swarms whose robots
    turn on their heading; the others keep theirs). A car inside the clearance facing a
    neighbour (well in front, or a little to the side where the field drives it at the
    neighbour) turns away at crawl along the perpendicular on its heading's side, where that
    turn does not touch (the worst threat's; of equal ones the last, as the reference); then
    one scale, the tightest over the neighbours ahead (the escape's own excepted); a car that
    may not move on (nose to nose) backs up straight at crawl, where it has a reverse gear and
    nobody stands within the clearance behind it."""
    n, mm = w.S.shape
    worst, speed, back, behind, scale = w.worst, w.speed, w.back, w.behind, w.scale
    worst[:] = 0.0
    for j in range(n):  # the threats, the worst and its escape
        for q in range(mm):
            b = ub0 + np.uint64(q)
            kept = (w.keep[j, q] > 0.0) & (ev[E_STEERED, b] > 0.0)
            ahead, turn, ux, uy = w.ahead[j, q], w.turn[j, q], w.ux[j, q], w.uy[j, q]
            at = w.vx[q] * ux + w.vy[q] * uy > 0.0
            front = (ahead > AHEAD) | ((ahead > 0.0) & at)
            near = (turn < ev[E_CLEARANCE, b]) & (turn > ev[E_TOUCH, b]) & (ev[E_TURN, b] > 0.0)
            threat = ahead if kept & front & near else 0.0
            w.threat[j, q] = threat
            top = (threat > 0.0) & (threat >= worst[q])
            w.sx[q] = w.ex[q] - ahead * ux if top else w.sx[q]
            w.sy[q] = w.ey[q] - ahead * uy if top else w.sy[q]
            worst[q] = max(worst[q], threat)
    for q in range(mm):
        b = ub0 + np.uint64(q)
        sx, sy = w.sx[q], w.sy[q]
        size = max(math.sqrt(sx * sx + sy * sy), 1e-12)
        to = ev[E_CRAWL, b] / ev[E_VGAIN, b]
        escaping = worst[q] > 0.0
        gx = to * (sx / size) if escaping else w.gx[q]
        gy = to * (sy / size) if escaping else w.gy[q]
        w.gx[q], w.gy[q] = gx, gy
        speed[q] = ev[E_VGAIN, b] * math.sqrt(gx * gx + gy * gy)
    back[:] = 0.0
    behind[:] = 0.0
    scale[:] = 1.0
    for j in range(n):  # backing up, a neighbour behind, and the scale (but backing up)
        for q in range(mm):
            b = ub0 + np.uint64(q)
            kept = (w.keep[j, q] > 0.0) & (ev[E_STEERED, b] > 0.0)
            ahead, limit, threat = w.ahead[j, q], w.limit[j, q], w.threat[j, q]
            closing = speed[q] * ahead
            stuck = (ev[E_BACK, b] > 0.0) & (ahead > 0.0) & (closing > 0.0) & (limit <= 0.0) & (
                worst[q] == 0.0)
            back[q] = max(back[q], 1.0 if kept & stuck else 0.0)
            close = (ahead <= 0.0) & (w.d[j, q] < ev[E_CLEARANCE, b])
            behind[q] = max(behind[q], 1.0 if kept & close else 0.0)
            share = max(limit, 0.0) / closing if (closing > limit) & (closing > 0.0) else 1.0
            least = 1.0 if (threat > 0.0) & (threat == worst[q]) else share
            scale[q] = min(scale[q], max(least, FLOOR)) if kept else scale[q]
    for q in range(mm):
        b = ub0 + np.uint64(q)
        reversing = (back[q] > 0.0) & (behind[q] == 0.0)
        to = ev[E_CRAWL, b] / ev[E_VGAIN, b]
        gx = -to * w.ex[q] if reversing else w.gx[q]
        gy = -to * w.ey[q] if reversing else w.gy[q]
        k = 1.0 if reversing else scale[q]
        w.gx[q], w.gy[q] = gx * k, gy * k


@block
def even_lanes(ub0: Any, s: Any, pk: Arr, ev: Arr, closed: bool, ux: Arr, uy: Arr,
               w: EvenLanes) -> None:
    """Columns q of ``ux, uy`` ``[n, mm]``: the repulsion of swarms ``ub0 + q`` in, their
    even-mode commands out (every robot active; the module docstring), with ``w`` of
    :func:`even_lanes_work` (m = its rows' length)."""
    n, mm = ux.shape
    rows = FieldRows(w.delta, w.lone, w.vx, w.vy, w.gx, w.gy)
    _arc_coordinates(ub0, s, pk, ev, w)
    steered = False
    for q in range(mm):
        steered = steered or ev[E_STEERED, ub0 + np.uint64(q)] > 0.0
    for i in range(n):
        _offsets(i, ub0, s.x, s.y, ev, w)
        _window(i, ub0, ev, closed, w)
        _field(i, ub0, pk, ev, ux, uy, w.fx, w.fy, rows)
        if _guard_pairs(i, ub0, s.th, ev, w) > 0.0:
            _remove_closing(ub0, ev, w)
            if steered:
                _steer(ub0, ev, w)
        for q in range(mm):
            ux[i, q], uy[i, q] = w.gx[q], w.gy[q]
