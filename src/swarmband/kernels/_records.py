"""The named tuples the kernels take: a swarm's state, the cell list's bands, the grid, a step.

Numba compiles a named tuple of arrays and scalars as a plain structure (its fields are read
at no cost inside a kernel); a call from Python types it field by field (about 0.3 us an
array).
"""

from __future__ import annotations

from typing import Any, NamedTuple


class State(NamedTuple):
    """The state columns ``(x, y, theta, v)``: ``[n]`` each (``[n, B]`` for batched swarms),
    float64 or float32, one type for all."""

    x: Any
    y: Any
    th: Any
    v: Any


class Bands(NamedTuple):
    """The cell list of one step (``_cells``): ``key`` ``[n]`` each robot's grid key,
    ``boff`` ``[nkeys + 1]`` the first band slot of each key, ``bx, by`` the band
    positions (3 entries per robot, and ``_bands.SLACK`` more)."""

    key: Any
    boff: Any
    bx: Any
    by: Any


class GridKeys(NamedTuple):
    """What a robot's grid key is computed from (``_cellsort.key_of``): the grid's corner
    ``(x0, y0)``, the inverse row height and bin width, the rows ``ncy``, the bins per row
    ``nfx`` and per cell ``k``."""

    x0: float
    y0: float
    inv_h: float
    inv_w: float
    ncy: int
    nfx: int
    k: int


class Drive(NamedTuple):
    """What one step does with the field vectors: ``model`` -1 field only (the outputs' x, y
    are the field vectors), 0 holonomic, 1 unicycle; ``dt`` seconds; ``ffx, ffy`` a velocity
    added to every field vector (the feedforward), of the state's float type."""

    model: int
    dt: Any
    ffx: Any
    ffy: Any


class EnvMode(NamedTuple):
    """How the learning environments' step drives its swarms (``_batched.env_step``): the
    vehicle ``model`` (0 holonomic, 1 unicycle, 2 Ackermann), ``even`` (the even mode's
    command, else the paper's field), ``m`` neighbours a side and ``closed`` ellipses (else
    arcs) for the even mode, ``dt`` seconds."""

    model: int
    even: bool
    m: int
    closed: bool
    dt: float


class Look(NamedTuple):
    """What the learning environments' step observes after it moves its swarms
    (``_observe.observe_swarms``): ``on`` (else nothing), each swarm's formation pose ``pk``
    ``[N_PARAMS, B]`` and ``shape`` ``[5, B]`` at the step reached, ``K`` neighbours, the
    sensing ``radius`` and ``touch`` (m), into ``obs`` ``[B, n, 10 + 3 K]`` (float32) and
    ``terms`` ``[3, B, n]``."""

    on: bool
    pk: Any
    shape: Any
    K: int
    radius: float
    touch: float
    obs: Any
    terms: Any
