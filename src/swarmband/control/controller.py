"""The controller: one robot's velocity vector, and the same for the whole swarm at once.

Both call the same layer-0 function, :func:`swarmband.fields.combined_field` ((23), (28),
(30)), so a robot in the field and the simulator compute the same vectors.
"""

from __future__ import annotations

import numpy as np

from swarmband.control import _validate as check
from swarmband.control._validate import IntArray
from swarmband.control.sensing import sense_mask, within_mask
from swarmband.fields import combined_field
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.flow import Flow, flow_sign
from swarmband.formations import Formation

__all__ = ["Flow", "flow_sign", "robot_velocity", "swarm_velocity"]


def _obstacle_ids(k: int) -> IntArray:
    """The ids obstacles take in the tie-break of coincident points (E23): ``-1 .. -k``, never
    a robot's (robots' ids are non-negative)."""
    return -1 - np.arange(k, dtype=np.int64)


def robot_velocity(
    position: ArrayLike,
    neighbours: ArrayLike,
    formation: Formation,
    *,
    sensing_radius: float = np.inf,
    perp: bool | float = True,
    flow: Flow = "front",
    obstacles: ArrayLike | None = None,
    robot_id: int | None = None,
    neighbour_ids: ArrayLike | None = None,
) -> FloatArray:
    """What one robot computes: its field vector from its own and its neighbours' positions.

    A neighbour at the robot's very position has no offset to push along (E23). With
    ``robot_id`` and ``neighbour_ids`` it pushes the robot with full strength S_avoid(0) along
    :func:`~swarmband.fields.tie_direction` of the pair (the neighbour, running the same
    controller, is pushed the opposite way), exactly as :func:`swarm_velocity` pushes robot
    ``robot_id``; without ids it contributes nothing (it cannot be told from the robot
    itself). An obstacle k at the robot's very position pushes it along
    ``tie_direction(robot_id, -1 - k)`` (robot_id 0 when not given).

    Args:
        position: the robot's world position, ``[2]``.
        neighbours: positions it heard from other members, ``[m, 2]`` (``[]`` for none);
            those beyond ``sensing_radius`` are ignored.
        formation: the formation it steers to.
        sensing_radius: metres, > 0 (``inf``: every neighbour).
        perp: whether the N_perp band flow is on (Section V-A switches it off once spread),
            or its weight in [0, 1].
        flow: direction of the SGN flow along the band, ``"front"`` or ``"back"``.
        obstacles: further positions to avoid, ``[k, 2]``, seen at any range.
        robot_id: the robot's id, a non-negative integer (its index in the swarm).
        neighbour_ids: ``[m]`` the neighbours' ids, in the order of ``neighbours``.

    Returns:
        ``[2]`` the velocity vector of (28) (or (30) for a line), before any vehicle model.

    Raises:
        ValueError: a position not of shape ``[2]``, neighbours or obstacles not ``[m, 2]``,
            a coordinate that is not finite or beyond 1e9 m, a sensing radius that is not a
            number > 0, perp outside [0, 1], a flow other than "front" / "back", a formation
            that is not a :class:`~swarmband.Formation`, or ids that are not non-negative
            integers (one per neighbour, given with robot_id).
    """
    p = check.position(position)
    nb = check.points(neighbours, "neighbours")
    f = check.formation(formation)
    radius = check.radius(sensing_radius)
    weight = check.perp(perp, None)
    sign = flow_sign(flow)
    obs = np.zeros((0, 2)) if obstacles is None else check.points(obstacles, "obstacles")
    rid, nids = check.robot_ids(robot_id, neighbour_ids, nb.shape[0])
    seen = within_mask(p, nb, radius)
    q = np.concatenate([nb[seen], obs])
    # Without ids every neighbour shares the robot's id 0: at distance 0 it is "itself".
    own = 0 if rid is None else rid
    heard = np.zeros(int(seen.sum()), dtype=np.int64) if nids is None else nids[seen]
    v = combined_field(
        p[None, :],
        f.center,
        f.heading,
        f.field_params(),
        q,
        perp=weight,
        flow=sign,
        line=f.is_line,
        p_ids=np.array([own], dtype=np.int64),
        q_ids=np.concatenate([heard, _obstacle_ids(obs.shape[0])]),
        sqrt_avoid=f.avoid == "sqrt",
    )
    out: FloatArray = v[0]
    return out


def swarm_velocity(
    positions: ArrayLike,
    formation: Formation,
    *,
    sensing_radius: float = np.inf,
    perp: bool | float | ArrayLike = True,
    flow: Flow = "front",
    active: ArrayLike | None = None,
    obstacles: ArrayLike | None = None,
) -> FloatArray:
    """Every robot's vector at once, from one snapshot (a synchronous step).

    Robot i has the id i: two robots at the very same point push each other with full
    strength S_avoid(0) along :func:`~swarmband.fields.tie_direction` ``(i, j)`` and its
    opposite (E23), and obstacle k pushes a robot at its very position along
    ``tie_direction(i, -1 - k)``.

    Args:
        positions: ``[n, 2]`` world positions (n may be 0).
        formation: the formation all robots steer to.
        sensing_radius: metres, > 0; each robot sees only the members within it (``inf``:
            all).
        perp: N_perp on/off (or its weight in [0, 1]), for all or ``[n]`` per robot.
        flow: direction of the SGN flow, ``"front"`` or ``"back"``.
        active: ``[n]`` booleans; inactive robots are neither seen nor given a vector (zero
            rows).
        obstacles: ``[k, 2]`` positions every robot avoids, seen at any range.

    Returns:
        ``[n, 2]`` the same vectors :func:`robot_velocity` gives each robot.

    Raises:
        ValueError: positions not of shape ``[n, 2]``, obstacles not ``[k, 2]``, a
            coordinate that is not finite or beyond 1e9 m, a sensing radius that is not a
            number > 0, perp not a weight in [0, 1] (or ``[n]`` of them), active not ``[n]``
            booleans, a flow other than "front" / "back", or a formation that is not a
            :class:`~swarmband.Formation`.
    """
    p = check.positions(positions)
    n = p.shape[0]
    f = check.formation(formation)
    radius = check.radius(sensing_radius)
    weight = check.perp(perp, n)
    sign = flow_sign(flow)
    act = None if active is None else check.booleans(active, n)
    obs = np.zeros((0, 2)) if obstacles is None else check.points(obstacles, "obstacles")
    mask = sense_mask(p, radius, act)
    q = np.concatenate([p, obs])
    mask = np.concatenate([mask, np.ones((n, obs.shape[0]), dtype=bool)], axis=1)
    ids = np.arange(n, dtype=np.int64)
    v = combined_field(
        p,
        f.center,
        f.heading,
        f.field_params(),
        q,
        mask,
        perp=weight,
        flow=sign,
        line=f.is_line,
        p_ids=ids,
        q_ids=np.concatenate([ids, _obstacle_ids(obs.shape[0])]),
        sqrt_avoid=f.avoid == "sqrt",
    )
    if act is not None:
        v = np.where(act[:, None], v, 0.0)
    return v
