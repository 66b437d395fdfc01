"""The surface, the formation frame and the elliptic distance: (1)-(3), (8)-(10), (15)-(16).

Convention (errata E1, E2, E11 in docs/errata.md): the formation's x-axis points along its
heading phi; a point's formation-frame coordinates are ``R(-phi) (p - c)``; the R* ellipse has
semi-axes ``A = R*`` along x and ``B = gamma R*`` along y, so the elliptic distance is
``r = sqrt(x^2 + (y / gamma)^2)`` and ``r = R*`` on the R* ellipse.
"""

from __future__ import annotations

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray


def to_formation_frame(p: ArrayLike, center: ArrayLike, heading: ArrayLike) -> FloatArray:
    """Rotated coordinates of (3), corrected: ``R(-phi) (p - c)``.

    The paper's (3) rotates by +phi; a formation whose x-axis points along heading phi needs
    the inverse rotation (erratum E2).

    Args:
        p: positions, ``[..., 2]``.
        center: formation centre, ``[2]`` or broadcastable to ``p``.
        heading: phi in radians, scalar or ``[...]`` (one per row of ``p``).

    Returns:
        ``[..., 2]`` coordinates in the formation frame.
    """
    d = np.asarray(p, dtype=np.float64) - np.asarray(center, dtype=np.float64)
    phi = np.asarray(heading, dtype=np.float64)
    c, s = np.cos(phi), np.sin(phi)
    x = c * d[..., 0] + s * d[..., 1]
    y = -s * d[..., 0] + c * d[..., 1]
    return np.stack([x, y], axis=-1)


def from_formation_frame(pf: ArrayLike, center: ArrayLike, heading: ArrayLike) -> FloatArray:
    """Where a point of the formation frame is in the world: ``c + R(phi) pf``, the inverse
    of :func:`to_formation_frame` (a surface's centre placed by its offset from the swarm's,
    (5)).

    Args:
        pf: formation-frame coordinates, ``[..., 2]``.
        center: formation centre, ``[2]`` or broadcastable to ``pf``.
        heading: phi in radians, scalar or ``[...]``.

    Returns:
        ``[..., 2]`` world positions.
    """
    v = np.asarray(pf, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64)
    phi = np.asarray(heading, dtype=np.float64)
    co, s = np.cos(phi), np.sin(phi)
    return np.stack(
        [c[..., 0] + co * v[..., 0] - s * v[..., 1], c[..., 1] + s * v[..., 0] + co * v[..., 1]],
        axis=-1,
    )


def to_world_frame(v: ArrayLike, heading: ArrayLike) -> FloatArray:
    """Rotate formation-frame vectors back to the world frame: ``R(phi) v``.

    Args:
        v: vectors in the formation frame, ``[..., 2]``.
        heading: phi in radians, scalar or ``[...]``.

    Returns:
        ``[..., 2]`` world-frame vectors.
    """
    v = np.asarray(v, dtype=np.float64)
    phi = np.asarray(heading, dtype=np.float64)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def elliptic_distance(pf: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """The distance r of (15)-(16), corrected: ``r = sqrt(x^2 + (y / gamma)^2)``.

    Printed as ``sqrt(x^2 + gamma^2 y^2)``, which with gamma = B/A < 1 makes the ellipse wider
    in y, against Table I and Section V (erratum E1). ``hypot`` keeps it exact for
    coordinates of 1e7 m and tiny ones alike.

    Args:
        pf: formation-frame positions, ``[..., 2]``.
        gamma: axis ratio B/A, scalar or ``[...]``.

    Returns:
        ``[...]`` elliptic distances, ``r = R*`` on the R* ellipse (4), (10).
    """
    pf = np.asarray(pf, dtype=np.float64)
    r: FloatArray = np.hypot(pf[..., 0], pf[..., 1] / np.asarray(gamma, dtype=np.float64))
    return r


def surface(pf: ArrayLike, alpha: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """The bivariate normal "hill" f of (1), with the corrected gamma: ``exp(-alpha r^2)``.

    Args:
        pf: formation-frame positions, ``[..., 2]``.
        alpha: spread of the hill, scalar or ``[...]``.
        gamma: axis ratio B/A.

    Returns:
        ``[...]`` values in (0, 1].
    """
    r = elliptic_distance(pf, gamma)
    return np.exp(-np.asarray(alpha, dtype=np.float64) * r * r)


def surface_gradient(pf: ArrayLike, alpha: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """The gradient (d_x, d_y) of (2) in the formation frame: ``-2 alpha f (x, y / gamma^2)``.

    It points towards the centre (G+, Section III-A) and vanishes far away with f, which is
    why the field uses the normalised direction of :func:`outward_normal` (erratum E11).

    Args:
        pf: formation-frame positions, ``[..., 2]``.
        alpha: spread of the hill.
        gamma: axis ratio B/A.

    Returns:
        ``[..., 2]`` gradient vectors.
    """
    pf = np.asarray(pf, dtype=np.float64)
    g = np.asarray(gamma, dtype=np.float64)
    f = surface(pf, alpha, gamma)
    k = -2.0 * np.asarray(alpha, dtype=np.float64) * f
    return np.stack([k * pf[..., 0], k * pf[..., 1] / (g * g)], axis=-1)


def outward_normal(pf: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """The unit direction of (8)-(9): the outward normal of the ellipse through the point.

    ``grad(r) / |grad(r)|`` with ``grad(r) ∝ (x, y / gamma^2)``: the normalised negative of
    (2)'s gradient, so its length is one at any distance (erratum E11). At the centre
    itself, where no direction exists, it is the zero vector, as in (8).

    Args:
        pf: formation-frame positions, ``[..., 2]``.
        gamma: axis ratio B/A.

    Returns:
        ``[..., 2]`` unit vectors (zero at the centre).
    """
    pf = np.asarray(pf, dtype=np.float64)
    g = np.asarray(gamma, dtype=np.float64)
    return unit(np.stack([pf[..., 0], pf[..., 1] / (g * g)], axis=-1))


def unit(v: ArrayLike) -> FloatArray:
    """Vectors ``[..., 2]`` scaled to length one; the zero vector stays zero.

    Divides by the larger component first, so that the length neither overflows nor loses
    precision for subnormal components.
    """
    v = np.asarray(v, dtype=np.float64)
    m = np.maximum(np.abs(v[..., 0]), np.abs(v[..., 1]))
    ok = m > 0.0
    s = v / np.where(ok, m, 1.0)[..., None]
    norm = np.where(ok, np.hypot(s[..., 0], s[..., 1]), 1.0)
    return np.where(ok[..., None], s / norm[..., None], 0.0)


def tangent(n: ArrayLike) -> FloatArray:
    """The direction along the band: the normal turned by +90 degrees, ``(-n_y, n_x)``.

    The paper's ``(d_x, -d_y)`` is not perpendicular to ``(d_x, d_y)`` (erratum E4). With the
    counter-clockwise tangent and SGN of (21), the flow runs to the front (+x) of the
    formation.

    Args:
        n: unit normals, ``[..., 2]``.

    Returns:
        ``[..., 2]`` unit tangents.
    """
    n = np.asarray(n, dtype=np.float64)
    return np.stack([-n[..., 1], n[..., 0]], axis=-1)
