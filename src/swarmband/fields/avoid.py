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
from swarmband.fields.limiting import sigmoid


def s_avoid(r: ArrayLike, alpha_avoid: ArrayLike, dR_avoid: ArrayLike, kappa: ArrayLike) -> FloatArray:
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
        q: what they avoid (neighbours, obstacles), ``[m, 2]``.
        mask: ``[n, m]`` booleans, True where robot i senses q_j; None for all pairs.
        alpha_avoid, dR_avoid, kappa: scalars or ``[n, 1]`` (one per robot).

    Returns:
        ``[n, 2]`` repulsion vectors.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    d = p[:, None, :] - q[None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    w = s_avoid(dist, alpha_avoid, dR_avoid, kappa)
    live = dist > 0.0
    if mask is not None:
        live &= np.asarray(mask, dtype=bool)
    coef = np.where(live, w / np.where(live, dist, 1.0), 0.0)
    return np.einsum("nm,nmk->nk", coef, d)
