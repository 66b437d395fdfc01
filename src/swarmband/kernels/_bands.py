"""The repulsion on a block of robots from the bands of the cell list (the pair sums).

Every step each robot's position is also written into the *bands* of its own row and of the
rows above and below it (``_cellsort.scatter_bands``). The robots a robot can sense all lie
in its own row's band within k bins of its own, which is then ONE contiguous range of the
band array: the step reads it straight, with no gathering, copying or short loops over
cells. (Measured alternatives: a compacted pair list, and a per-cell tile copied from the
3 x 3 cells, both spent more in scalar setup than in the pair work itself.)

For each robot its band range is read, every candidate weighed in a vectorised loop and kept
by a 0/1 mask (``small < d^2 <= cut``, and inside the range), two robots (float32: four) in
one loop; the few pairs at the sensing radius are redone exactly (and robots at the very
same point pushed apart by the tie-break of E23: every robot meets its own entry once, so
only a second zero offset costs anything).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
from numba import types
from numba.extending import overload

from swarmband.kernels._core import pair_factor
from swarmband.kernels._dense import (
    avoid_of,
    coincident_term,
    exact_term,
    is_rare,
    sense_params,
    small_d2,
)
from swarmband.kernels._fastmath import c
from swarmband.kernels._jit import FASTMATH, block, inline
from swarmband.kernels._records import Bands

Arr = Any

SLACK = 8  # readable elements past the end of the band arrays (a scan reads up to 7 more)

Query = tuple[Any, Any, int, int]
"""One robot's query of the bands: its position ``x, y`` and its range (first entry, count)."""


class PairTest(NamedTuple):
    """What the pair sums test and weigh a pair by: ``lo``, ``hi`` the squared sensing radius
    a few ulp below and above (:func:`~swarmband.kernels._dense.is_rare`), ``small`` the
    squared distance below which a pair is done exactly, ``ap`` the
    :data:`~swarmband.kernels._core.AvoidTerms`, ``sp`` the
    :data:`~swarmband.kernels._dense.SenseTerms` of the exact terms."""

    lo: Any
    hi: Any
    small: Any
    ap: Any
    sp: Any


@inline
def pair_test(pk: Arr, like: Any) -> PairTest:
    """The :class:`PairTest` of the packed formation ``pk`` ``[N_PARAMS, 1]`` for positions of
    ``like``'s float type."""
    sp = sense_params(pk, 0)
    return PairTest(sp.cut2_lo, sp.cut2_hi, small_d2(like), avoid_of(sp), sp)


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


def _band_sum_py(xi: Any, yi: Any, a: int, cnt: int, bx: Arr, by: Arr,
                 pt: PairTest) -> tuple[Any, Any, Any]:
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
    lo, hi, small, ap = pt.lo, pt.hi, pt.small, pt.ap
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


def _joint_source(k: int) -> str:
    """The source of ``_band_sum{k}``: :func:`_band_sum` for ``k`` robots in one loop, ``k``
    independent dependency chains (the sum over ~20 candidates is latency-bound when done
    for one robot at a time). Generated, so that the per-robot lines are written once, in
    :data:`_CHAIN`; the loop is the one :func:`_band_sum` runs, unrolled over the robots."""
    r = range(k)
    queries = ", ".join(f"q{u}: Query" for u in r)
    fits = " and ".join(f"_fits(bx, a{u}, m)" for u in r)
    longest = f"c{k - 1}"
    for u in reversed(range(k - 1)):
        longest = f"max(c{u}, {longest})"
    lines = [
        f"def _band_sum{k}({queries}, bx: Arr, by: Arr, pt: PairTest) -> tuple[Any, ...]:",
        *(f"    x{u}, y{u}, a{u}, c{u} = q{u}" for u in r),
        "    lo, hi, small, ap = pt.lo, pt.hi, pt.small, pt.ap",
        f"    m = _round_up({longest}, lanes(x0))",
        f"    if not ({fits}):",
        *(f"        r{u} = _band_sum_call(x{u}, y{u}, a{u}, c{u}, bx, by, pt)" for u in r),
        "        return (" + "".join(f"r{u}[0], r{u}[1], " for u in r)
        + " + ".join(f"r{u}[2]" for u in r) + ")",
        "    zero = c(0.0, x0)",
        "    one = c(1.0, x0)",
        *(f"    ax{u} = ay{u} = zero" for u in r),
        "    rare = zero",
        *(f"    c{u}f = c(c{u}, x0)" for u in r),
        "    qf = zero",
        *(f"    p{u}x = bx[a{u}:a{u} + m]\n    p{u}y = by[a{u}:a{u} + m]" for u in r),
        "    for q in range(m):",
        *(_CHAIN.format(u=u) for u in r),
        "        qf += one",
        "    return (" + "".join(f"ax{u}, ay{u}, " for u in r) + "rare)",
    ]
    return "\n".join(lines) + "\n"


_CHAIN = """\
        dx = x{u} - p{u}x[q]
        dy = y{u} - p{u}y[q]
        d2 = dx * dx + dy * dy
        inside = qf < c{u}f
        rare += one if is_rare(d2, lo, hi, small) & inside else zero
        f = pair_factor(max(d2, small), ap) * (
            one if (d2 <= lo) & (d2 > small) & inside else zero)
        ax{u} += f * dx
        ay{u} += f * dy"""


