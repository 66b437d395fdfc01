"""The combined fields: formation (23), with repulsion (28), and the line field (30)."""

from __future__ import annotations

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.avoid import pairwise_avoidance
from swarmband.fields.frame import (
    elliptic_distance,
    outward_normal,
    tangent,
    to_formation_frame,
    to_world_frame,
)
from swarmband.fields.limiting import n_perp, s_out, sgn, weight
from swarmband.fields.params import FieldParams


def formation_field(
    p: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    fp: FieldParams,
    perp: ArrayLike = 1.0,
    flow: ArrayLike = 1.0,
) -> FloatArray:
    """The formation field of (23), corrected: ``W(r) n + flow SGN(y) N_perp(r) t``.

    n is the unit outward normal of (8) (erratum E11), W = S_in - S_out of (17) (E3), t the
    normal turned by +90 degrees (E4), N_perp of (20) with (22) per side (E5) and SGN of (21)
    on the formation-frame y (E2).

    Args:
        p: positions, ``[n, 2]`` (or ``[..., 2]``).
        center: formation centre, ``[2]`` or ``[n, 2]``.
        heading: formation heading phi, scalar or ``[n]``.
        fp: the formation's derived constants.
        perp: multiplier of the N_perp term: 1 on, 0 off (Section V-A), or ``[n]``.
        flow: +1 to flow along the band to the front of the formation, -1 to the back.

    Returns:
        ``[n, 2]`` world-frame vectors, of length at most about 1.
    """
    pf = to_formation_frame(p, center, heading)
    r = elliptic_distance(pf, fp.gamma)
    n = outward_normal(pf, fp.gamma)
    w = weight(r, fp.alpha_in, fp.alpha_out, fp.R_star, fp.dR_in, fp.dR_out)
    along = (
        np.asarray(flow, dtype=np.float64)
        * np.asarray(perp, dtype=np.float64)
        * sgn(pf[..., 1], fp.alpha_perp_out)
        * n_perp(r, fp.R_star, fp.alpha_perp_in, fp.alpha_perp_out)
    )
    v = w[..., None] * n + along[..., None] * tangent(n)
    return to_world_frame(v, heading)


def line_field(p: ArrayLike, center: ArrayLike, heading: ArrayLike, fp: FieldParams) -> FloatArray:
    """The skinny-ellipse line field of (30) without its repulsion term: ``-S_out(r) n``.

    S_in and N_perp are dropped (Section IV-C): robots are pulled into the ellipse from
    outside and, inside it, only repel each other.

    Args:
        p: positions, ``[n, 2]``.
        center: ``[2]`` or ``[n, 2]``.
        heading: scalar or ``[n]``.
        fp: the formation's derived constants.

    Returns:
        ``[n, 2]`` world-frame vectors.
    """
    pf = to_formation_frame(p, center, heading)
    r = elliptic_distance(pf, fp.gamma)
    v = -s_out(r, fp.alpha_out, fp.R_star, fp.dR_out)[..., None] * outward_normal(pf, fp.gamma)
    return to_world_frame(v, heading)


def combined_field(
    p: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    fp: FieldParams,
    q: ArrayLike,
    mask: ArrayLike | None = None,
    perp: ArrayLike = 1.0,
    flow: ArrayLike = 1.0,
    line: ArrayLike = False,
    p_ids: ArrayLike | None = None,
    q_ids: ArrayLike | None = None,
    sqrt_avoid: bool = False,
) -> FloatArray:
    """The full field of (28), or of (30) with ``line=True``, corrected.

    ``formation_field + sum_j S_avoid(r_ij) unit(p_i - q_j)``: (28)'s last term uses the
    tangent, not the gradient (erratum E8), and the repulsion is weighted once (E7).

    Args:
        p: the robots, ``[n, 2]``.
        center, heading, fp, perp, flow: as in :func:`formation_field`.
        q: the positions they avoid, ``[m, 2]`` (neighbours and obstacles), or ``[n, m, 2]``
            when each robot has its own picture of them.
        mask: ``[n, m]``, True where robot i senses q_j; None for all.
        line: use the line field (30) instead of (23), for all or ``[n]`` per robot.
        p_ids, q_ids: ``[n]``, ``[m]`` integer ids of the robots and of the entries of q, for
            the tie-break of coincident points (E23); see
            :func:`~swarmband.fields.pairwise_avoidance`.
        sqrt_avoid: (25) read with its printed square root (:func:`~swarmband.fields.s_avoid`).

    Returns:
        ``[n, 2]`` world-frame vectors.
    """
    v = field_by_shape(p, center, heading, fp, perp=perp, flow=flow, line=line)
    q = np.asarray(q, dtype=np.float64)
    if q.ndim < 2:
        q = q.reshape(-1, 2)
    if q.shape[-2]:
        v = v + pairwise_avoidance(
            p,
            q,
            mask,
            fp.alpha_avoid,
            fp.dR_avoid,
            fp.kappa,
            p_ids=p_ids,
            q_ids=q_ids,
            sqrt=sqrt_avoid,
        )
    return v


def field_by_shape(
    p: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    fp: FieldParams,
    perp: ArrayLike = 1.0,
    flow: ArrayLike = 1.0,
    line: ArrayLike = False,
) -> FloatArray:
    """(23) or, where ``line`` is True (scalar or ``[n]``), the line field (30).

    Returns:
        ``[n, 2]`` world-frame vectors without repulsion.
    """
    ln = np.asarray(line, dtype=bool)
    if not ln.any():
        return formation_field(p, center, heading, fp, perp=perp, flow=flow)
    lf = line_field(p, center, heading, fp)
    if ln.all():
        return lf
    ff = formation_field(p, center, heading, fp, perp=perp, flow=flow)
    return np.where(ln[..., None], lf, ff)
