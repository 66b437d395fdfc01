"""The controller: one robot's velocity vector, and the same for the whole swarm at once.

Both call the same layer-0 function, :func:`swarmband.fields.combined_field` ((23), (28),
(30)), so a robot in the field and the simulator compute the same vectors.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from swarmband.control.sensing import sense, within
from swarmband.fields import combined_field
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.formations import Formation

Flow = Literal["front", "back"]


def flow_sign(flow: Flow) -> float:
    """+1 for a band flow towards the formation's front (+x), -1 towards its back."""
    if flow == "front":
        return 1.0
    if flow == "back":
        return -1.0
    raise ValueError(f"flow = {flow!r} is not allowed: must be 'front' or 'back'")


def robot_velocity(
    position: ArrayLike,
    neighbours: ArrayLike,
    formation: Formation,
    *,
    sensing_radius: float = np.inf,
    perp: bool = True,
    flow: Flow = "front",
    obstacles: ArrayLike | None = None,
) -> FloatArray:
    """What one robot computes: its field vector from its own and its neighbours' positions.

    Args:
        position: the robot's world position, ``[2]``.
        neighbours: positions it heard from other members, ``[m, 2]`` (m may be 0); those
            beyond ``sensing_radius`` are ignored.
        formation: the formation it steers to.
        sensing_radius: metres.
        perp: whether the N_perp band flow is on (Section V-A switches it off once spread).
        flow: direction of the SGN flow along the band.
        obstacles: further positions to avoid, ``[k, 2]``, seen at any range.

    Returns:
        ``[2]`` the velocity vector of (28) (or (30) for a line), before any vehicle model.
    """
    p = np.asarray(position, dtype=np.float64).reshape(1, 2)
    q = within(p[0], neighbours, sensing_radius)
    if obstacles is not None:
        q = np.concatenate([q, np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)])
    v = combined_field(
        p,
        formation.center,
        formation.heading,
        formation.field_params(),
        q,
        perp=float(perp),
        flow=flow_sign(flow),
        line=formation.is_line,
    )
    out: FloatArray = v[0]
    return out


def swarm_velocity(
    positions: ArrayLike,
    formation: Formation,
    *,
    sensing_radius: float = np.inf,
    perp: bool | ArrayLike = True,
    flow: Flow = "front",
    active: ArrayLike | None = None,
    obstacles: ArrayLike | None = None,
) -> FloatArray:
    """Every robot's vector at once, from one snapshot (a synchronous step).

    Args:
        positions: ``[n, 2]`` world positions.
        formation: the formation all robots steer to.
        sensing_radius: metres; each robot sees only the members within it.
        perp: N_perp on/off, for all or ``[n]`` per robot.
        flow: direction of the SGN flow.
        active: ``[n]``; inactive robots are neither seen nor given a vector (zero rows).
        obstacles: ``[k, 2]`` positions every robot avoids.

    Returns:
        ``[n, 2]`` the same vectors :func:`robot_velocity` gives each robot.
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    mask = sense(p, sensing_radius, active)
    q = p
    if obstacles is not None:
        obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)
        q = np.concatenate([p, obs])
        mask = np.concatenate([mask, np.ones((p.shape[0], obs.shape[0]), dtype=bool)], axis=1)
    perp_w = np.asarray(perp, dtype=np.float64)
    v = combined_field(
        p,
        formation.center,
        formation.heading,
        formation.field_params(),
        q,
        mask,
        perp=perp_w,
        flow=flow_sign(flow),
        line=formation.is_line,
    )
    if active is not None:
        v = np.where(np.asarray(active, dtype=bool)[:, None], v, 0.0)
    return v
