"""The cell-list workspace: grid geometry, keys, bands, and the counting sorts.

A :class:`CellList` owns everything the cell-list path needs besides the robots' state, so
that a long run (or the engine, step after step) allocates it once. It is not thread-safe:
one workspace per run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.kernels import _bands, _cells
from swarmband.kernels._records import Bands, GridKeys, State
from swarmband.kernels._threads import PARALLEL_MIN, prepare_threads

IntArray = npt.NDArray[np.int32]

MAX_CELLS_PER_ROBOT = 2.0
"""A grid has at most about this many cells per robot: beyond that its cells grow."""
MARGIN_CELLS = 2
"""Empty cells kept around the robots' bounding box, so that a grid lasts many steps."""
BINS = 4
"""Bins per cell along x: a robot scans 2 BINS + 1 bins of width cs / BINS (2.25 cs for 4),
not 3 whole cells (3 cs), so 25 % fewer candidates, for more keys (4 per cell)."""
RESORT_EVERY = 16
"""Steps between physical re-sorts of the robots by key (for memory locality only)."""
_ENLARGE = 1.0 + 2.0**-20  # cells a little wider than the radius: see make_grid


@dataclass(frozen=True)
class Grid:
    """Rows of height ``cs``, cells of width ``cs`` split into ``k`` bins; ``ncx * ncy`` cells
    including one border cell on every side; cell (1, 1) starts at ``(x0 + cs, y0 + cs)``."""

    x0: float
    y0: float
    cs: float
    k: int
    ncx: int
    ncy: int

    @property
    def nfx(self) -> int:
        """Bins per row."""
        return self.ncx * self.k

    @property
    def nkeys(self) -> int:
        return self.ncy * self.nfx

    def keys(self) -> GridKeys:
        """What the kernels compute a robot's key from."""
        return GridKeys(self.x0, self.y0, 1.0 / self.cs, self.k / self.cs, self.ncy, self.nfx,
                        self.k)

    def covers(self, bbox: tuple[float, float, float, float]) -> bool:
        """Whether a bounding box lies inside the interior cells."""
        xmin, xmax, ymin, ymax = bbox
        return bool(
            xmin >= self.x0 + self.cs
            and ymin >= self.y0 + self.cs
            and xmax < self.x0 + (self.ncx - 1) * self.cs
            and ymax < self.y0 + (self.ncy - 1) * self.cs
        )

    def too_coarse_for(self, bbox: tuple[float, float, float, float]) -> bool:
        """Whether the grid is much larger than the box needs (robots have gathered)."""
        xmin, xmax, ymin, ymax = bbox
        pad = (2 * MARGIN_CELLS + 3) * self.cs
        need = (xmax - xmin + pad) * (ymax - ymin + pad)
        have = self.ncx * self.ncy * self.cs * self.cs
        return bool(have > 4.0 * need + 16.0 * self.cs * self.cs)


def make_grid(bbox: tuple[float, float, float, float], radius: float, n: int,
              bins: int = BINS) -> Grid:
    """A grid for ``n`` robots in a bounding box, cells at least ``radius`` wide.

    The cell side is the radius enlarged by 2^-20 relative: two robots exactly one radius
    apart then differ by less than one row (and k bins) even after rounding, so the pair is
    scanned and ``hypot <= radius`` decides it, as in the reference.

    Raises:
        ValueError: the radius is not finite and positive, or the box not finite.
    """
    if not (math.isfinite(radius) and 0.0 < radius < 1e15):
        raise InvalidInput(
            f"sensing_radius = {radius!r} is not allowed for the cell list: must be finite, "
            "> 0 and < 1e15"
        )
    xmin, xmax, ymin, ymax = bbox
    if not all(math.isfinite(v) for v in bbox):
        raise InvalidInput("robot positions must be finite for the cell list")
    w = xmax - xmin
    h = ymax - ymin
    cs = radius * _ENLARGE
    limit = MAX_CELLS_PER_ROBOT * max(n, 1) + 64.0
    while (w / cs + 2 * MARGIN_CELLS + 3) * (h / cs + 2 * MARGIN_CELLS + 3) > limit:
        cs *= 1.5
    pad = (MARGIN_CELLS + 1) * cs
    ncx = int(w / cs) + 2 * MARGIN_CELLS + 3
    ncy = int(h / cs) + 2 * MARGIN_CELLS + 3
    return Grid(x0=xmin - pad, y0=ymin - pad, cs=cs, k=int(bins), ncx=ncx, ncy=ncy)


