"""What a learning agent sees and is rewarded for: each robot's observation and reward terms
from one step of the engine, as pure functions of the state and the step's snapshot.

Observation of robot i (float32, ``[obs_dim]`` with ``obs_dim = 10 + 3 K``), all in robot
i's own formation frame (the frame of the formation it steers to, (3)):

====== ===================================================================================
index  what
====== ===================================================================================
0, 1   its position ``(x, y)`` (its own GPS fix) relative to the formation centre (m)
2, 3   ``cos``, ``sin`` of its heading relative to the formation heading
4      its speed (m/s)
5-9    its formation: R* (m), gamma (B / A), dR_in, dR_out, dR_avoid (m)
10-    its K nearest sensed neighbours, nearest first, each ``(dx, dy, mask)``: the
       offset (m) from the robot to where it heard the neighbour, and 1; zeros where it
       senses fewer than K
====== ===================================================================================

A robot senses the members it heard from (within the comms timeout) within its sensing
radius; an inactive robot (not joined yet, or failed) observes itself and no neighbour.

Reward terms of robot i (per step; :class:`Weights` sums them):

- ``band``: 1 where it is in its formation's band ``R_in <= r <= R_out`` (11), else 0;
- ``gap``: ``min(|d - g| / g, 1)``, d the distance to its nearest sensed neighbour and g the
  even gap (the perimeter of (29) over the active members); 1 where it senses nobody;
- ``contact``: 1 where another active robot is closer than the two robots' radii.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from swarmband.fields import elliptic_distance, to_formation_frame
from swarmband.sim.backends import Snapshot

Array = npt.NDArray[np.float64]

#: The neighbours each robot observes by default.
NEIGHBOURS = 6
#: Observation entries before the neighbours.
OWN = 10


def obs_dim(neighbours: int) -> int:
    """The length of one robot's observation with ``neighbours`` neighbours."""
    return OWN + 3 * neighbours


Weight = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


class Weights(BaseModel):
    """The weights of the reward terms: ``band * band - gap * gap - contact * contact``
    (each a finite number >= 0; a ``ValueError`` otherwise)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    band: Weight = 1.0
    gap: Weight = 0.5
    contact: Weight = 5.0


def _rows(x: object, n: int, tail: tuple[int, ...] = ()) -> Array:
    return np.broadcast_to(np.asarray(x, dtype=np.float64), (n, *tail))


@dataclass(frozen=True)
class Frames:
    """Each robot's formation, ``[n]`` (centre ``[n, 2]``): where its observation is taken."""

    center: Array
    heading: Array
    R_star: Array
    gamma: Array
    dR_in: Array
    dR_out: Array
    dR_avoid: Array

    @classmethod
    def of(cls, snap: Snapshot) -> Frames:
        tg, n = snap.targets, snap.fixes.shape[0]
        fp = tg.fp
        return cls(
            center=_rows(tg.center, n, (2,)), heading=_rows(tg.heading, n),
            R_star=_rows(fp.R_star, n), gamma=_rows(fp.gamma, n), dR_in=_rows(fp.dR_in, n),
            dR_out=_rows(fp.dR_out, n), dR_avoid=_rows(fp.dR_avoid, n),
        )  # fmt: skip


def sensed(snap: Snapshot, sensing_radius: float) -> tuple[Array, npt.NDArray[np.bool_]]:
    """``(offsets [n, n, 2], seen [n, n])``: where robot i heard robot j, relative to its
    own fix, and whether it senses j (heard within the timeout, within ``sensing_radius``,
    not itself; nothing for an inactive robot)."""
    n = snap.fixes.shape[0]
    heard = snap.heard
    q = heard.positions if not heard.shared else np.broadcast_to(heard.positions, (n, n, 2))
    fresh = heard.fresh if not heard.shared else np.broadcast_to(heard.fresh, (n, n))
    off = q - snap.fixes[:, None, :]
    d = np.hypot(off[..., 0], off[..., 1])
    seen = fresh & (d <= sensing_radius) & ~np.eye(n, dtype=bool) & snap.active[:, None]
    return off, seen


def observations(
    state: Array, snap: Snapshot, *, neighbours: int, sensing_radius: float
) -> npt.NDArray[np.float32]:
    """Every robot's observation, ``[n, obs_dim(neighbours)]`` float32 (module docstring),
    from the state ``[n, 4]`` ``(x, y, heading, speed)`` and the step's snapshot."""
    fr = Frames.of(snap)
    shape = np.stack([fr.R_star, fr.gamma, fr.dR_in, fr.dR_out, fr.dR_avoid], axis=-1)
    off, seen = sensed(snap, sensing_radius) if neighbours else (None, None)
    return observe(snap.fixes, state[:, 2], state[:, 3], fr.center, fr.heading, shape, off,
                   seen, neighbours)  # fmt: skip


