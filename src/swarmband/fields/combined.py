"""The combined fields: formation (23), with repulsion (28), and the line field (30)."""

from __future__ import annotations

from typing import Any

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.avoid import pairwise_avoidance
from swarmband.fields.frame import (
    elliptic_distance,
    outward_normal,
    to_formation_frame,
    to_world_frame,
)
from swarmband.fields.limiting import band_weight, outer_limit, perp_weight, side_sign
from swarmband.fields.params import BandTerms, FieldParams

# --- the terms (written once: NumPy evaluates them, the kernels lift them; see fields.ops) ---


def band_field(r: Any, y_rot: Any, nx: Any, ny: Any, t: Any) -> tuple[Any, Any]:
    """The formation field (23) in the formation frame: ``W(r) n + flow SGN(y) N_perp(r) t``.

    ``r`` ``[...]`` elliptic distances, ``y_rot`` formation-frame y, ``(nx, ny)`` the unit
    outward normal (the tangent is ``(-ny, nx)``); ``t`` a :class:`BandTerms` (scalars or
    ``[...]``). Returns the components ``([...], [...])``.
    """
    w = band_weight(r, t.alpha_in, t.r_in, t.alpha_out, t.r_out)
    along = (
        t.flow_perp
        * side_sign(y_rot, t.alpha_perp_out)
        * perp_weight(r, t.R_star, t.alpha_perp_in, t.alpha_perp_out)
    )
    return w * nx - along * ny, w * ny + along * nx


def line_pull(r: Any, nx: Any, ny: Any, t: Any) -> tuple[Any, Any]:
    """The line field (30) without its repulsion, formation frame: ``-S_out(r) n``.

    Shapes as :func:`band_field`.
    """
    s = -outer_limit(r, t.alpha_out, t.r_out)
    return s * nx, s * ny


def steering(field: Any, repulsion: Any, obstacles: Any, feedforward: Any) -> Any:
    """The sum (28) with the feedforward term (Section VI-C), summed in this order:
    ``field + repulsion + obstacles + feedforward``.

    ``field`` (23) or (30), ``repulsion`` the members' summed S_avoid terms (26),
    ``obstacles`` the obstacles' (26), ``feedforward`` :func:`feedforward`; 0 for a term
    that is absent (adding 0 changes no sum). One component or ``[n, 2]`` each.
    """
    return field + repulsion + obstacles + feedforward


def feedforward(center_velocity: Any, gain: Any) -> Any:
    """The feedforward term: the formation centre's velocity over the vehicle gain, the
    field vector that moves a robot with the centre (Section VI-C's remedy for lag).

    ``center_velocity`` ``[2]`` or ``[n, 2]`` m/s (or one component); ``gain`` scalar.
    """
    return center_velocity / gain


def _band_terms(fp: FieldParams, perp: ArrayLike, flow: ArrayLike) -> BandTerms:
    """The :class:`BandTerms` of ``fp`` with the N_perp multiplier ``flow * perp``."""
    R = np.asarray(fp.R_star, dtype=np.float64)
    return BandTerms(
        alpha_in=np.asarray(fp.alpha_in, dtype=np.float64),
        r_in=R - np.asarray(fp.dR_in, dtype=np.float64),
        alpha_out=np.asarray(fp.alpha_out, dtype=np.float64),
        r_out=R + np.asarray(fp.dR_out, dtype=np.float64),
        R_star=R,
        alpha_perp_in=np.asarray(fp.alpha_perp_in, dtype=np.float64),
        alpha_perp_out=np.asarray(fp.alpha_perp_out, dtype=np.float64),
        flow_perp=np.asarray(flow, dtype=np.float64) * np.asarray(perp, dtype=np.float64),
    )


# --- the public functions (inputs converted, then the terms) ---


def formation_field(
    p: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    fp: FieldParams,
    perp: ArrayLike = 1.0,
    flow: ArrayLike = 1.0,
    line: ArrayLike = False,
) -> FloatArray:
    """The formation field of (23), corrected: ``W(r) n + flow SGN(y) N_perp(r) t``; where
    ``line`` is True, the line field (30) instead (:func:`line_field`).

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
        line: the line field (30) for all (True) or per robot (``[n]``).

    Returns:
        ``[n, 2]`` world-frame vectors without repulsion, of length at most about 1.
    """
    ln = np.asarray(line, dtype=bool)
    if ln.all() and ln.size:
        return line_field(p, center, heading, fp)
    ff = _band_formation_field(p, center, heading, fp, perp, flow)
    if not ln.any():
        return ff
    return np.where(ln[..., None], line_field(p, center, heading, fp), ff)


def _band_formation_field(
    p: ArrayLike, center: ArrayLike, heading: ArrayLike, fp: FieldParams, perp: ArrayLike,
    flow: ArrayLike,
) -> FloatArray:  # fmt: skip
    pf = to_formation_frame(p, center, heading)
    r = elliptic_distance(pf, fp.gamma)
    n = outward_normal(pf, fp.gamma)
    with np.errstate(over="ignore"):  # N_perp far from the band: exp(-inf) = 0
        v = band_field(r, pf[..., 1], n[..., 0], n[..., 1], _band_terms(fp, perp, flow))
    return to_world_frame(np.stack(v, axis=-1), heading)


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
    n = outward_normal(pf, fp.gamma)
    v = line_pull(r, n[..., 0], n[..., 1], _band_terms(fp, 1.0, 1.0))
    return to_world_frame(np.stack(v, axis=-1), heading)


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
    v = formation_field(p, center, heading, fp, perp=perp, flow=flow, line=line)
    q = np.asarray(q, dtype=np.float64)
    if q.ndim < 2:
        q = q.reshape(-1, 2)
    if q.shape[-2]:
        rep = pairwise_avoidance(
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
        v = steering(v, rep, 0.0, 0.0)
    return v