class CellList:
    """Keys, bands and sort buffers for one swarm on the cell-list path.

    Args:
        n: robots.
        dtype: the state's float type.
        radius: the sensing radius (the smallest cell side).
        bins: bins per cell along x (:data:`BINS`).
        parallel: run on Numba's thread pool; None: from ``PARALLEL_MIN`` robots.
    """

    def __init__(self, n: int, dtype: Any, radius: float, bins: int = BINS,
                 parallel: bool | None = None) -> None:
        self.n = int(n)
        self.parallel = self.n >= PARALLEL_MIN if parallel is None else bool(parallel)
        if self.parallel:
            prepare_threads()
        self.kernels = _cells.PARALLEL if self.parallel else _cells.SERIAL
        self.dtype = np.dtype(dtype)
        self.radius = float(radius)
        self.bins = int(bins)
        self.grid: Grid | None = None
        self.key: IntArray = np.zeros(self.n, dtype=np.int32)
        self.spare_key: IntArray = np.zeros(self.n, dtype=np.int32)
        # one counter row per chunk of robots, one chunk per thread (the sort is stable, so the
        # order does not depend on the number of chunks)
        self.nchunk = max(1, int(numba.get_num_threads())) if self.parallel else 1
        self.counts: IntArray = np.zeros((self.nchunk, 1), dtype=np.int32)
        self.boff: IntArray = np.zeros(2, dtype=np.int32)
        self.bx = np.zeros(3 * self.n + _bands.SLACK, dtype=self.dtype)
        self.by = np.zeros(3 * self.n + _bands.SLACK, dtype=self.dtype)
        self.bbox = np.empty(((self.n + _cells.BLOCK - 1) // _cells.BLOCK, 4), dtype=np.float64)
        self.steps = 0

    def regrid(self, x: npt.NDArray[Any], y: npt.NDArray[Any]) -> None:
        """Build the grid from the robots' bounding box and compute their keys."""
        kern = self.kernels
        bbox = kern.bounding_box(x, y) if self.n else (0.0, 0.0, 0.0, 0.0)
        g = make_grid(bbox, self.radius, self.n, self.bins)
        self.grid = g
        if self.counts.shape[1] != g.nkeys:
            self.counts = np.zeros((self.nchunk, g.nkeys), dtype=np.int32)
            self.boff = np.zeros(g.nkeys + 1, dtype=np.int32)
        kern.compute_keys(x, y, g.keys(), self.key)

    def rekey(self, x: npt.NDArray[Any], y: npt.NDArray[Any]) -> None:
        """Recompute every robot's key after its position was replaced (regrid if the
        robots left the grid or gathered far inside it)."""
        if self.n == 0:
            return
        box = self.kernels.bounding_box(x, y)
        g = self.grid
        if g is None or not g.covers(box) or g.too_coarse_for(box):
            self.regrid(x, y)
            return
        self.kernels.compute_keys(x, y, g.keys(), self.key)

    def build_bands(self, x: npt.NDArray[Any], y: npt.NDArray[Any]) -> None:
        """Write every robot into its 3 bands (counting sort of 3n entries by key)."""
        g = self.grid
        assert g is not None
        kern = self.kernels
        kern.histogram(self.key, g.nfx, True, self.counts)
        kern.offsets(self.counts, self.boff)
        kern.scatter_bands(self.key, g.nfx, self.counts, x, y, self.bx, self.by)

    def resort(self, cols: list[npt.NDArray[Any]], ids: IntArray,
               out: list[npt.NDArray[Any]], out_ids: IntArray) -> None:
        """Stable counting sort of the state columns, ids and keys by key into ``out``,
        ``out_ids`` (the keys are swapped in place)."""
        g = self.grid
        assert g is not None
        kern = self.kernels
        kern.histogram(self.key, g.nfx, False, self.counts)
        kern.offsets(self.counts, self.boff)
        kern.scatter_state(self.key, self.counts, State(*cols), ids, State(*out), out_ids,
                           self.spare_key)
        self.key, self.spare_key = self.spare_key, self.key

    def bands(self) -> Bands:
        """The keys and bands :meth:`build_bands` wrote, as the step kernel takes them."""
        return Bands(self.key, self.boff, self.bx, self.by)

    def after_step(self, x: npt.NDArray[Any], y: npt.NDArray[Any]) -> bool:
        """Rebuild the grid when the robots have left it or gathered far inside it; returns
        whether it did (the caller then re-sorts)."""
        self.steps += 1
        if self.n == 0:
            return False
        b = self.bbox
        box = (float(b[:, 0].min()), float(b[:, 1].max()), float(b[:, 2].min()),
               float(b[:, 3].max()))
        g = self.grid
        if g is None or not g.covers(box) or g.too_coarse_for(box):
            if all(math.isfinite(v) for v in box):
                self.regrid(x, y)
                return True
        return False

    def due_for_resort(self) -> bool:
        return self.steps % RESORT_EVERY == 0