def _joint(k: int) -> Any:
    """``_band_sum{k}``, compiled from :func:`_joint_source` (inlined into its callers, so
    that their cached kernels hold it)."""
    space = globals()  # (the module's: the function reads its helpers as any other here)
    exec(compile(_joint_source(k), f"<{__name__}._band_sum{k}>", "exec"), space)
    return inline(space[f"_band_sum{k}"])


_band_sum2 = _joint(2)
""":func:`_band_sum` for two robots in one loop."""
_band_sum4 = _joint(4)
""":func:`_band_sum` for four robots in one loop (float32, whose 8-lane vectors leave
registers for four chains; float64 spills with four)."""


@block  # (called, not inlined: it runs for rare pairs only, and Numba's IR inlining of it
# at its four sites took a third of the step's compile time)
def _rare_terms(s: int, a: int, cnt: int, x: Arr, y: Arr, bx: Arr, by: Arr, pt: PairTest,
                ids: Arr, tie: Arr) -> tuple[Any, Any]:
    """The exact terms of the entries of robot s's range that :func:`is_rare` flags.

    Entries at a zero offset are the robot itself and any robot at its very position; where
    there are more than one, :func:`_coincident_terms` adds the tie-break of E23. (Views of
    the range, indexed by the loop counter, as in :func:`_band_sum`.)
    """
    lo, hi, small, sp = pt.lo, pt.hi, pt.small, pt.sp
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


def _quads(s0: int, m: int, x: Arr, y: Arr, bands: Bands, k: int, pt: PairTest, ids: Arr,
           tie: Arr, ux: Arr, uy: Arr) -> int:
    """The repulsion on a block's robots four at a time, added to ``ux, uy``; returns how
    many it did (a multiple of 4): float32 only, whose 8-lane vectors leave registers for
    four chains (float64 spills with four, and does none here). Chosen when the kernel is
    typed, so that a float64 kernel neither types nor compiles the four-robot loop (about
    a sixth of its compile time)."""
    raise NotImplementedError("compiled only (swarmband.kernels)")


@overload(_quads, inline="always", jit_options={"error_model": "numpy", "fastmath": FASTMATH})
def _quads_impl(s0: Any, m: Any, x: Any, y: Any, bands: Any, k: Any, pt: Any, ids: Any,
                tie: Any, ux: Any, uy: Any) -> Any:
    if x.dtype.bitwidth != 32:

        def none(s0: Any, m: Any, x: Any, y: Any, bands: Any, k: Any, pt: Any, ids: Any,
                 tie: Any, ux: Any, uy: Any) -> Any:
            return 0

        return none

    def four(s0: Any, m: Any, x: Any, y: Any, bands: Any, k: Any, pt: Any, ids: Any, tie: Any,
             ux: Any, uy: Any) -> Any:
        key, boff, bx, by = bands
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
                (x[s], y[s], a0, c0), (x[s + 1], y[s + 1], a1, c1),
                (x[s + 2], y[s + 2], a2, c2), (x[s + 3], y[s + 3], a3, c3), bx, by, pt)
            if rare > 4:  # (each robot meets its own entry once)
                for u in range(4):
                    qq = key[s + u]
                    aa = boff[qq - k]
                    rx, ry = _rare_terms(s + u, aa, boff[qq + k + 1] - aa, x, y, bx, by,
                                         pt, ids, tie)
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


@block  # (a function of its own, which every step kernel of the cell list calls)
def block_repulsion(s0: int, m: int, x: Arr, y: Arr, bands: Bands, k: int, pt: PairTest,
                    ids: Arr, tie: Arr, ux: Arr, uy: Arr) -> None:
    """The repulsion on the robots ``s0 .. s0 + m`` over their band ranges, added to
    ``ux, uy`` ``[m]``: four (float32) or two robots at a time.

    Args:
        x, y: ``[n]`` the positions (the bands hold the same).
        bands: the step's bands; k: bins per cell (a robot's range is its row's band from
            ``k`` bins left of its own to ``k`` right).
        ids, tie: a robot's id is ``tie[ids[s]]`` (E23, for robots at one point).
    """
    # (the arrays out of the named tuple once: read from it inside the loops, every read
    # took a reference count, two atomic operations)
    key, boff, bx, by = bands
    t4 = _quads(s0, m, x, y, bands, k, pt, ids, tie, ux, uy)
    for t in range(t4, m - 1, 2):
        s = s0 + t
        q0 = key[s]
        a0 = boff[q0 - k]
        c0 = boff[q0 + k + 1] - a0
        q1 = key[s + 1]
        a1 = boff[q1 - k]
        c1 = boff[q1 + k + 1] - a1
        ax0, ay0, ax1, ay1, rare = _band_sum2((x[s], y[s], a0, c0), (x[s + 1], y[s + 1], a1, c1),
                                              bx, by, pt)
        if rare > 2:  # pairs at the sensing radius, tiny or zero offsets besides their own
            rx, ry = _rare_terms(s, a0, c0, x, y, bx, by, pt, ids, tie)
            ax0 += rx
            ay0 += ry
            rx, ry = _rare_terms(s + 1, a1, c1, x, y, bx, by, pt, ids, tie)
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
        ax, ay, rare = _band_sum(x[s], y[s], a, cnt, bx, by, pt)
        if rare > 1:
            rx, ry = _rare_terms(s, a, cnt, x, y, bx, by, pt, ids, tie)
            ax += rx
            ay += ry
        ux[t] += ax
        uy[t] += ay
