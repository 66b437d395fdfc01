"""The even-spacing correction compiled: :func:`swarmband.fields.even.spacing_correction`.

One serial pass over the sensing pairs keeps, per robot, the m nearest arc offsets ahead
and behind in two small sorted rows (a branch-free min/max insertion), with the walls'
images of an arc; the
NumPy reference sorts all pairs instead. Both sum the same terms in the same order, and
both take Delta from the window's sum by the same terms (``window_middle``, ``beyond_walls``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.even import ArcPairs, Walls, beyond_walls, window_middle
from swarmband.kernels._jit import inline, kernel
from swarmband.kernels._lift import lift

Arr = Any

_window_middle = lift(window_middle)
_beyond_walls = lift(beyond_walls)


@inline
def _insert(row: Arr, r: int, m: int, x: float) -> None:
    """Put ``x`` into robot r's ascending row of m values (``inf``: an empty slot; the
    largest falls out), branch-free: a min/max bubble, whatever the data (the sides of a
    robot's neighbours are a coin toss to the branch predictor)."""
    for q in range(m):
        lo = min(row[r, q], x)
        x = max(row[r, q], x)
        row[r, q] = lo


@inline
def correction_rows(n: int, i: Arr, d: Arr, tie: Arr, m: int, cap: Arr, wa: Arr, wb: Arr,
                    walls: bool, A: Arr, B: Arr, na: Arr, nb: Arr, delta: Arr,
                    lone: Arr) -> None:  # fmt: skip
    """``delta, lone`` ``[n]`` of the pairs ``i, d, tie`` ``[K]``, with the rows ``A, B``
    ``[n, m]`` and counts ``na, nb`` ``[n]`` as work space (overwritten)."""
    inf = np.inf
    for r in range(n):
        na[r] = 0
        nb[r] = 0
        for q in range(m):  # (an empty row's first slot, inf, is read by the terms and
            A[r, q] = inf  # discarded: they select, never multiply, it)
            B[r, q] = inf
    for k in range(i.shape[0]):
        r, x = i[k], d[k]
        ahead = x > 0.0 or (x == 0.0 and tie[k])
        na[r] += ahead
        nb[r] += not ahead
        _insert(A, r, m, x if ahead else inf)
        _insert(B, r, m, inf if ahead else -x)
        if walls:
            ia = 2.0 * wa[r] - x
            ib = 2.0 * wb[r] + x
            na[r] += ia > 0.0
            nb[r] += ib > 0.0
            _insert(A, r, m, ia if ia > 0.0 else inf)
            _insert(B, r, m, ib if ib > 0.0 else inf)
    if walls:
        for r in range(n):
            if 2.0 * wa[r] > 0.0:
                na[r] += 1
                _insert(A, r, m, 2.0 * wa[r])
            if 2.0 * wb[r] > 0.0:
                nb[r] += 1
                _insert(B, r, m, 2.0 * wb[r])
    for r in range(n):
        na[r] = min(na[r], m)
        nb[r] = min(nb[r], m)
    for r in range(n):
        w = min(na[r], nb[r])
        acc = 0.0
        for k in range(w):
            acc += A[r, k] - B[r, k]
        out = _window_middle(acc, w, na[r], nb[r], A[r, 0], B[r, 0], cap[r])
        alone = na[r] == 0 and nb[r] == 0
        if walls:
            out = _beyond_walls(out, wa[r], wb[r], cap[r])
            alone = alone and wa[r] >= 0.0 and wb[r] >= 0.0
        delta[r] = out
        lone[r] = alone


@kernel
def _correction(n: int, i: Arr, d: Arr, tie: Arr, m: int, cap: Arr, wa: Arr, wb: Arr,
                walls: bool, delta: Arr, lone: Arr) -> None:  # fmt: skip
    correction_rows(n, i, d, tie, m, cap, wa, wb, walls, np.zeros((n, m)), np.zeros((n, m)),
                    np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), delta,
                    lone)  # fmt: skip


def spacing_correction(
    n: int, pairs: ArcPairs, m: int, cap: ArrayLike, walls: Walls | None = None
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """``(Delta [n], lone [n])`` as :func:`swarmband.fields.even.spacing_correction`,
    compiled (one pass over the ``[K]`` pairs, O(K m)).

    Raises:
        InvalidInput (a ValueError): pairs of different lengths, a robot index outside
            ``0 .. n - 1``, or m < 1.
    """
    ii = np.ascontiguousarray(pairs.i, dtype=np.int64)
    dd = np.ascontiguousarray(pairs.d, dtype=np.float64)
    tt = np.ascontiguousarray(pairs.tie, dtype=np.bool_)
    if not (ii.ndim == dd.ndim == tt.ndim == 1 and ii.shape == dd.shape == tt.shape):
        raise InvalidInput(
            f"i, d and tie must be [K] arrays of one length, got {ii.shape}, {dd.shape}, {tt.shape}"
        )
    if m < 1:
        raise InvalidInput(f"m = {m!r} is not allowed: must be >= 1 (neighbours per side)")
    if ii.size and (ii.min() < 0 or ii.max() >= n):
        raise InvalidInput(f"i must index robots 0 .. {n - 1}")
    capa = np.ascontiguousarray(np.broadcast_to(np.asarray(cap, dtype=np.float64), (n,)))
    ahead, behind = (0.0, 0.0) if walls is None else walls
    wa = np.ascontiguousarray(np.broadcast_to(np.asarray(ahead, dtype=np.float64), (n,)))
    wb = np.ascontiguousarray(np.broadcast_to(np.asarray(behind, dtype=np.float64), (n,)))
    delta = np.empty(n)
    lone = np.empty(n, dtype=np.bool_)
    _correction(n, ii, dd, tt, int(m), capa, wa, wb, walls is not None, delta, lone)
    return delta, lone
