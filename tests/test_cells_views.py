"""The cell list's band scan never reads past its band arrays.

The step weighs two robots (float64) or four (float32) in one loop, each over its band range
rounded up to the longest one's multiple of the vector width (4 in float64, 8 in float32).
Near the end of the band array that would run past the :data:`_bands.SLACK` spare entries (a
robot whose range ends at the array's end, the topmost robot alone in its row, paired with one
in a dense cluster), so the step then sums those robots one at a time. Here the band arrays
are views of larger arrays filled with NaN beyond their end, and the result must still equal
the all-pairs one.

(A regression check more than a proof: with Numba 0.68 / LLVM 22 the old code, which read
past the end, did not fault or see the NaN either, even with an unreadable page after the
array: LLVM emitted no loads for the masked-out entries. Nothing guarantees that it will not.)
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmband.formations import Formation
from swarmband.kernels import FastSwarm, _bands

FORM = Formation(R_star=30.0, gamma=0.6, dR_in=3.0, dR_out=4.0, dR_avoid=6.0, kappa=1.3)


def cluster_and_outlier(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n - 1`` robots in a 10 m square and one 500 m above them (the topmost key)."""
    pos = rng.uniform(-5.0, 5.0, (n, 2))
    pos[-1] = (0.0, 500.0)
    return pos


def nan_padded_bands(fs: FastSwarm) -> None:
    """Give the swarm's cell list band arrays followed in memory by NaN."""
    cl = fs.cells
    assert cl is not None
    size = cl.bx.shape[0]
    for name in ("bx", "by"):
        big = np.full(size + 4096, np.nan, dtype=fs.dtype)
        big[:size] = 0.0
        setattr(cl, name, big[:size])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("n", [32, 33, 40])
def test_band_scan_stays_inside_the_band_arrays(dtype: type, n: int) -> None:
    pos = cluster_and_outlier(n, np.random.default_rng(n))
    cells = FastSwarm(pos, FORM, sensing_radius=20.0, dtype=dtype, search="cells",
                      parallel=False)
    dense = FastSwarm(pos, FORM, sensing_radius=20.0, dtype=dtype, search="dense")
    nan_padded_bands(cells)
    u = cells.velocities()
    assert np.isfinite(u).all()
    ref = dense.velocities()
    tol = 1e-9 if dtype == np.float64 else 1e-5
    assert np.max(np.abs(u - ref) / (np.abs(ref) + 1.0)) <= tol


def test_the_outlier_range_ends_at_the_band_total() -> None:
    """The case above is the one meant: the outlier's range ends within SLACK of the total."""
    n = 32
    fs = FastSwarm(cluster_and_outlier(n, np.random.default_rng(0)), FORM, sensing_radius=20.0,
                   search="cells", parallel=False)
    cl = fs.cells
    assert cl is not None and cl.grid is not None
    g = cl.grid
    cl.build_bands(fs.cols[0], fs.cols[1])
    q = int(cl.key[-1])  # stored in key order: the outlier is last
    end = int(cl.boff[q + g.k + 1])
    longest = int(np.max(cl.boff[cl.key + g.k + 1] - cl.boff[cl.key - g.k]))
    assert end + (longest + 3) // 4 * 4 > 3 * n + _bands.SLACK  # (float64: read to 4s)