def observe(
    fix: Array, heading: Array, speed: Array, center: Array, frame_heading: Array, shape: Array,
    off: Array | None, seen: npt.NDArray[np.bool_] | None, neighbours: int,
) -> npt.NDArray[np.float32]:
    """The observations of :func:`observations` from their parts, for any leading shape
    ``[...]`` (one swarm, or B of them): each robot's fix ``[..., n, 2]``, heading and speed
    ``[..., n]``, its formation's centre ``[..., n, 2]``, heading ``[..., n]`` and shape
    ``[..., n, 5]`` (R*, gamma, dR_in, dR_out, dR_avoid), and whom it senses where (``off``
    ``[..., n, n, 2]``, ``seen`` ``[..., n, n]``; None with ``neighbours = 0``).
    Returns ``[..., n, obs_dim]`` float32."""
    lead = fix.shape[:-1]
    out = np.zeros((*lead, obs_dim(neighbours)), dtype=np.float64)
    out[..., 0:2] = to_formation_frame(fix, center, frame_heading)  # its own GPS fix
    rel = heading - frame_heading
    out[..., 2], out[..., 3], out[..., 4] = np.cos(rel), np.sin(rel), speed
    out[..., 5:10] = shape
    if neighbours and off is not None and seen is not None:
        d = np.where(seen, np.hypot(off[..., 0], off[..., 1]), np.inf)
        order = np.argsort(d, axis=-1, kind="stable")[..., :neighbours]
        near = np.take_along_axis(off, order[..., None], axis=-2)
        # the offsets [..., n, K, 2] turned into each robot's formation frame
        local = to_formation_frame(near, (0.0, 0.0), frame_heading[..., None])
        mask = np.isfinite(np.take_along_axis(d, order, axis=-1))
        block = np.zeros((*lead, neighbours, 3))  # fewer robots than K: the rest stay zeros
        m = order.shape[-1]
        block[..., :m, :2] = np.where(mask[..., None], local, 0.0)
        block[..., :m, 2] = mask
        out[..., OWN:] = block.reshape(*lead, 3 * neighbours)
    return out.astype(np.float32)


def reward_terms(
    state: Array, snap: Snapshot, *, sensing_radius: float, vehicle_radius: Array
) -> dict[str, Array]:
    """Each robot's reward terms ``{"band", "gap", "contact"}``, ``[n]`` each (module
    docstring); 0 for an inactive robot."""
    fr = Frames.of(snap)
    off, seen = sensed(snap, sensing_radius)
    return score(state[:, :2], fr.center, fr.heading,
                 np.stack([fr.R_star, fr.gamma, fr.dR_in, fr.dR_out], axis=-1), off, seen,
                 np.asarray(vehicle_radius, dtype=np.float64), snap.active)  # fmt: skip


def score(
    p: Array, center: Array, frame_heading: Array, shape: Array, off: Array,
    seen: npt.NDArray[np.bool_], vehicle_radius: Array, active: npt.NDArray[np.bool_],
) -> dict[str, Array]:
    """The reward terms of :func:`reward_terms` from their parts, for any leading shape
    ``[...]``: positions ``[..., n, 2]``, each robot's formation centre ``[..., n, 2]``,
    heading ``[..., n]`` and shape ``[..., n, 4]`` (R*, gamma, dR_in, dR_out), whom it senses
    where (``off`` ``[..., n, n, 2]``, ``seen`` ``[..., n, n]``), the radii (scalar or
    ``[n]``) and ``active`` ``[..., n]``. Returns ``[..., n]`` each."""
    n = p.shape[-2]
    R, g, dR_in, dR_out = (shape[..., k] for k in range(4))
    pf = to_formation_frame(p, center, frame_heading)
    r = elliptic_distance(pf, g)
    band = ((r >= R - dR_in) & (r <= R + dR_out)).astype(np.float64)
    d = np.where(seen, np.hypot(off[..., 0], off[..., 1]), np.inf).min(axis=-1, initial=np.inf)
    members = np.maximum(active.sum(axis=-1, keepdims=True), 1)
    b = g * R
    dd = R - b  # the gap of (29): the perimeter of ellipse_perimeter over the members
    gap_target = math.pi * np.sqrt(2.0 * (R * R + b * b) - dd * dd / 2.0) / members
    gap = np.where(np.isfinite(d), np.minimum(np.abs(d - gap_target) / gap_target, 1.0), 1.0)
    diff = p[..., :, None, :] - p[..., None, :, :]
    true = np.hypot(diff[..., 0], diff[..., 1])
    radii = np.broadcast_to(vehicle_radius, (n,))
    close = (
        (true < radii[:, None] + radii[None, :]) & active[..., None, :]
        & ~np.eye(n, dtype=bool)
    )  # fmt: skip
    contact = close.any(axis=-1).astype(np.float64)
    return {
        "band": np.where(active, band, 0.0),
        "gap": np.where(active, gap, 0.0),
        "contact": np.where(active, contact, 0.0),
    }


def rewards(terms: dict[str, Array], weights: Weights) -> Array:
    """``[n]`` the weighted sum of :func:`reward_terms`."""
    out: Array = (
        weights.band * terms["band"] - weights.gap * terms["gap"]
        - weights.contact * terms["contact"]
    )  # fmt: skip
    return out
