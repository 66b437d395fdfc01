"""Repulsion between members and from obstacles: (24)-(27), corrected.

Printed, (25) grows with distance towards kappa and takes the square root of a distance, and
(26)/(28) multiply the raw offset by S_avoid twice. swarmband's repulsion is
``S_avoid(r) * unit(p - q)``, once per neighbour, with
``S_avoid(r) = kappa / (1 + exp(alpha_avoid (r - dR_avoid)))``: close to kappa at contact,
kappa / 2 at dR_avoid, eps at 2 dR_avoid (errata E6, E7).

Two members at the very same point have no offset to push along. Where their ids are known,
each is pushed with full strength S_avoid(0) along :func:`tie_direction` of the pair, the two
in opposite directions (E23), so that robots started at one point separate.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.frame import unit
from swarmband.fields.ops import (
    cos,
    maximum,
    minimum,
    select,
    sigmoid_ratio,
    sin,
    sqrt,
    to_float64,
    to_uint64,
)

IntArray = npt.NDArray[np.int64]

# floor(2^64 / phi), phi the golden ratio: Fibonacci hashing (Knuth, TAOCP 6.4).
GOLDEN = 0x9E3779B97F4A7C15
_GOLDEN = np.uint64(GOLDEN)
_SHIFT = np.uint64(11)  # the hash's top 53 bits: a float64's mantissa
_ANGLE = 2.0 * math.pi * 2.0**-53

# --- the terms (written once: NumPy evaluates them, the kernels lift them; see fields.ops) ---


def avoid_strength(r: Any, alpha_avoid: Any, dR_avoid: Any, kappa: Any, per: Any) -> Any:
    """S_avoid of (25), corrected: ``kappa / (1 + exp(alpha_avoid (r - dR_avoid)))``, divided
    by ``per`` (1; the kernels divide by the distance, to scale the offset to each member).

    ``r`` ``[...]`` distances (r_avoid of (24)); the rest scalars or ``[...]``. Returns
    ``[...]`` in (0, kappa / per). The "uncentred" reading is this with dR_avoid = 0.
    """
    return sigmoid_ratio(-(alpha_avoid * (r - dR_avoid)), kappa, per)


def avoid_strength_sqrt(r: Any, alpha_avoid: Any, dR_avoid: Any, kappa: Any, per: Any) -> Any:
    """S_avoid of (25) with its printed square root (E6), sign corrected:
    ``kappa / (1 + exp(alpha_avoid (sqrt(r) - dR_avoid)))``, half strength at dR_avoid^2,
    divided by ``per``.

    Shapes as :func:`avoid_strength`.
    """
    return avoid_strength(sqrt(r), alpha_avoid, dR_avoid, kappa, per)


def tie_unit(i: Any, j: Any) -> tuple[Any, Any]:
    """The unit push on robot i from robot j at its very position (E23), as components.

    ``h = ((a G + b) G) mod 2^64`` of ``a = min(i, j)``, ``b = max(i, j)`` (wrapping uint64
    arithmetic), the angle ``2 pi h / 2^64`` from h's top 53 bits, the sign +1 for
    ``i <= j``, -1 otherwise (see :func:`tie_direction`). ``i``, ``j`` int64 ``[P]`` (or
    scalars); returns ``([P], [P])``.
    """
    a = to_uint64(minimum(i, j))
    b = to_uint64(maximum(i, j))
    h = (a * _GOLDEN + b) * _GOLDEN
    angle = to_float64(h >> _SHIFT) * _ANGLE
    s = select(i <= j, 1.0, -1.0)
    return s * cos(angle), s * sin(angle)


# --- the public functions (inputs converted, then the terms) ---


def s_avoid(
    r: ArrayLike,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
    sqrt: bool = False,
) -> FloatArray:
    """S_avoid of (25), corrected: ``kappa / (1 + exp(alpha_avoid (r - dR_avoid)))``.

    Args:
        r: distances to the other member, r_avoid of (24), ``[...]``.
        alpha_avoid: slope from (27).
        dR_avoid: distance of half strength (the members' minimum spacing).
        kappa: maximum strength.
        sqrt: the reading that keeps (25)'s printed square root (E6), with only its sign
            corrected: ``kappa / (1 + exp(alpha_avoid (sqrt(r) - dR_avoid)))``, half strength
            at ``r = dR_avoid**2``.

    Returns:
        ``[...]`` weights in (0, kappa), strictly decreasing in r.
    """
    term = avoid_strength_sqrt if sqrt else avoid_strength
    out: FloatArray = term(
        np.asarray(r, dtype=np.float64),
        np.asarray(alpha_avoid, dtype=np.float64),
        np.asarray(dR_avoid, dtype=np.float64),
        np.asarray(kappa, dtype=np.float64),
        1.0,
    )
    return out


def tie_direction(i: ArrayLike, j: ArrayLike) -> FloatArray:
    """The direction robot i is pushed from robot j when both are at the very same point (E23).

    A unit vector at the angle ``2 pi h / 2^64``, ``h`` the Fibonacci (golden-ratio) hash
    ``((a G + b) G) mod 2^64`` of the unordered pair ``a = min(i, j)``, ``b = max(i, j)``
    (``G = floor(2^64 / phi)``), taken with the sign ``+1`` for ``i <= j`` and ``-1`` for
    ``i > j``: it depends only on the pair, ``tie_direction(j, i) = -tie_direction(i, j)``,
    and the pairs of many coincident robots point all around the circle (for a = 0 the angles
    are the golden-angle sequence), so a group started at one point spreads in 2-D. The hash
    is integer arithmetic (:func:`tie_unit`), computed bit for bit alike by the compiled
    kernels.

    Args:
        i, j: ``[P]`` (or scalars) integer ids, any int64 values (swarmband gives robots
            their index, and obstacles negative ids).

    Returns:
        ``[P, 2]`` unit vectors (``[2]`` for scalar ids).
    """
    ii = np.asarray(i, dtype=np.int64)
    jj = np.asarray(j, dtype=np.int64)
    scalar = ii.ndim == 0 and jj.ndim == 0
    ii, jj = np.broadcast_arrays(np.atleast_1d(ii), np.atleast_1d(jj))
    out = np.stack(tie_unit(ii, jj), axis=-1)
    return out[0] if scalar else out


def _per_robot(x: ArrayLike) -> FloatArray:
    """A per-robot ``[n]`` parameter as a column ``[n, 1]``; scalars pass through."""
    a = np.asarray(x, dtype=np.float64)
    return a[:, None] if a.ndim == 1 else a


def _rows(x: ArrayLike, rows: npt.NDArray[np.intp]) -> FloatArray:
    """A scalar or per-robot ``[n]`` parameter at the given robot rows (``[P]``)."""
    a = np.asarray(x, dtype=np.float64)
    return a[rows] if a.ndim == 1 else np.broadcast_to(a, rows.shape)


def _ids(ids: ArrayLike | None, n: int) -> IntArray:
    """Ids as ``[n]`` int64; None gives the indices ``0 .. n - 1``."""
    if ids is None:
        return np.arange(n, dtype=np.int64)
    out = np.asarray(ids, dtype=np.int64).reshape(-1)
    if out.shape != (n,):
        raise InvalidInput(f"ids must have shape [{n}], got {np.shape(ids)}")
    return out


def pairwise_avoidance(
    p: ArrayLike,
    q: ArrayLike,
    mask: ArrayLike | None,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
    p_ids: ArrayLike | None = None,
    q_ids: ArrayLike | None = None,
    sqrt: bool = False,
) -> FloatArray:
    """The summed repulsion of (26) and (28)'s middle term on each robot.

    ``sum_j mask_ij S_avoid(|p_i - q_j|) (p_i - q_j) / |p_i - q_j|``.

    An entry q_j at the very position of robot i (distance 0) has no offset to push along
    (E23). It pushes with ``S_avoid(0) tie_direction(id_i, id_j)`` where it is known to be
    another member or an obstacle, and contributes nothing where it may be the robot itself:

    - with a ``mask``, the mask says whom robot i senses and a robot never senses itself
      (:func:`swarmband.control.sense`), so every sensed entry at distance 0 pushes; the ids
      only choose the direction, and default to the row index i and the column index j
      (the robots' own indices where q lists the robots in p's order, as the engine and
      ``control.swarm_velocity`` pass them);
    - without a mask, an entry whose id equals the robot's is the robot itself; without ids
      every entry at distance 0 is taken to be the robot itself and contributes nothing (a
      coincident member cannot be told from it).

    The ids matter only at distance 0. The check costs one comparison per pair and the
    tie-break work only where two points coincide.

    Args:
        p: the robots, ``[n, 2]``.
        q: what they avoid (neighbours, obstacles), ``[m, 2]`` shared by all robots, or
            ``[n, m, 2]`` when each robot has its own picture (what it last heard).
        mask: ``[n, m]`` booleans, True where robot i senses q_j; None for all pairs.
        alpha_avoid, dR_avoid, kappa: scalars or ``[n]`` (one per robot).
        p_ids: ``[n]`` integer ids of the robots, or None.
        q_ids: ``[m]`` integer ids of the entries of q (equal to a robot's id: that robot),
            or None; without a mask give both or neither.
        sqrt: the printed square-root reading of (25) (:func:`s_avoid`).

    Returns:
        ``[n, 2]`` repulsion vectors.

    Raises:
        ValueError: ids of the wrong length, or only one of them without a mask.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    d = p[:, None, :] - (q[None, :, :] if q.ndim == 2 else q)
    dist = np.hypot(d[..., 0], d[..., 1])
    # S_avoid's term itself (not s_avoid): the hop from dR_avoid to (25) kept short
    term = avoid_strength_sqrt if sqrt else avoid_strength
    w = term(dist, _per_robot(alpha_avoid), _per_robot(dR_avoid), _per_robot(kappa), 1.0)
    live = dist > 0.0
    sensed = None if mask is None else np.asarray(mask, dtype=bool)
    if sensed is not None:
        live &= sensed
    # Unit vectors first, then the weight: w / dist would overflow for subnormal distances.
    v: FloatArray = np.einsum("nm,nmk->nk", np.where(live, w, 0.0), unit(d))
    if sensed is None and p_ids is None and q_ids is None:
        return v
    if sensed is None and (p_ids is None or q_ids is None):
        raise InvalidInput(
            "pairwise_avoidance without a mask takes both p_ids and q_ids or neither"
        )
    zero = dist == 0.0
    if sensed is not None:
        zero &= sensed
    if zero.any():  # the rare case: two points coincide
        _tie_break(v, zero, p_ids, q_ids, sensed is None, alpha_avoid, dR_avoid, kappa)
    return v


def _tie_break(
    v: FloatArray,
    zero: npt.NDArray[np.bool_],
    p_ids: ArrayLike | None,
    q_ids: ArrayLike | None,
    drop_self: bool,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
) -> None:
    """Add ``S_avoid(0) tie_direction(id_i, id_j)`` to ``v[i]`` for each pair flagged in
    ``zero`` ``[n, m]`` (where ``drop_self``, not for equal ids), in place."""
    n, m = zero.shape
    rows, cols = np.nonzero(zero)
    pid = _ids(p_ids, n)[rows]
    qid = _ids(q_ids, m)[cols]
    if drop_self:
        other = pid != qid
        rows, pid, qid = rows[other], pid[other], qid[other]
    w0 = s_avoid(0.0, _rows(alpha_avoid, rows), _rows(dR_avoid, rows), _rows(kappa, rows))
    np.add.at(v, rows, w0[:, None] * tie_direction(pid, qid))


def sparse_avoidance(
    p: ArrayLike,
    i: ArrayLike,
    j: ArrayLike,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
    ids: ArrayLike | None = None,
    sqrt: bool = False,
) -> FloatArray:
    """The same repulsion as :func:`pairwise_avoidance` over a list of sensing pairs.

    For large swarms, where a neighbour search (e.g. a k-d tree) lists the pairs within the
    sensing radius and an ``[n, n]`` mask would not fit. A pair of two robots at the very
    same point pushes robot i[k] with ``S_avoid(0) tie_direction(id_i, id_j)`` (E23); a pair
    that lists a robot with itself (equal ids) contributes nothing.

    Args:
        p: the robots, ``[n, 2]``.
        i, j: ``[P]`` indices: robot i[k] senses robot j[k] (list both directions).
        alpha_avoid, dR_avoid, kappa: scalars or ``[n]`` (the sensing robot's values).
        ids: ``[n]`` integer ids of the robots for the tie-break; None: their indices.
        sqrt: the printed square-root reading of (25) (:func:`s_avoid`).

    Returns:
        ``[n, 2]`` repulsion vectors.
    """
    p = np.asarray(p, dtype=np.float64)
    ii = np.asarray(i, dtype=np.intp)
    jj = np.asarray(j, dtype=np.intp)
    d = p[ii] - p[jj]
    dist = np.hypot(d[:, 0], d[:, 1])

    def pick(x: ArrayLike) -> FloatArray:
        a = np.asarray(x, dtype=np.float64)
        return a[ii] if a.ndim == 1 else a

    term = avoid_strength_sqrt if sqrt else avoid_strength
    w = term(dist, pick(alpha_avoid), pick(dR_avoid), pick(kappa), 1.0)
    u = unit(d)
    zero = dist == 0.0
    if zero.any():  # the rare case: two robots coincide
        rid = _ids(ids, p.shape[0])
        a, b = rid[ii[zero]], rid[jj[zero]]
        u[zero] = np.where((a != b)[:, None], tie_direction(a, b), 0.0)
    n = p.shape[0]
    return np.stack(
        [
            np.bincount(ii, w * u[:, 0], minlength=n),
            np.bincount(ii, w * u[:, 1], minlength=n),
        ],
        axis=-1,
    )


def edge_avoidance(
    p: ArrayLike,
    centres: ArrayLike,
    radii: ArrayLike,
    mask: ArrayLike,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
    obstacle_kappa: ArrayLike | None = None,
    sqrt: bool = False,
) -> FloatArray:
    """The repulsion (26) of round obstacles, with r_avoid of (24) measured to their edge.

    ``sum_k mask_ik S_avoid(max(|p_i - c_k| - rho_k, 0)) (p_i - c_k) / |p_i - c_k|``.

    Section IV-C: "tuning kappa and alpha_avoid ensures that the collision avoidance field
    dominates near an obstacle"; with the members' kappa (1 in every table) the push at the
    edge only balances the band attraction, so an obstacle may carry its own kappa.

    The paper's obstacle is a point ``(x_co, y_co)``; a large one (Section VI) is a disc of
    radius rho, and a robot keeps dR_avoid from its edge, not its centre (for rho = 0 this is
    :func:`pairwise_avoidance`). A robot at the very centre has no direction to be pushed
    along and gets nothing from that obstacle.

    Args:
        p: the robots, ``[n, 2]``.
        centres: the obstacles' centres, ``[k, 2]``.
        radii: ``[k]`` their radii (m, >= 0).
        mask: ``[n, k]`` booleans, True where robot i senses obstacle k.
        alpha_avoid, dR_avoid, kappa: scalars or ``[n]``.
        obstacle_kappa: ``[k]`` each obstacle's kappa, NaN (or None for all) where the
            robot's own applies.
        sqrt: the printed square-root reading of (25) (:func:`s_avoid`).

    Returns:
        ``[n, 2]`` repulsion vectors.
    """
    p = np.asarray(p, dtype=np.float64)
    c = np.asarray(centres, dtype=np.float64)
    if obstacle_kappa is not None:
        own = np.broadcast_to(_per_robot(kappa), (p.shape[0], c.shape[0]))
        ok = np.asarray(obstacle_kappa, dtype=np.float64)[None, :]
        kappa = np.where(np.isnan(ok), own, ok)
    d = p[:, None, :] - c[None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    edge = np.maximum(dist - np.asarray(radii, dtype=np.float64)[None, :], 0.0)
    k = np.asarray(kappa, dtype=np.float64)
    k = k if k.ndim == 2 else _per_robot(k)
    term = avoid_strength_sqrt if sqrt else avoid_strength
    w = term(edge, _per_robot(alpha_avoid), _per_robot(dR_avoid), k, 1.0)
    live = np.asarray(mask, dtype=bool) & (dist > 0.0)
    out: FloatArray = np.einsum("nm,nmk->nk", np.where(live, w, 0.0), unit(d))
    return out
