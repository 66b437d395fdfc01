"""The even-spacing controller: the field (28) with a decentralised spacing term.

The paper's method leaves the spacing to the repulsion (26) alone: robots settle where the
repulsions balance, which leaves holes where neighbours sit beyond dR_avoid, and the
repulsion's radial part pushes robots to the band's edges (two staggered rows). This module
adds what a robot needs to spread evenly along the band, from its own position, the
formation and the neighbours it senses (docs/spacing.md has the equations and figures):

- **arc coordinate** ``s``: each point is projected on the R* ellipse by its elliptic angle
  (as the ``spacing_cv`` metric does) and measured by arc length from the front point;
- **spacing correction** ``Delta``: the mean of ``(a_k - b_k) / 2`` over the ``m`` nearest
  sensed neighbours ahead (arc offsets ``a_1 <= ... <= a_m``) and behind (``b_k``) along the
  band, i.e. the arc offset from the robot to the middle of its window. Zero for every
  robot exactly when all gaps are equal. For an arc (``arc_fraction`` f of the perimeter),
  the ends are mirrors: a wall half an even gap beyond each end reflects every neighbour,
  so the end robots settle at ``+- f P / 2``;
- **even field**: the band attraction ``W(r) n`` of (23), a centring spring to the R*
  ellipse inside the band, the tangential command ``clip(k_s Delta) + c`` (c: a constant
  circulation, for vehicles that cannot reverse), the paper's N_perp flow only for a robot
  that senses nobody (the local form of Section V-A's "until equally dispersed"), and the
  repulsion with its radial part removed inside the band (so it cannot make a second row).

Arrays: ``[n]`` per robot, ``[K]`` per sensing pair ``(i_k, j_k)``: robot ``i_k`` senses
``j_k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.frame import (
    elliptic_distance,
    outward_normal,
    to_formation_frame,
    to_world_frame,
)
from swarmband.fields.limiting import band_weight, perp_weight, side_sign
from swarmband.fields.ops import absolute, clip, const, hypot, maximum, select
from swarmband.fields.params import FieldParams
from swarmband.fields.perimeter import ellipse_arc_length, ellipse_perimeters

IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Outside the band, the share of the pull along the ray from the centre (the rest along
#: the normal n): 1 keeps every robot's arc coordinate on its way in, 0 is (23)'s normal,
#: which gathers robots from the middle of a long ellipse onto its flat sides
#: (docs/spacing.md).
RAY_SHARE = 0.9


def arc_coordinate(
    p: ArrayLike, center: ArrayLike, heading: ArrayLike, R_star: ArrayLike, gamma: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """``(s, P)``: each point's arc-length coordinate on the R* ellipse and its perimeter.

    The point is projected by its elliptic angle ``theta = atan2(y / gamma, x)`` (formation
    frame), and ``s`` is the arc length from the front point ``(R*, 0)`` counter-clockwise
    (the direction of the band tangent of :func:`~swarmband.fields.tangent`), wrapped to
    ``(-P/2, P/2]``: negative on the formation's right, positive on its left.

    Args:
        p: ``[n, 2]`` world positions.
        center: ``[2]`` or ``[n, 2]``; heading: scalar or ``[n]``.
        R_star, gamma: scalars or ``[n]``.

    Returns:
        ``s [n]`` and ``P`` (scalar or ``[n]``), metres.
    """
    pf = to_formation_frame(p, center, heading)
    g = np.asarray(gamma, dtype=np.float64)
    a = np.asarray(R_star, dtype=np.float64)
    theta = np.arctan2(pf[..., 1] / g, pf[..., 0])
    P = ellipse_perimeters(a, g * a)
    s = ellipse_arc_length(np.mod(theta, 2.0 * np.pi), a, g * a)
    return np.where(s > 0.5 * P, s - P, s), P


def arc_offsets(
    s_own: FloatArray, s_other: FloatArray, P: ArrayLike, closed: ArrayLike
) -> FloatArray:
    """How far along the band each sensed neighbour is from the robot: ``[K]`` metres.

    On a closed ellipse the offset is wrapped to ``[-P/2, P/2)``; on an arc it is the plain
    difference of the coordinates (the arc's back, opposite its front, is not crossed).
    """
    d = np.asarray(s_other, dtype=np.float64) - np.asarray(s_own, dtype=np.float64)
    Pa = np.asarray(P, dtype=np.float64)
    wrapped = np.mod(d + 0.5 * Pa, Pa) - 0.5 * Pa
    return np.asarray(np.where(closed, wrapped, d), dtype=np.float64)


def _nearest(owner: IntArray, dist: FloatArray, n: int, m: int) -> FloatArray:
    """``[n, m]``: for each robot the m smallest of its distances, ascending (NaN-padded)."""
    out = np.full((n, m), np.nan)
    if owner.size == 0:
        return out
    order = np.lexsort((dist, owner))
    o, d = owner[order], dist[order]
    rank = np.arange(o.size) - np.searchsorted(o, o, side="left")
    keep = rank < m
    out[o[keep], rank[keep]] = d[keep]
    return out


class ArcPairs(NamedTuple):
    """The even mode's sensing pairs, ``[K]`` each.

    Attributes:
        i: the robot of each pair.
        d: the neighbour's arc offset from it (:func:`arc_offsets`), metres.
        tie: booleans, for ``d == 0``: the neighbour counts as ahead (the larger id).
    """

    i: ArrayLike
    d: ArrayLike
    tie: ArrayLike


class Walls(NamedTuple):
    """An arc's walls seen from each robot: ``ahead [n]``, ``behind [n]`` the distances along
    the band to the wall ahead and to the wall behind, metres (negative beyond it)."""

    ahead: ArrayLike
    behind: ArrayLike


def spacing_correction(
    n: int, pairs: ArcPairs, m: int, cap: ArrayLike, walls: Walls | None = None
) -> tuple[FloatArray, BoolArray]:
    """``(Delta, lone)``: each robot's arc offset to the middle of its neighbour window.

    With ``a_1 <= ... <= a_m`` the nearest arc offsets ahead (``d > 0``, or ``d == 0`` and
    ``tie``: the coincident neighbour with the larger id counts as ahead) and ``b_k`` behind
    (``-d``), and ``w = min(m, #ahead, #behind)``::

        Delta = sum_{k < w} (a_k - b_k) / (2 w)

    A robot that senses neighbours on one side only (the others are beyond its range) takes
    a virtual one at ``cap`` on the empty side: ``Delta = +-max(cap - x_1, 0) / 2``. A robot
    that senses nobody is ``lone`` (``Delta = 0``).

    Arcs: ``walls.ahead [n]`` and ``walls.behind [n]`` are the distances along the band from
    each robot to the walls (negative beyond them). Every sensed neighbour, and the robot
    itself, is mirrored in each wall (``2 wall_ahead - d`` ahead, ``2 wall_behind + d``
    behind), so that evenly spaced robots see evenly spaced images across the end. A robot
    beyond a wall is sent back: ``Delta = +-cap``.

    Args:
        n: robots.
        pairs: the sensing pairs (:class:`ArcPairs`).
        m: neighbours per side, >= 1.
        cap: metres, the range assumed on a side where nobody is sensed (> 0), or ``[n]``.
        walls: an arc's walls (:class:`Walls`), or None for a closed ellipse.

    Returns:
        ``Delta [n]`` metres (positive: move ahead, counter-clockwise) and ``lone [n]``.
    """
    ii = np.asarray(pairs.i, dtype=np.intp)
    dd = np.asarray(pairs.d, dtype=np.float64)
    ahead = (dd > 0.0) | ((dd == 0.0) & np.asarray(pairs.tie, dtype=bool))
    a_own, a_dist = [ii[ahead]], [dd[ahead]]
    b_own, b_dist = [ii[~ahead]], [-dd[~ahead]]
    if walls is not None:
        wa = np.asarray(walls.ahead, dtype=np.float64)
        wb = np.asarray(walls.behind, dtype=np.float64)
        everyone = np.arange(n, dtype=np.intp)
        for own, off in ((ii, dd), (everyone, np.zeros(n))):
            img_a = 2.0 * wa[own] - off  # ahead of the robot when > 0
            img_b = 2.0 * wb[own] + off  # behind it when > 0
            a_own.append(own[img_a > 0.0])
            a_dist.append(img_a[img_a > 0.0])
            b_own.append(own[img_b > 0.0])
            b_dist.append(img_b[img_b > 0.0])
    A = _nearest(np.concatenate(a_own), np.concatenate(a_dist), n, m)
    B = _nearest(np.concatenate(b_own), np.concatenate(b_dist), n, m)
    a_nan, b_nan = np.isnan(A), np.isnan(B)
    na, nb = np.sum(~a_nan, axis=1), np.sum(~b_nan, axis=1)
    A0, B0 = np.where(a_nan, 0.0, A), np.where(b_nan, 0.0, B)  # the padding as 0
    w = np.minimum(na, nb)
    k = np.arange(m)[None, :]
    both = k < w[:, None]
    total = np.sum(np.where(both, A0 - B0, 0.0), axis=1)
    delta = window_middle(total, w, na, nb, A0[:, 0], B0[:, 0], cap)
    lone = (na == 0) & (nb == 0)
    if walls is not None:
        delta = beyond_walls(delta, wa, wb, cap)
        lone = lone & (wa >= 0.0) & (wb >= 0.0)
    return np.asarray(delta, dtype=np.float64), np.asarray(lone, dtype=bool)


def window_middle(total: Any, w: Any, na: Any, nb: Any, a_1: Any, b_1: Any, cap: Any) -> Any:
    """Delta, the arc offset to the middle of a robot's neighbour window (a term,
    ``swarmband.fields.ops``; shapes ``[n]`` or numbers).

    ``total`` is ``sum_{k < w} (a_k - b_k)`` over the ``w = min(m, na, nb)`` pairs of the
    window, ``na``/``nb`` the neighbours (and images) ahead and behind, ``a_1``/``b_1`` the
    nearest of each (any value where there is none)::

        Delta = total / (2 w);   w = 0: +max(cap - b_1, 0) / 2 (only behind),
                                        -max(cap - a_1, 0) / 2 (only ahead), 0 (nobody)
    """
    delta = total / maximum(2 * w, 1)
    delta = select((w == 0) & (nb > 0), 0.5 * maximum(cap - b_1, 0.0), delta)
    return select((w == 0) & (na > 0), -0.5 * maximum(cap - a_1, 0.0), delta)


def beyond_walls(delta: Any, wall_ahead: Any, wall_behind: Any, cap: Any) -> Any:
    """Delta of a robot on an arc: ``-cap`` beyond the wall ahead (``wall_ahead < 0``), ``+cap``
    beyond the one behind, else ``delta`` (a term; shapes ``[n]`` or numbers)."""
    return select(wall_ahead < 0.0, -cap, select(wall_behind < 0.0, cap, delta))


@dataclass(frozen=True)
class EvenWeights:
    """The weights of :func:`even_field`'s terms.

    Attributes:
        gain: field units per metre of Delta (k_s, > 0).
        centring: weight of the spring to the R* ellipse inside the band (>= 0).
        circulation: a constant tangential command (field units, counter-clockwise; scalar
            or ``[n]``).
        reverse: the largest backward spacing command (field units, >= 0).
        perp: the N_perp weight (0 off, 1 on, or ``[n]``); flow: +1 front, -1 back.
        approach: the pull far from the band (field units, >= 1; scalar or ``[n]``): a robot
            on its way in drives at its top speed, ``max_speed / gain``.
    """

    gain: float
    centring: float
    circulation: ArrayLike = 0.0
    reverse: float = 1.0
    perp: ArrayLike = 1.0
    flow: ArrayLike = 1.0
    approach: ArrayLike = 1.0


def even_field(
    p: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    fp: FieldParams,
    repulsion: ArrayLike,
    delta: ArrayLike,
    lone: ArrayLike,
    *,
    weights: EvenWeights,
) -> FloatArray:
    """The even-spacing field: (23)'s band attraction with a spacing term along the band.

    In the formation frame, with n the outward normal, t the band tangent, W of (17),
    ``beta = 1 - |W|`` (1 in the band, 0 far from it) and ``h`` dR_in inside R*, dR_out
    outside::

        v = [W (1 + (approach - 1) (1 - beta)) - centring beta clip((r - R*) / h, -1, 1)] m
            + [clip(gain Delta, -reverse, 1) + circulation
               + lone perp flow SGN(y) N_perp(r)] t
            + rho - beta (rho . n) n

    where ``m = unit((1 - l) n + l p / |p|)``, ``l = RAY_SHARE (1 - beta)``: the normal in the
    band, leaning towards the ray from the centre (p, formation frame) outside it; far from
    the band the pull is ``approach`` (the robot's top speed in field units) instead of 1.

    with rho the repulsion (26) summed as in (28) (world frame, given). Inside the band the
    repulsion keeps only its tangential part: the radial part is what pushes crowded robots
    onto the band's edges.

    Args:
        p: ``[n, 2]`` positions; center, heading, fp: the formation terms (as in
            :func:`~swarmband.fields.formation_field`).
        repulsion: ``[n, 2]`` world-frame repulsion of each robot.
        delta: ``[n]`` the spacing correction (metres, :func:`spacing_correction`).
        lone: ``[n]`` robots that sense nobody (they keep the paper's N_perp flow).
        weights: the terms' weights.

    Returns:
        ``[n, 2]`` world-frame field vectors.
    """
    wt = weights
    pf = to_formation_frame(p, center, heading)
    r = elliptic_distance(pf, fp.gamma)
    nrm = outward_normal(pf, fp.gamma)
    R = np.asarray(fp.R_star, dtype=np.float64)
    t = EvenTerms(
        alpha_in=fp.alpha_in, r_in=R - fp.dR_in, alpha_out=fp.alpha_out, r_out=R + fp.dR_out,
        R_star=R, dR_in=np.asarray(fp.dR_in, dtype=np.float64), dR_out=fp.dR_out,
        alpha_perp_in=fp.alpha_perp_in, alpha_perp_out=fp.alpha_perp_out, gain=wt.gain,
        centring=wt.centring, circulation=np.asarray(wt.circulation, dtype=np.float64),
        reverse=wt.reverse, approach=np.asarray(wt.approach, dtype=np.float64),
    )  # fmt: skip
    spin = (
        np.asarray(lone, dtype=np.float64)
        * np.asarray(wt.perp, dtype=np.float64)
        * np.asarray(wt.flow, dtype=np.float64)
    )
    d = np.asarray(delta, dtype=np.float64)
    with np.errstate(over="ignore"):  # far from the band N_perp's exponent is -inf: 0
        vx, vy, beta = even_vector(r, pf[..., 0], pf[..., 1], nrm[..., 0], nrm[..., 1], d,
                                   spin, t)  # fmt: skip
    v = to_world_frame(np.stack([vx, vy], axis=-1), heading)
    rho = np.asarray(repulsion, dtype=np.float64)
    n_world = to_world_frame(nrm, heading)
    rho_n = np.sum(rho * n_world, axis=-1)
    out: FloatArray = v + rho - (beta * rho_n)[..., None] * n_world
    return out


class EvenTerms(NamedTuple):
    """The constants of :func:`even_vector` (scalars or ``[n]``): the band's (R_in = r_in,
    R_out = r_out, its slopes and half-widths, the N_perp slopes) and the weights'
    (:class:`EvenWeights`)."""

    alpha_in: Any
    r_in: Any
    alpha_out: Any
    r_out: Any
    R_star: Any
    dR_in: Any
    dR_out: Any
    alpha_perp_in: Any
    alpha_perp_out: Any
    gain: Any
    centring: Any
    circulation: Any
    reverse: Any
    approach: Any


def even_vector(
    r: Any, x: Any, y: Any, nx: Any, ny: Any, delta: Any, spin: Any, t: Any
) -> tuple[Any, Any, Any]:
    """The even field without its repulsion, formation frame (a term; see
    :func:`even_field` for the equation): ``(v_x, v_y, beta)``.

    ``r`` the elliptic distance, ``(x, y)`` the position and ``(nx, ny)`` the unit outward
    normal in the formation frame, ``delta`` the spacing correction (m), ``spin`` the lone
    robot's ``lone perp flow`` (0 for a robot that senses somebody), ``t`` the
    :class:`EvenTerms`; shapes ``[...]`` or numbers.
    """
    one = const(1.0, r)
    w = band_weight(r, t.alpha_in, t.r_in, t.alpha_out, t.r_out)
    beta = one - absolute(w)
    h = select(r < t.R_star, t.dR_in, t.dR_out)
    far = one + (t.approach - one) * (one - beta)
    radial = w * far - t.centring * beta * clip((r - t.R_star) / h, -one, one)
    lone_flow = (
        spin * side_sign(y, t.alpha_perp_out) * perp_weight(r, t.R_star, t.alpha_perp_in,
                                                          t.alpha_perp_out)
    )  # fmt: skip
    along = clip(t.gain * delta, -t.reverse, one) + t.circulation + lone_flow
    # m, the pull: the normal in the band, leaning towards the ray from the centre outside
    # it (the ray keeps the robot's arc coordinate on its way in; the normal alone gathers
    # robots from the middle of a long ellipse onto its flat sides).
    tiny = const(1e-12, r)
    ray = maximum(hypot(x, y), tiny)
    lean = RAY_SHARE * (one - beta)
    mx = (one - lean) * nx + lean * (x / ray)
    my = (one - lean) * ny + lean * (y / ray)
    size = maximum(hypot(mx, my), tiny)
    # the tangent is (-ny, nx)
    return radial * (mx / size) + along * -ny, radial * (my / size) + along * nx, beta
