"""Neighbour sensing: which members each robot sees (Section V: only those within a radius)."""

from __future__ import annotations

from typing import Any

import numpy as np

from swarmband.fields._types import ArrayLike

BoolArray = np.ndarray[Any, np.dtype[np.bool_]]
FloatLike = np.ndarray[Any, np.dtype[np.float64]]


def sense(positions: ArrayLike, radius: float, active: ArrayLike | None = None) -> BoolArray:
    """The sensing mask of a swarm: ``mask[i, j]`` is True where robot i senses robot j.

    A robot never senses itself, an inactive robot senses and is sensed by nobody, and a
    neighbour exactly at the radius is sensed.

    Args:
        positions: ``[n, 2]`` world positions.
        radius: sensing radius in metres (``inf`` for all).
        active: ``[n]`` booleans; None for all active.

    Returns:
        ``[n, n]`` boolean mask.
    """
    p = np.asarray(positions, dtype=np.float64)
    d = p[:, None, :] - p[None, :, :]
    mask = np.hypot(d[..., 0], d[..., 1]) <= radius
    np.fill_diagonal(mask, False)
    if active is not None:
        a = np.asarray(active, dtype=bool)
        mask &= a[:, None] & a[None, :]
    return mask


def within(position: ArrayLike, others: ArrayLike, radius: float) -> FloatLike:
    """The rows of ``others`` ``[m, 2]`` within ``radius`` of ``position`` ``[2]``."""
    o = np.asarray(others, dtype=np.float64).reshape(-1, 2)
    d = o - np.asarray(position, dtype=np.float64)
    return o[np.hypot(d[:, 0], d[:, 1]) <= radius]
