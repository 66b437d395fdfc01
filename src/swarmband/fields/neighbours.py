"""How many robots the neighbour search takes all pairs for: one limit for every path.

Up to :data:`DENSE_LIMIT` robots the NumPy reference (an ``[n, n]`` mask) and the compiled
kernels (all pairs) look at every pair; above it both use a spatial index (a k-d tree, the
cell list). The pairs found are the same either way; only the order of the sums differs.
"""

from __future__ import annotations

#: Up to this many robots ``search = "auto"`` takes all pairs; above it a spatial index.
DENSE_LIMIT = 64
