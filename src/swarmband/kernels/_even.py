"""The even-spacing mode compiled for batched swarms: every robot's even-mode command in one
swarm (column b of ``[n, B]`` state columns), from its repulsion.

The reference is :func:`swarmband.sim.spacing.even_commands` with every robot active, exact
positions heard at once and one formation per swarm: each robot's arc coordinate
(:func:`~swarmband.fields.even.arc_coordinate`, with :mod:`._elliptic`'s integral), its
sensing pairs within the listening range in the reference's order (robot i, then j
ascending), the spacing correction (:mod:`.spacing`'s kernel), the field of the lifted term
:func:`~swarmband.fields.even.even_vector` with the repulsion's radial part removed in the
band, and the contact guard (:func:`~swarmband.fields.guard.contact_guard` worked through
every pair: its prefilter only skips pairs that cannot bind) with the lifted
:func:`~swarmband.fields.guard.closing_speed`.

The packed even terms ``ev`` are ``[N_EVEN, B]`` (:func:`pack_even`). The pair search and
the guard are calls (:func:`~._jit.block`), not inlined: inlined into a caller with loops
of its own they crashed a test harness under Numba 0.68 (the same code ran clean in pure
Python with every index checked).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from swarmband.fields.even import EvenTerms, even_vector
from swarmband.fields.guard import AHEAD, FLOOR, PASSES, closing_speed
from swarmband.kernels._core import formation_params
from swarmband.kernels._dense import radius_band, within
from swarmband.kernels._elliptic import arc_length
from swarmband.kernels._jit import block
from swarmband.kernels._lift import lift
from swarmband.kernels.spacing import correction_rows

Arr = Any

# The rows of the packed even terms (one column per swarm).
E_GAMMA, E_DR_IN, E_DR_OUT, E_P, E_CAP, E_WALL, E_RANGE = 0, 1, 2, 3, 4, 5, 6
E_SPIN, E_GAIN, E_CENTRING, E_CIRCULATION, E_REVERSE, E_APPROACH = 7, 8, 9, 10, 11, 12
E_CLEARANCE, E_CONTACT, E_TOUCH, E_RATE, E_CRAWL = 13, 14, 15, 16, 17
E_VGAIN, E_BRAKE, E_STEERED, E_TURN, E_BACK = 18, 19, 20, 21, 22
N_EVEN = 23

_even_vector = lift(even_vector)
_closing_speed = lift(closing_speed)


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


@block
def _pairs(b: Any, x: Arr, y: Arr, P: float, rng: float, closed: bool, w: EvenWork) -> int:
    """The sensing pairs of swarm b within ``rng`` (robot i then j ascending, as the
    reference's mask, ``hypot <= rng``), from the arc coordinates ``w.S``, into ``w``:
    ``pi, pj``, the arc offsets ``pd``, ``tie`` (j > i) and the distances ``dist``;
    ``start`` ``[n + 1]`` where each robot's pairs begin. Returns their count."""
    # (the arrays out of the tuple once: read from it inside the loops, each read took a
    # reference count)
    S, pi, pj, pd, tie, dist, start = w.S, w.pi, w.pj, w.pd, w.tie, w.dist, w.start
    n = S.shape[0]
    k = 0
    lo2, hi2 = radius_band(rng)
    for i in range(n):
        start[i] = k
        for j in range(n):
            dx = x[i, b] - x[j, b]
            dy = y[i, b] - y[j, b]
            d2 = dx * dx + dy * dy
            if j != i and within(dx, dy, d2, lo2, hi2, rng):
                d = S[j] - S[i]
                if closed:  # np.mod(d + P / 2, P) - P / 2, for |d| < P
                    d = d + 0.5 * P
                    d = d - P if d >= P else (d + P if d < 0.0 else d)
                    d = d - 0.5 * P
                pi[k], pj[k] = i, j
                pd[k] = d
                tie[k] = j > i
                dist[k] = math.sqrt(d2)
                k += 1
    start[n] = k
    return k


@block
def _guard(b: Any, x: Arr, y: Arr, th: Arr, ev: Arr, w: EvenWork) -> None:
    """The contact guard of swarm b's robots on ``w.G`` ``[n, 2]`` (from the unguarded field
    ``w.V``), over the pairs of :func:`_pairs`; ``w.U [K, 2]``, ``w.A [K]``, ``w.E [K, 4]``
    are work space (unit vectors, closing limits, ``(ahead, d_turn, d, threat)``)."""
    pj, dist, start, V, G, U, A, E = w.pj, w.dist, w.start, w.V, w.G, w.U, w.A, w.E
    clear, contact, touch = ev[E_CLEARANCE, b], ev[E_CONTACT, b], ev[E_TOUCH, b]
    rate, crawl, g, brake = ev[E_RATE, b], ev[E_CRAWL, b], ev[E_VGAIN, b], ev[E_BRAKE, b]
    steered, R, back_speed = ev[E_STEERED, b] > 0.0, ev[E_TURN, b], ev[E_BACK, b]
    for i in range(G.shape[0]):
        ex, ey = math.cos(th[i, b]), math.sin(th[i, b])
        # The pairs at a distance (a neighbour at the very position gives no direction),
        # except those that cannot bind: farther than the clearance, and, turning, still
        # farther than it, with a closing limit above the fastest the robot's command can
        # be (the passes only shorten it; an escape or a backing-up sets it to crawl).
        fast = max(g * math.hypot(V[i, 0], V[i, 1]), crawl)
        k0 = start[i]
        k1 = k0
        for k in range(start[i], start[i + 1]):
            d = dist[k]
            gap = d - R - max(clear, contact)  # the turned distance is > d - R
            if gap > 0.0 and _closing_speed(d - R, max(clear, contact), rate, brake) > fast:
                continue
            if d > 0.0:
                ox = x[pj[k], b] - x[i, b]
                oy = y[pj[k], b] - y[i, b]
                ux, uy = ox / d, oy / d
                U[k1, 0], U[k1, 1] = ux, uy
                if steered:
                    ahead = ex * ux + ey * uy
                    across = math.sqrt(max(1.0 - ahead * ahead, 0.0)) if ahead > 0.0 else 1.0
                    turn = math.sqrt(d * d + 2.0 * d * across * R + R * R) - R
                    A[k1] = _closing_speed(turn, contact, rate, brake)
                    E[k1, 0], E[k1, 1] = ahead, turn
                else:
                    A[k1] = _closing_speed(d, clear, rate, brake)
                E[k1, 2] = d
                k1 += 1
        # The excess closing component, removed pair by pair (summed), a few passes.
        for _ in range(PASSES):
            vx, vy = G[i, 0], G[i, 1]
            again = False
            for k in range(k0, k1):
                excess = max(g * (vx * U[k, 0] + vy * U[k, 1]) - A[k], 0.0)
                if excess > 0.0:
                    again = True
                    G[i, 0] += -(excess / g) * U[k, 0]
                    G[i, 1] += -(excess / g) * U[k, 1]
            if not again:
                break
        if not steered or k1 == k0:
            continue
        # A car inside the clearance facing a neighbour (well in front, or a little to the
        # side where the field drives it at the neighbour) turns away at crawl along the
        # perpendicular on its heading's side, where that turn does not touch.
        worst = 0.0
        for k in range(k0, k1):
            ahead, turn = E[k, 0], E[k, 1]
            at = V[i, 0] * U[k, 0] + V[i, 1] * U[k, 1] > 0.0
            front = ahead > AHEAD or (ahead > 0.0 and at)
            threat = ahead if (turn < clear and front and R > 0.0 and turn > touch) else 0.0
            E[k, 3] = threat
            worst = max(worst, threat)
        escaping = False
        for k in range(k0, k1):
            if E[k, 3] > 0.0 and E[k, 3] == worst:
                ahead = E[k, 0]
                sx, sy = ex - ahead * U[k, 0], ey - ahead * U[k, 1]
                size = max(math.hypot(sx, sy), 1e-12)
                G[i, 0], G[i, 1] = crawl / g * (sx / size), crawl / g * (sy / size)
                escaping = True
        # Then one scale, the tightest over the neighbours ahead (the escape's own excepted);
        # a car that may not move on (nose to nose) backs up straight at crawl, where it has
        # a reverse gear and nobody stands within the clearance behind it.
        speed = g * math.hypot(G[i, 0], G[i, 1])
        back = False
        behind = False
        for k in range(k0, k1):
            closing = speed * E[k, 0]
            if back_speed > 0.0 and E[k, 0] > 0.0 and closing > 0.0 and A[k] <= 0.0:
                back = back or not escaping
            behind = behind or (E[k, 0] <= 0.0 and E[k, 2] < clear)
        back = back and not behind
        scale = 1.0
        for k in range(k0, k1):
            closing = speed * E[k, 0]
            share = max(A[k], 0.0) / closing if closing > A[k] and closing > 0.0 else 1.0
            keep = 1.0 if ((E[k, 3] > 0.0 and E[k, 3] == worst) or back) else share
            scale = min(scale, max(keep, FLOOR))
        if back:
            G[i, 0], G[i, 1] = -(crawl / g) * ex, -(crawl / g) * ey
        G[i, 0] *= scale
        G[i, 1] *= scale


class EvenWork(NamedTuple):
    """Work space of :func:`even_command` for swarms of n robots (``K = n (n - 1)``; built
    where it is used: a tuple of arrays returned by a compiled call lost its arrays' references
    under Numba 0.6x)."""

    S: Arr  # [n] arc coordinates
    F: Arr  # [n, 2] formation-frame positions
    pi: Arr  # [K] the pairs' robots
    pj: Arr  # [K] their neighbours
    pd: Arr  # [K] arc offsets
    tie: Arr  # [K]
    start: Arr  # [n + 1]
    cap: Arr  # [n]
    wa: Arr  # [n]
    wb: Arr  # [n]
    delta: Arr  # [n]
    lone: Arr  # [n]
    dist: Arr  # [K] the pairs' distances
    rowA: Arr  # [n, m] the correction's rows ahead
    rowB: Arr  # [n, m] and behind
    na: Arr  # [n] their counts
    nb: Arr  # [n]
    V: Arr  # [n, 2] the unguarded field
    G: Arr  # [n, 2] the guarded one
    U: Arr  # [K, 2]
    A: Arr  # [K]
    E: Arr  # [K, 4]


@block
def even_command(b: Any, q: int, s: Any, pk: Arr, ev: Arr, m: int, closed: bool, ux: Arr,
                 uy: Arr, w: EvenWork) -> None:
    """Column q of ``ux, uy`` ``[n, m]``: swarm b's repulsion in, its even-mode command out
    (every robot active; the module docstring). A call (:func:`~._jit.block`), not inlined."""
    x, y, th = s.x, s.y, s.th
    n = ux.shape[0]
    fp = formation_params(pk, b)
    g, R, P = ev[E_GAMMA, b], fp.R_star, ev[E_P, b]
    cs, sn = fp.cos, fp.sin
    # Each robot's formation-frame position and arc coordinate (fields.even.arc_coordinate).
    for i in range(n):
        dx = x[i, b] - fp.cx
        dy = y[i, b] - fp.cy
        fx = cs * dx + sn * dy
        fy = -sn * dx + cs * dy
        w.F[i, 0], w.F[i, 1] = fx, fy
        arc = arc_length(math.atan2(fy / g, fx) % (2.0 * math.pi), R, g * R)
        w.S[i] = arc - P if arc > 0.5 * P else arc
    K = _pairs(b, x, y, P, ev[E_RANGE, b], closed, w)
    wall = ev[E_WALL, b]
    for i in range(n):
        w.cap[i] = min(ev[E_CAP, b], 0.5 * P)
        if not closed:
            w.wa[i] = wall - w.S[i]
            w.wb[i] = wall + w.S[i]
    correction_rows(n, w.pi[:K], w.pd[:K], w.tie[:K], m, w.cap, w.wa, w.wb, not closed, w.rowA,
                    w.rowB, w.na, w.nb, w.delta, w.lone)  # fmt: skip
    terms = EvenTerms(fp.alpha_in, fp.r_in, fp.alpha_out, fp.r_out, R, ev[E_DR_IN, b],
                      ev[E_DR_OUT, b], fp.alpha_perp_in, fp.alpha_perp_out, ev[E_GAIN, b],
                      ev[E_CENTRING, b], ev[E_CIRCULATION, b], ev[E_REVERSE, b],
                      ev[E_APPROACH, b])  # fmt: skip
    spin = ev[E_SPIN, b]
    for i in range(n):
        fx, fy = w.F[i, 0], w.F[i, 1]
        r = math.hypot(fx, fy / g)
        # the outward normal unit(x, y / gamma^2), as fields.frame.unit
        ax, ay = fx, fy / (g * g)
        big = max(abs(ax), abs(ay))
        nx = ny = 0.0
        if big > 0.0:
            ax, ay = ax / big, ay / big
            size = math.hypot(ax, ay)
            nx, ny = ax / size, ay / size
        vx, vy, beta = _even_vector(r, fx, fy, nx, ny, w.delta[i],
                                    spin if w.lone[i] else 0.0, terms)  # fmt: skip
        wx, wy = cs * vx - sn * vy, sn * vx + cs * vy
        mx, my = cs * nx - sn * ny, sn * nx + cs * ny
        rx, ry = ux[i, q], uy[i, q]
        rho_n = rx * mx + ry * my
        w.V[i, 0] = wx + rx - beta * rho_n * mx
        w.V[i, 1] = wy + ry - beta * rho_n * my
        w.G[i, 0], w.G[i, 1] = w.V[i, 0], w.V[i, 1]
    _guard(b, x, y, th, ev, w)
    for i in range(n):
        ux[i, q], uy[i, q] = w.G[i, 0], w.G[i, 1]
