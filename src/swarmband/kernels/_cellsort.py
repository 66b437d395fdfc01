"""Building the cell list: the robots' grid keys, and the counting sorts by key.

Grid: rows of height ``cs`` (the sensing radius, slightly enlarged so that two robots exactly
one radius apart can never fall two rows apart through rounding), and within a row the
cells of width ``cs`` split into ``k`` bins of width ``cs / k`` along x; one border row and
one border cell (k bins) on every side. A robot's key is ``row * nfx + bin``. A position is
clamped into the interior, which keeps "two robots within ``cs`` are at most one row and k
bins apart" (clamping is 1-Lipschitz), so a grid stays correct however far robots wander; it
is only rebuilt when that makes it slow.

Two counting sorts: of 3n band entries (every robot in the bands of its own row and of the
rows above and below it: :func:`scatter_bands`) each step, and of the robots themselves into
key order (:func:`scatter_state`) now and then, for memory locality. Each is a histogram per
chunk of robots (one chunk per thread), the chunks' offsets, and a scatter; the sorts are
stable, so their order does not depend on the number of chunks.

Every kernel here is compiled twice (:func:`~swarmband.kernels._jit.twins`): ``name`` runs
its ``prange`` loops on Numba's thread pool, ``name_serial`` on the calling thread.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels._jit import inline, twins
from swarmband.kernels._records import GridKeys, State

Arr = Any


@inline
def key_of(x: Any, y: Any, g: GridKeys) -> int:
    """The (clamped, interior) key ``row * nfx + bin`` of a position, computed in float64.

    Any input, NaN included, lands in the interior (no index can leave the grid's arrays).
    """
    fr = np.floor((np.float64(y) - g.y0) * g.inv_h)
    fb = np.floor((np.float64(x) - g.x0) * g.inv_w)
    fr = fr if fr >= 1.0 else 1.0
    fb = fb if fb >= g.k else np.float64(g.k)
    fr = fr if fr <= g.ncy - 2 else np.float64(g.ncy - 2)
    fb = fb if fb <= g.nfx - g.k - 1 else np.float64(g.nfx - g.k - 1)
    return int(fr) * g.nfx + int(fb)


def compute_keys(x: Arr, y: Arr, g: GridKeys, key: Arr) -> None:
    """``key[i]`` = the grid key of robot i."""
    for i in prange(x.shape[0]):
        key[i] = key_of(x[i], y[i], g)


compute_keys, compute_keys_serial = twins(compute_keys)


def bounding_box(x: Arr, y: Arr) -> tuple[float, float, float, float]:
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


bounding_box, bounding_box_serial = twins(bounding_box)


def histogram(key: Arr, nfx: int, bands: bool, counts: Arr) -> None:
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


histogram, histogram_serial = twins(histogram)


def offsets(counts: Arr, start: Arr) -> None:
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


offsets, offsets_serial = twins(offsets)


def scatter_bands(key: Arr, nfx: int, slots: Arr, x: Arr, y: Arr, bx: Arr, by: Arr) -> None:
    """Write every robot's position into the 3 bands it belongs to (``slots`` from
    :func:`offsets`, consumed)."""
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


scatter_bands, scatter_bands_serial = twins(scatter_bands)


def scatter_state(key: Arr, slots: Arr, src: State, ids: Arr, dst: State, dst_ids: Arr,
                  dst_key: Arr) -> None:
    """Move every robot (its state, its id and its key) to its slot in key order (``slots``
    from :func:`offsets`, consumed)."""
    # (the columns as plain arrays in the loop: written through the named tuples inside a
    # prange loop, the thread-pool kernel lost stores, Numba 0.68)
    x, y, th, v = src
    sx, sy, sth, sv = dst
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
            dst_ids[d] = ids[i]
            dst_key[d] = q


scatter_state, scatter_state_serial = twins(scatter_state)
