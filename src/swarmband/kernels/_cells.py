"""The uniform-grid cell list and the fused step of a large swarm.

Grid: rows of height ``cs`` (the sensing radius, slightly enlarged so that two robots exactly
one radius apart can never fall two rows apart through rounding), and within a row the
cells of width ``cs`` split into ``k`` bins of width ``cs / k`` along x; one border row and
one border cell (k bins) on every side. A robot's key is ``row * nfx + bin``. A position is
clamped into the interior, which keeps "two robots within ``cs`` are at most one row and k
bins apart" (clamping is 1-Lipschitz), so a grid stays correct however far robots wander; it
is only rebuilt when that makes it slow.

Bands: every step each robot's position is also written into the *bands* of its own row and
of the rows above and below it (a counting sort of 3n entries by (band, bin)). The robots a
robot can sense all lie in its own row's band within k bins of its own, which is then ONE
contiguous range of the band array: the step reads it straight, with no gathering, copying
or short loops over cells. (Measured alternatives: a compacted pair list, and a per-cell tile
copied from the 3 x 3 cells, both spent more in scalar setup than in the pair work itself.)

The step works on blocks of consecutive robots, one block per task of the thread pool: (a)
the formation terms, vectorised; (b) for each robot its band range, every candidate weighed
in a vectorised loop and kept by a 0/1 mask (``small < d^2 <= cut``, and inside the range),
the few pairs at the sensing radius redone exactly (and robots at the very same point pushed
apart by the tie-break of E23: every robot meets its own entry once, so only a second zero
offset costs anything); (c) integration, the new keys and the
block's bounding box.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba import prange, types
from numba.extending import overload

from swarmband.kernels._core import (
    formation_params,
    formation_velocity,
    holonomic,
    pair_factor,
    unicycle,
    vehicle_params,
)
from swarmband.kernels._dense import (
    avoid_of,
    coincident_term,
    exact_term,
    is_rare,
    sense_params,
    small_d2,
)
from swarmband.kernels._jit import FASTMATH, block, c, inline, kernel, parallel_kernel
from swarmband.kernels._pack import MODEL_HOLONOMIC

Arr = Any

BLOCK = 256  # robots per task
SLACK = 8  # readable elements past the end of the band arrays (a scan reads up to 7 more)


def lanes(like: Any) -> int:
    """What a band range is read to a multiple of: the vector width, 4 in float64, 8 in
    float32 (the four-robot float32 loop keeps 8)."""
    return 4


@overload(lanes, inline="always")
def _lanes_impl(like: Any) -> Any:
    width = 8 if isinstance(like, types.Float) and like.bitwidth == 32 else 4

    def impl(like: Any) -> Any:
        return width

    return impl


@inline
def _round_up(m: int, width: int) -> int:
    """m rounded up to a multiple of width."""
    return (m + width - 1) // width * width


@inline
def key_of(x: Any, y: Any, x0: float, y0: float, inv_h: float, inv_w: float, ncy: int,
           nfx: int, k: int) -> int:
    """The (clamped, interior) key ``row * nfx + bin`` of a position, computed in float64.

    Any input, NaN included, lands in the interior (no index can leave the grid's arrays).
    """
    fr = np.floor((np.float64(y) - y0) * inv_h)
    fb = np.floor((np.float64(x) - x0) * inv_w)
    fr = fr if fr >= 1.0 else 1.0
    fb = fb if fb >= k else np.float64(k)
    fr = fr if fr <= ncy - 2 else np.float64(ncy - 2)
    fb = fb if fb <= nfx - k - 1 else np.float64(nfx - k - 1)
    return int(fr) * nfx + int(fb)


@inline
def _compute_keys(x: Arr, y: Arr, x0: float, y0: float, inv_h: float, inv_w: float, ncy: int,
                 nfx: int, k: int, key: Arr) -> None:
    """``key[i]`` = the grid key of robot i."""
    for i in prange(x.shape[0]):
        key[i] = key_of(x[i], y[i], x0, y0, inv_h, inv_w, ncy, nfx, k)


@inline
def _bounding_box(x: Arr, y: Arr) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` of the positions, in float64."""
    xmin = np.inf
    xmax = -np.inf
    ymin = np.inf
    ymax = -np.inf
    for i in prange(x.shape[0]):
        xi = np.float64(x[i])
        yi = np.float64(y[i])
        xmin = min(xmin, xi)
        xmax = max(xmax, xi)
        ymin = min(ymin, yi)
        ymax = max(ymax, yi)
    return xmin, xmax, ymin, ymax


@inline
def _histogram(key: Arr, nfx: int, bands: bool, counts: Arr) -> None:
    """``counts[t, q]``: entries of chunk t (of ``counts.shape[0]``) with key q.

    With ``bands`` every robot counts in its own row's band and in the bands of the rows
    above and below (keys ``key - nfx, key, key + nfx``), else once at its key.
    """
    n = key.shape[0]
    nchunk = counts.shape[0]
    for t in prange(nchunk):
        counts[t, :] = 0
        for i in range(t * n // nchunk, (t + 1) * n // nchunk):
            q = key[i]
            if bands:
                counts[t, q - nfx] += 1
                counts[t, q] += 1
                counts[t, q + nfx] += 1
            else:
                counts[t, q] += 1


@inline
def _offsets(counts: Arr, start: Arr) -> None:
    """Counts -> each chunk's first slot for each key (in place); ``start[q]`` = first slot
    of key q, ``start[-1]`` = the total. Chunk-major within a key, so the sort is stable.

    Two passes over key segments (one per thread), then a scan of the segment totals. The
    scans of one and two chunks (one and two threads) are written out over row views: the
    general form, an inner loop over the chunks of each key, ran at 15-20 ns per key on the
    Xeon machine, these at 2-4.
    """
    nchunk = counts.shape[0]
    nkey = counts.shape[1]
    nseg = nchunk
    totals = np.zeros(nseg + 1, dtype=np.int64)
    for g in prange(nseg):
        q0 = g * nkey // nseg
        q1 = (g + 1) * nkey // nseg
        s = 0
        for t in range(nchunk):
            row = counts[t, q0:q1]
            for q in range(q1 - q0):
                s += row[q]
        totals[g + 1] = s
    for g in range(nseg):
        totals[g + 1] += totals[g]
    for g in prange(nseg):
        total = totals[g]
        q0 = g * nkey // nseg
        q1 = (g + 1) * nkey // nseg
        seg = start[q0:q1]
        if nchunk == 1:
            row = counts[0, q0:q1]
            for q in range(q1 - q0):
                cnt = row[q]
                seg[q] = total
                row[q] = total
                total += cnt
        elif nchunk == 2:
            r0 = counts[0, q0:q1]
            r1 = counts[1, q0:q1]
            for q in range(q1 - q0):
                k0 = r0[q]
                k1 = r1[q]
                seg[q] = total
                r0[q] = total
                r1[q] = total + k0
                total += k0 + k1
        else:
            for q in range(q1 - q0):
                seg[q] = total
                for t in range(nchunk):
                    cnt = counts[t, q0 + q]
                    counts[t, q0 + q] = total
                    total += cnt
    start[nkey] = totals[nseg]


@inline
def _scatter_bands(key: Arr, nfx: int, slots: Arr, x: Arr, y: Arr, bx: Arr, by: Arr) -> None:
    """Write every robot's position into the 3 bands it belongs to (``slots`` consumed)."""
    n = key.shape[0]
    nchunk = slots.shape[0]
    for t in prange(nchunk):
        for i in range(t * n // nchunk, (t + 1) * n // nchunk):
            q = key[i]
            xi = x[i]
            yi = y[i]
            for r in range(3):
                qq = q + (r - 1) * nfx
                d = slots[t, qq]
                slots[t, qq] = d + 1
                bx[d] = xi
                by[d] = yi


@inline
def _scatter_state(key: Arr, slots: Arr, x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr,
                  sx: Arr, sy: Arr, sth: Arr, sv: Arr, sids: Arr, skey: Arr) -> None:
    """Move every robot to its slot in key order (``slots`` from :func:`offsets`)."""
    n = key.shape[0]
    nchunk = slots.shape[0]
    for t in prange(nchunk):
        for i in range(t * n // nchunk, (t + 1) * n // nchunk):
            q = key[i]
            d = slots[t, q]
            slots[t, q] = d + 1
            sx[d] = x[i]
            sy[d] = y[i]
            sth[d] = th[i]
            sv[d] = v[i]
            sids[d] = ids[i]
            skey[d] = q


def _band_sum_py(xi: Any, yi: Any, bx: Arr, by: Arr, a: int, cnt: int, lo: Any, hi: Any,
                 small: Any, ap: Any) -> tuple[Any, Any, Any]:
    """The repulsion on one robot from the band entries ``a .. a + cnt``, masked.

    The loop runs to a multiple of the vector width (:func:`lanes`; reading up to 7 entries
    past the range, masked out, and never past the array: ``a + cnt`` is at most the band
    total, and the arrays have :data:`SLACK` entries more): a vector loop with no scalar
    remainder (float64 ranges were read to a multiple of 8 before: 3-4 % more time for the
    two extra entries per robot). Every entry is weighed and kept by a 0/1 factor; returns
    the sum and how many entries need :func:`exact_term` (as a float). The masks and counters
    are of the position's float type (an int64 index compare in a float32 loop costs a third
    of its speed).

    The entries are read through views taken once (``px = bx[a:a + m]``) and indexed by the
    loop counter: written ``bx[a + q]`` with ``a`` from the int32 offsets, Numba's
    negative-index wraparound hides from LLVM that the addresses are consecutive, and it
    emits gathers (``vgatherqpd``: 3.3 ns per element on the Xeon machine, against 0.9 ns
    for contiguous loads).
    """
    zero = c(0.0, xi)
    one = c(1.0, xi)
    ax = zero
    ay = zero
    rare = zero
    cf = c(cnt, xi)
    qf = zero
    m = _round_up(cnt, lanes(xi))
    px = bx[a:a + m]
    py = by[a:a + m]
    for q in range(m):
        dx = xi - px[q]
        dy = yi - py[q]
        d2 = dx * dx + dy * dy
        inside = qf < cf
        ok = (d2 <= lo) & (d2 > small) & inside
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (one if ok else zero)
        ax += f * dx
        ay += f * dy
        qf += one
    return ax, ay, rare


_band_sum = inline(_band_sum_py)
_band_sum_call = numba.njit(error_model="numpy", fastmath=FASTMATH)(_band_sum_py)
""":func:`_band_sum` as a function of its own (called, not inlined into the caller's IR):
the fallback of the joint loops, which keeps their rare path from doubling the compile time."""


@inline
def _fits(bx: Arr, a: int, m: int) -> bool:
    """Whether ``m`` entries from ``a`` lie inside the band array (a joint loop over several
    robots' ranges reads each to the longest one's length, which near the array's end can be
    more than the slack allows: the caller then sums the robots one by one)."""
    return bool(a + m <= bx.shape[0])


@inline
def _band_sum2(x0: Any, y0: Any, a0: int, c0: int, x1: Any, y1: Any, a1: int, c1: int,
               bx: Arr, by: Arr, lo: Any, hi: Any, small: Any,
               ap: Any) -> tuple[Any, Any, Any, Any, Any]:
    """:func:`_band_sum` for two robots in one loop (two independent dependency chains:
    the sum over ~20 candidates is latency-bound when done for one robot at a time)."""
    m = _round_up(max(c0, c1), lanes(x0))
    if not (_fits(bx, a0, m) and _fits(bx, a1, m)):
        r0 = _band_sum_call(x0, y0, bx, by, a0, c0, lo, hi, small, ap)
        r1 = _band_sum_call(x1, y1, bx, by, a1, c1, lo, hi, small, ap)
        return r0[0], r0[1], r1[0], r1[1], r0[2] + r1[2]
    zero = c(0.0, x0)
    one = c(1.0, x0)
    ax0 = zero
    ay0 = zero
    ax1 = zero
    ay1 = zero
    rare = zero
    c0f = c(c0, x0)
    c1f = c(c1, x0)
    qf = zero
    p0x = bx[a0:a0 + m]
    p0y = by[a0:a0 + m]
    p1x = bx[a1:a1 + m]
    p1y = by[a1:a1 + m]
    for q in range(m):
        dx = x0 - p0x[q]
        dy = y0 - p0y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c0f
        ok = (d2 <= lo) & (d2 > small) & inside
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (one if ok else zero)
        ax0 += f * dx
        ay0 += f * dy
        ex = x1 - p1x[q]
        ey = y1 - p1y[q]
        e2 = ex * ex + ey * ey
        inside1 = qf < c1f
        ok1 = (e2 <= lo) & (e2 > small) & inside1
        rare += one if is_rare(e2, lo, hi, small) & inside1 else zero
        g = pair_factor(max(e2, small), ap) * (one if ok1 else zero)
        ax1 += g * ex
        ay1 += g * ey
        qf += one
    return ax0, ay0, ax1, ay1, rare


@inline
def _band_sum4(x0: Any, y0: Any, a0: int, c0: int, x1: Any, y1: Any, a1: int, c1: int,
               x2: Any, y2: Any, a2: int, c2: int, x3: Any, y3: Any, a3: int, c3: int,
               bx: Arr, by: Arr, lo: Any, hi: Any, small: Any,
               ap: Any) -> tuple[Any, ...]:
    """:func:`_band_sum` for four robots in one loop (used for float32, whose 8-lane vectors
    leave registers for four chains; float64 spills with four)."""
    m = _round_up(max(max(c0, c1), max(c2, c3)), 8)
    if not (_fits(bx, a0, m) and _fits(bx, a1, m) and _fits(bx, a2, m) and _fits(bx, a3, m)):
        r0 = _band_sum_call(x0, y0, bx, by, a0, c0, lo, hi, small, ap)
        r1 = _band_sum_call(x1, y1, bx, by, a1, c1, lo, hi, small, ap)
        r2 = _band_sum_call(x2, y2, bx, by, a2, c2, lo, hi, small, ap)
        r3 = _band_sum_call(x3, y3, bx, by, a3, c3, lo, hi, small, ap)
        return (r0[0], r0[1], r1[0], r1[1], r2[0], r2[1], r3[0], r3[1],
                r0[2] + r1[2] + r2[2] + r3[2])
    zero = c(0.0, x0)
    one = c(1.0, x0)
    ax0 = ay0 = ax1 = ay1 = ax2 = ay2 = ax3 = ay3 = zero
    rare = zero
    c0f = c(c0, x0)
    c1f = c(c1, x0)
    c2f = c(c2, x0)
    c3f = c(c3, x0)
    qf = zero
    p0x = bx[a0:a0 + m]
    p0y = by[a0:a0 + m]
    p1x = bx[a1:a1 + m]
    p1y = by[a1:a1 + m]
    p2x = bx[a2:a2 + m]
    p2y = by[a2:a2 + m]
    p3x = bx[a3:a3 + m]
    p3y = by[a3:a3 + m]
    for q in range(m):
        dx = x0 - p0x[q]
        dy = y0 - p0y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c0f
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (
            one if (d2 <= lo) & (d2 > small) & inside else zero)
        ax0 += f * dx
        ay0 += f * dy
        dx = x1 - p1x[q]
        dy = y1 - p1y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c1f
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (
            one if (d2 <= lo) & (d2 > small) & inside else zero)
        ax1 += f * dx
        ay1 += f * dy
        dx = x2 - p2x[q]
        dy = y2 - p2y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c2f
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (
            one if (d2 <= lo) & (d2 > small) & inside else zero)
        ax2 += f * dx
        ay2 += f * dy
        dx = x3 - p3x[q]
        dy = y3 - p3y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c3f
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (
            one if (d2 <= lo) & (d2 > small) & inside else zero)
        ax3 += f * dx
        ay3 += f * dy
        qf += one
    return ax0, ay0, ax1, ay1, ax2, ay2, ax3, ay3, rare


@block  # (called, not inlined: it runs for rare pairs only, and Numba's IR inlining of it
# at its four sites took a third of the step's compile time)
def _rare_terms(s: int, x: Arr, y: Arr, bx: Arr, by: Arr, a: int, cnt: int, lo: Any, hi: Any,
                small: Any, sp: Any, ids: Arr, tie: Arr) -> tuple[Any, Any]:
    """The exact terms of the entries of robot s's range that :func:`is_rare` flags.

    Entries at a zero offset are the robot itself and any robot at its very position; where
    there are more than one, :func:`_coincident_terms` adds the tie-break of E23. (Views of
    the range, indexed by the loop counter, as in :func:`_band_sum`.)
    """
    xi = x[s]
    yi = y[s]
    zero = c(0.0, xi)
    ax = zero
    ay = zero
    same = 0
    px = bx[a:a + cnt]
    py = by[a:a + cnt]
    for j in range(cnt):
        dx = xi - px[j]
        dy = yi - py[j]
        if is_rare(dx * dx + dy * dy, lo, hi, small):
            if (dx == zero) & (dy == zero):
                same += 1
            else:
                ex, ey = exact_term(xi, yi, px[j], py[j], sp)
                ax += c(ex, zero)
                ay += c(ey, zero)
    if same > 1:
        ex, ey = _coincident_terms(s, x, y, same - 1, sp, ids, tie)
        ax += c(ex, zero)
        ay += c(ey, zero)
    return ax, ay


@inline
def _coincident_terms(s: int, x: Arr, y: Arr, others: int, sp: Any, ids: Arr,
                      tie: Arr) -> tuple[float, float]:
    """The tie-break pushes (E23) on robot s from the ``others`` robots at its very position.

    The bands hold positions, not ids, so the robots are found by a scan of the swarm
    (``x``, ``y`` in storage order; robot t's id is ``tie[ids[t]]``): O(n), in a step where
    two robots coincide only.
    """
    me = tie[ids[s]]
    xi = x[s]
    yi = y[s]
    ax = 0.0
    ay = 0.0
    found = 0
    for t in range(x.shape[0]):
        if (t != s) & (x[t] == xi) & (y[t] == yi):
            ex, ey = coincident_term(me, tie[ids[t]], sp)
            ax += ex
            ay += ey
            found += 1
            if found == others:
                break
    return ax, ay


def _quads(s0: int, m: int, x: Arr, y: Arr, key: Arr, boff: Arr, k: int, bx: Arr, by: Arr,
           lo: Any, hi: Any, small: Any, ap: Any, sp: Any, ids: Arr, tie: Arr, ux: Arr,
           uy: Arr) -> int:
    """The repulsion on a block's robots four at a time, added to ``ux, uy``; returns how
    many it did (a multiple of 4): float32 only, whose 8-lane vectors leave registers for
    four chains (float64 spills with four, and does none here). Chosen when the kernel is
    typed, so that a float64 kernel neither types nor compiles the four-robot loop (about
    a sixth of its compile time)."""
    raise NotImplementedError("compiled only (swarmband.kernels)")


@overload(_quads, inline="always", jit_options={"error_model": "numpy", "fastmath": FASTMATH})
def _quads_impl(s0: Any, m: Any, x: Any, y: Any, key: Any, boff: Any, k: Any, bx: Any, by: Any,
                lo: Any, hi: Any, small: Any, ap: Any, sp: Any, ids: Any, tie: Any, ux: Any,
                uy: Any) -> Any:
    if x.dtype.bitwidth != 32:

        def none(s0: Any, m: Any, x: Any, y: Any, key: Any, boff: Any, k: Any, bx: Any,
                 by: Any, lo: Any, hi: Any, small: Any, ap: Any, sp: Any, ids: Any, tie: Any,
                 ux: Any, uy: Any) -> Any:
            return 0

        return none

    def four(s0: Any, m: Any, x: Any, y: Any, key: Any, boff: Any, k: Any, bx: Any, by: Any,
             lo: Any, hi: Any, small: Any, ap: Any, sp: Any, ids: Any, tie: Any, ux: Any,
             uy: Any) -> Any:
        t4 = m // 4 * 4
        for t in range(0, t4, 4):
            s = s0 + t
            qa = key[s]
            qb = key[s + 1]
            qc = key[s + 2]
            qd = key[s + 3]
            a0 = boff[qa - k]
            a1 = boff[qb - k]
            a2 = boff[qc - k]
            a3 = boff[qd - k]
            c0 = boff[qa + k + 1] - a0
            c1 = boff[qb + k + 1] - a1
            c2 = boff[qc + k + 1] - a2
            c3 = boff[qd + k + 1] - a3
            ax0, ay0, ax1, ay1, ax2, ay2, ax3, ay3, rare = _band_sum4(
                x[s], y[s], a0, c0, x[s + 1], y[s + 1], a1, c1, x[s + 2], y[s + 2], a2, c2,
                x[s + 3], y[s + 3], a3, c3, bx, by, lo, hi, small, ap)
            if rare > 4:  # (each robot meets its own entry once)
                for u in range(4):
                    qq = key[s + u]
                    aa = boff[qq - k]
                    rx, ry = _rare_terms(s + u, x, y, bx, by, aa, boff[qq + k + 1] - aa,
                                         lo, hi, small, sp, ids, tie)
                    ux[t + u] += rx
                    uy[t + u] += ry
            ux[t] += ax0
            uy[t] += ay0
            ux[t + 1] += ax1
            uy[t + 1] += ay1
            ux[t + 2] += ax2
            uy[t + 2] += ay2
            ux[t + 3] += ax3
            uy[t + 3] += ay3
        return t4

    return four


def _cells_block_py(blk: Any, x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr, tie: Arr, key: Arr,
                    boff: Arr, bx: Arr, by: Arr,
                    grid: tuple[float, float, float, float, int, int, int], pk: Arr, veh: Arr,
                    model: int, dt: Any, ffx: Any, ffy: Any, ox: Arr, oy: Arr, oth: Arr,
                    ov: Arr, bbox: Arr) -> None:
    """Block ``blk`` (the robots from ``blk * BLOCK`` on) of one synchronous step of a swarm
    through its bands (see the module docstring).

    Args:
        x, y, th, v: ``[n]`` the state (float64 or float32), any order (cell order is faster).
        ids: ``[n]`` the caller's index of the robot stored at each slot; tie: ``[n]`` int64
            the robots' ids in the caller's order, for the tie-break of coincident robots
            (E23): robot s has the id ``tie[ids[s]]``.
        key: ``[n]`` each robot's grid key; overwritten with the key of its new position.
        boff: ``[nkeys + 1]`` first band slot of each key; bx, by: the band positions.
        grid: ``(x0, y0, inv_h, inv_w, ncy, nfx, k)``.
        pk: ``[N_PARAMS, 1]`` packed formation; veh: ``[N_VEHICLE]``.
        model: -1 field only (``ox, oy`` = field vectors, keys unchanged), 0 holonomic,
            1 unicycle.
        dt: seconds; ffx, ffy: velocity added to every field vector (feedforward).
        ox, oy, oth, ov: ``[n]`` the new state, same order.
        bbox: ``[nblocks, 4]`` each block's (xmin, xmax, ymin, ymax) of the new positions.
    """
    n = x.shape[0]
    x0, y0, inv_h, inv_w, ncy, nfx, k = grid
    fp = formation_params(pk, 0)
    sp = sense_params(pk, 0)
    ap = avoid_of(sp)
    lo = sp.cut2_lo
    hi = sp.cut2_hi
    vp = vehicle_params(veh)
    s0 = blk * BLOCK
    m = min(n, s0 + BLOCK) - s0
    zero = c(0.0, x[s0])
    small = small_d2(zero)
    ux = np.empty(m, dtype=x.dtype)
    uy = np.empty(m, dtype=x.dtype)
    # The block's own robots through views indexed by the loop counter: indexed x[s0 + t],
    # with blk an argument that LLVM cannot prove >= 0, every access kept Numba's
    # negative-index select and the loops gathered and scattered.
    xb = x[s0:s0 + m]
    yb = y[s0:s0 + m]
    thb = th[s0:s0 + m]
    vb = v[s0:s0 + m]
    oxb = ox[s0:s0 + m]
    oyb = oy[s0:s0 + m]
    othb = oth[s0:s0 + m]
    ovb = ov[s0:s0 + m]
    keyb = key[s0:s0 + m]
    # (a) formation terms
    for t in range(m):
        u = np.uint64(t)  # (unsigned: LLVM did not prove this t >= 0, and gathered again)
        ux[u], uy[u] = formation_velocity(xb[u], yb[u], fp)
    # (b) repulsion over each robot's band range, four (float32) or two robots at a time
    t4 = _quads(s0, m, x, y, key, boff, k, bx, by, lo, hi, small, ap, sp, ids, tie, ux, uy)
    for t in range(t4, m - 1, 2):
        s = s0 + t
        q0 = key[s]
        a0 = boff[q0 - k]
        c0 = boff[q0 + k + 1] - a0
        q1 = key[s + 1]
        a1 = boff[q1 - k]
        c1 = boff[q1 + k + 1] - a1
        ax0, ay0, ax1, ay1, rare = _band_sum2(x[s], y[s], a0, c0, x[s + 1], y[s + 1], a1,
                                              c1, bx, by, lo, hi, small, ap)
        if rare > 2:  # pairs at the sensing radius, tiny or zero offsets besides their own
            rx, ry = _rare_terms(s, x, y, bx, by, a0, c0, lo, hi, small, sp, ids, tie)
            ax0 += rx
            ay0 += ry
            rx, ry = _rare_terms(s + 1, x, y, bx, by, a1, c1, lo, hi, small, sp, ids, tie)
            ax1 += rx
            ay1 += ry
        ux[t] += ax0
        uy[t] += ay0
        ux[t + 1] += ax1
        uy[t + 1] += ay1
    if (m - t4) % 2:
        t = m - 1
        s = s0 + t
        q = key[s]
        a = boff[q - k]
        cnt = boff[q + k + 1] - a
        ax, ay, rare = _band_sum(x[s], y[s], bx, by, a, cnt, lo, hi, small, ap)
        if rare > 1:
            rx, ry = _rare_terms(s, x, y, bx, by, a, cnt, lo, hi, small, sp, ids, tie)
            ax += rx
            ay += ry
        ux[t] += ax
        uy[t] += ay
    # (c) integration (one loop per model: vectorisable), new keys, bounding box
    if model < 0:
        for t in range(m):
            oxb[t] = ux[t] + ffx
            oyb[t] = uy[t] + ffy
        bbox[blk, 0] = np.inf
        bbox[blk, 1] = -np.inf
        bbox[blk, 2] = np.inf
        bbox[blk, 3] = -np.inf
        return
    if model == MODEL_HOLONOMIC:
        for t in range(m):
            oxb[t], oyb[t], othb[t], ovb[t] = holonomic(xb[t], yb[t], thb[t], ux[t] + ffx,
                                                        uy[t] + ffy, vp, dt)
    else:
        for t in range(m):
            oxb[t], oyb[t], othb[t], ovb[t] = unicycle(xb[t], yb[t], thb[t], vb[t], ux[t] + ffx,
                                                       uy[t] + ffy, vp, dt)
    bx0 = np.inf
    bx1 = -np.inf
    by0 = np.inf
    by1 = -np.inf
    for t in range(m):
        nx = oxb[t]
        ny = oyb[t]
        keyb[t] = key_of(nx, ny, x0, y0, inv_h, inv_w, ncy, nfx, k)
        bx0 = min(bx0, np.float64(nx))
        bx1 = max(bx1, np.float64(nx))
        by0 = min(by0, np.float64(ny))
        by1 = max(by1, np.float64(ny))
    bbox[blk, 0] = bx0
    bbox[blk, 1] = bx1
    bbox[blk, 2] = by0
    bbox[blk, 3] = by1

_cells_block = block(_cells_block_py)
""":func:`_cells_block_py` as a function of its own, which both step kernels call: Numba's
parallel passes over the whole block inlined into the thread-pool loop took minutes to
compile, and one compiled block serves both kernels (inlined into the serial loop it took
4 s more to compile there, for no measurable gain in speed)."""


@parallel_kernel
def compute_keys(x: Arr, y: Arr, x0: float, y0: float, inv_h: float, inv_w: float, ncy: int,
                 nfx: int, k: int, key: Arr) -> None:
    """:func:`_compute_keys` on Numba's thread pool (``prange`` loops in parallel)."""
    _compute_keys(x, y, x0, y0, inv_h, inv_w, ncy, nfx, k, key)


@kernel
def compute_keys_serial(x: Arr, y: Arr, x0: float, y0: float, inv_h: float, inv_w: float, ncy: int,
                        nfx: int, k: int, key: Arr) -> None:
    """:func:`_compute_keys` on the calling thread (no thread-pool launch: small problems)."""
    _compute_keys(x, y, x0, y0, inv_h, inv_w, ncy, nfx, k, key)

@parallel_kernel
def bounding_box(x: Arr, y: Arr) -> tuple[float, float, float, float]:
    """:func:`_bounding_box` on Numba's thread pool (``prange`` loops in parallel)."""
    return _bounding_box(x, y)


@kernel
def bounding_box_serial(x: Arr, y: Arr) -> tuple[float, float, float, float]:
    """:func:`_bounding_box` on the calling thread (no thread-pool launch: small problems)."""
    return _bounding_box(x, y)

@parallel_kernel
def histogram(key: Arr, nfx: int, bands: bool, counts: Arr) -> None:
    """:func:`_histogram` on Numba's thread pool (``prange`` loops in parallel)."""
    _histogram(key, nfx, bands, counts)


@kernel
def histogram_serial(key: Arr, nfx: int, bands: bool, counts: Arr) -> None:
    """:func:`_histogram` on the calling thread (no thread-pool launch: small problems)."""
    _histogram(key, nfx, bands, counts)

@parallel_kernel
def offsets(counts: Arr, start: Arr) -> None:
    """:func:`_offsets` on Numba's thread pool (``prange`` loops in parallel)."""
    _offsets(counts, start)


@kernel
def offsets_serial(counts: Arr, start: Arr) -> None:
    """:func:`_offsets` on the calling thread (no thread-pool launch: small problems)."""
    _offsets(counts, start)

@parallel_kernel
def scatter_bands(key: Arr, nfx: int, slots: Arr, x: Arr, y: Arr, bx: Arr, by: Arr) -> None:
    """:func:`_scatter_bands` on Numba's thread pool (``prange`` loops in parallel)."""
    _scatter_bands(key, nfx, slots, x, y, bx, by)


@kernel
def scatter_bands_serial(key: Arr, nfx: int, slots: Arr, x: Arr, y: Arr, bx: Arr, by: Arr) -> None:
    """:func:`_scatter_bands` on the calling thread (no thread-pool launch: small problems)."""
    _scatter_bands(key, nfx, slots, x, y, bx, by)

@parallel_kernel
def scatter_state(key: Arr, slots: Arr, x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr,
                  sx: Arr, sy: Arr, sth: Arr, sv: Arr, sids: Arr, skey: Arr) -> None:
    """:func:`_scatter_state` on Numba's thread pool (``prange`` loops in parallel)."""
    _scatter_state(key, slots, x, y, th, v, ids, sx, sy, sth, sv, sids, skey)


@kernel
def scatter_state_serial(key: Arr, slots: Arr, x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr,
                         sx: Arr, sy: Arr, sth: Arr, sv: Arr, sids: Arr, skey: Arr) -> None:
    """:func:`_scatter_state` on the calling thread (no thread-pool launch: small problems)."""
    _scatter_state(key, slots, x, y, th, v, ids, sx, sy, sth, sv, sids, skey)

@parallel_kernel
def cells_step(x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr, tie: Arr, key: Arr, boff: Arr,
               bx: Arr, by: Arr,
               grid: tuple[float, float, float, float, int, int, int], pk: Arr, veh: Arr,
               model: int, dt: Any, ffx: Any, ffy: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr,
               bbox: Arr) -> None:
    """One step (:func:`_cells_block_py`) on Numba's thread pool, a block per task."""
    for blk in prange((x.shape[0] + BLOCK - 1) // BLOCK):
        # (blk as int64: prange's index is unsigned, and the block compiled for a second
        # integer type took as long again)
        _cells_block(np.int64(blk), x, y, th, v, ids, tie, key, boff, bx, by, grid, pk, veh,
                     model, dt, ffx, ffy, ox, oy, oth, ov, bbox)


@kernel
def cells_step_serial(x: Arr, y: Arr, th: Arr, v: Arr, ids: Arr, tie: Arr, key: Arr, boff: Arr,
                      bx: Arr, by: Arr,
                      grid: tuple[float, float, float, float, int, int, int], pk: Arr, veh: Arr,
                      model: int, dt: Any, ffx: Any, ffy: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr,
                      bbox: Arr) -> None:
    """One step (:func:`_cells_block_py`) on the calling thread (no thread-pool launch:
    small problems)."""
    for blk in range((x.shape[0] + BLOCK - 1) // BLOCK):
        _cells_block(np.int64(blk), x, y, th, v, ids, tie, key, boff, bx, by, grid, pk, veh,
                     model, dt, ffx, ffy, ox, oy, oth, ov, bbox)


class Kernels:
    """The cell-list kernels of one kind: on the thread pool, or on the calling thread."""

    def __init__(self, parallel: bool) -> None:
        self.parallel = parallel
        self.compute_keys = compute_keys if parallel else compute_keys_serial
        self.bounding_box = bounding_box if parallel else bounding_box_serial
        self.histogram = histogram if parallel else histogram_serial
        self.offsets = offsets if parallel else offsets_serial
        self.scatter_bands = scatter_bands if parallel else scatter_bands_serial
        self.scatter_state = scatter_state if parallel else scatter_state_serial
        self.cells_step = cells_step if parallel else cells_step_serial


PARALLEL = Kernels(True)
SERIAL = Kernels(False)
