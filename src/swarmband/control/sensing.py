"""Neighbour sensing: which members each robot sees (Section V: only those within a radius)."""

from __future__ import annotations

from typing import Any

import numpy as np

from swarmband.control import _validate as check
from swarmband.fields._types import ArrayLike

BoolArray = np.ndarray[Any, np.dtype[np.bool_]]
FloatLike = np.ndarray[Any, np.dtype[np.float64]]


def sense(positions: ArrayLike, radius: float, active: ArrayLike | None = None) -> BoolArray:
    """The sensing mask of a swarm: ``mask[i, j]`` is True where robot i senses robot j.

    A robot never senses itself, an inactive robot senses and is sensed by nobody, and a
    neighbour exactly at the radius is sensed.

    Args:
        positions: ``[n, 2]`` world positions (n may be 0), finite, metres.
        radius: sensing radius in metres, > 0 (``inf`` for all).
        active: ``[n]`` booleans; None for all active.

    Returns:
        ``[n, n]`` boolean mask.

    Raises:
        ValueError: positions not of shape ``[n, 2]``, not finite or beyond 1e9 m; a radius
            that is not a number > 0; ``active`` not ``[n]`` booleans.
    """
    p = check.positions(positions)
    r = check.radius(radius, "radius")
    a = None if active is None else check.booleans(active, p.shape[0])
    return sense_mask(p, r, a)


def sense_mask(p: FloatLike, radius: float, active: BoolArray | None = None) -> BoolArray:
    """:func:`sense` without the checks of its inputs: ``p`` ``[n, 2]`` float64, ``active``
    ``[n]`` bool or None (for callers that have checked them)."""
    d = p[:, None, :] - p[None, :, :]
    mask = np.hypot(d[..., 0], d[..., 1]) <= radius
    np.fill_diagonal(mask, False)
    if active is not None:
        mask &= active[:, None] & active[None, :]
    return mask


def within(position: ArrayLike, others: ArrayLike, radius: float) -> FloatLike:
    """The rows of ``others`` within ``radius`` of ``position`` (a neighbour exactly at the
    radius is within it).

    Args:
        position: ``[2]`` the robot's position, metres.
        others: ``[m, 2]`` positions (``[]`` for none).
        radius: metres, > 0 (``inf`` for all).

    Returns:
        ``[k, 2]`` the rows of ``others`` within the radius, in their order.

    Raises:
        ValueError: a position not of shape ``[2]``, others not ``[m, 2]``, a coordinate
            that is not finite or beyond 1e9 m, or a radius that is not a number > 0.
    """
    p = check.position(position)
    o = check.points(others, "others")
    r = check.radius(radius, "radius")
    return o[within_mask(p, o, r)]


def within_mask(p: FloatLike, others: FloatLike, radius: float) -> BoolArray:
    """``[m]``: which rows of ``others`` ``[m, 2]`` lie within ``radius`` of ``p`` ``[2]``
    (unchecked inputs, float64)."""
    d = others - p
    out: BoolArray = np.hypot(d[:, 0], d[:, 1]) <= radius
    return out
