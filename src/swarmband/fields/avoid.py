"""Repulsion between members and from obstacles: (24)-(27), corrected.

Printed, (25) grows with distance towards kappa and takes the square root of a distance, and
(26)/(28) multiply the raw offset by S_avoid twice. swarmband's repulsion is
``S_avoid(r) * unit(p - q)``, once per neighbour, with
``S_avoid(r) = kappa / (1 + exp(alpha_avoid (r - dR_avoid)))``: close to kappa at contact,
kappa / 2 at dR_avoid, eps at 2 dR_avoid (errata E6, E7).
"""

from __future__ import annotations

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.frame import unit
from swarmband.fields.limiting import sigmoid


def s_avoid(
    r: ArrayLike, alpha_avoid: ArrayLike, dR_avoid: ArrayLike, kappa: ArrayLike
) -> FloatArray:
    """S_avoid of (25), corrected: ``kappa / (1 + exp(alpha_avoid (r - dR_avoid)))``.

    Args:
        r: distances to the other member, r_avoid of (24), ``[...]``.
        alpha_avoid: slope from (27).
        dR_avoid: distance of half strength (the members' minimum spacing).
        kappa: maximum strength.

    Returns:
        ``[...]`` weights in (0, kappa), strictly decreasing in r.
    """
    z = np.asarray(alpha_avoid, dtype=np.float64) * (
        np.asarray(r, dtype=np.float64) - np.asarray(dR_avoid, dtype=np.float64)
    )
    return np.asarray(kappa, dtype=np.float64) * sigmoid(-z)


def _per_robot(x: ArrayLike) -> FloatArray:
    """A per-robot ``[n]`` parameter as a column ``[n, 1]``; scalars pass through."""
    a = np.asarray(x, dtype=np.float64)
    return a[:, None] if a.ndim == 1 else a


def pairwise_avoidance(
    p: ArrayLike,
    q: ArrayLike,
    mask: ArrayLike | None,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
) -> FloatArray:
    """The summed repulsion of (26) and (28)'s middle term on each robot.

    ``sum_j mask_ij S_avoid(|p_i - q_j|) (p_i - q_j) / |p_i - q_j|``. Two members at the very
    same point have no direction between them and contribute nothing (the vector stays
    finite; noise or the other fields separate them).

    Args:
        p: the robots, ``[n, 2]``.
        q: what they avoid (neighbours, obstacles), ``[m, 2]`` shared by all robots, or
            ``[n, m, 2]`` when each robot has its own picture (what it last heard).
        mask: ``[n, m]`` booleans, True where robot i senses q_j; None for all pairs.
        alpha_avoid, dR_avoid, kappa: scalars or ``[n]`` (one per robot).

    Returns:
        ``[n, 2]`` repulsion vectors.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    d = p[:, None, :] - (q[None, :, :] if q.ndim == 2 else q)
    dist = np.hypot(d[..., 0], d[..., 1])
    w = s_avoid(dist, _per_robot(alpha_avoid), _per_robot(dR_avoid), _per_robot(kappa))
    live = dist > 0.0
    if mask is not None:
        live &= np.asarray(mask, dtype=bool)
    # Unit vectors first, then the weight: w / dist would overflow for subnormal distances.
    v: FloatArray = np.einsum("nm,nmk->nk", np.where(live, w, 0.0), unit(d))
    return v


def sparse_avoidance(
    p: ArrayLike,
    i: ArrayLike,
    j: ArrayLike,
    alpha_avoid: ArrayLike,
    dR_avoid: ArrayLike,
    kappa: ArrayLike,
) -> FloatArray:
    """The same repulsion as :func:`pairwise_avoidance` over a list of sensing pairs.

    For large swarms, where a neighbour search (e.g. a k-d tree) lists the pairs within the
    sensing radius and an ``[n, n]`` mask would not fit.

    Args:
        p: the robots, ``[n, 2]``.
        i, j: ``[P]`` indices: robot i[k] senses robot j[k] (list both directions).
        alpha_avoid, dR_avoid, kappa: scalars or ``[n]`` (the sensing robot's values).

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

    w = s_avoid(dist, pick(alpha_avoid), pick(dR_avoid), pick(kappa))
    u = unit(d)
    n = p.shape[0]
    return np.stack(
        [
            np.bincount(ii, w * u[:, 0], minlength=n),
            np.bincount(ii, w * u[:, 1], minlength=n),
        ],
        axis=-1,
    )
