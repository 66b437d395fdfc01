"""One robot's controller call, compiled: for a microcontroller-class control loop.

``robot_velocity_fast(position, neighbours, packed)`` is ``swarmband.control.robot_velocity``
(equal to 1e-12) at about a microsecond per call from Python with ten neighbours; the
compiled function it calls, :func:`robot_kernel`, takes plain numbers and arrays and can be
called from other Numba code.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.fields import Flow
from swarmband.kernels._dense import robot_kernel, robot_kernel_ids
from swarmband.kernels._pack import FormationLike, pack_formation

__all__ = ["pack_robot", "robot_kernel", "robot_kernel_ids", "robot_velocity_fast"]

_EMPTY = np.zeros((0, 2), dtype=np.float64)


def pack_robot(
    formation: FormationLike,
    *,
    sensing_radius: float = math.inf,
    perp: bool = True,
    flow: Flow = "front",
) -> npt.NDArray[np.float64]:
    """A formation and the robot's sensing settings as the packed ``[N_PARAMS]`` float64 array
    :func:`robot_velocity_fast` takes (pack once, call every control period)."""
    return pack_formation(formation, sensing_radius=sensing_radius, perp=perp, flow=flow)


def robot_velocity_fast(
    position: Any,
    neighbours: Any,
    formation_params_packed: npt.NDArray[np.float64],
    robot_id: int | None = None,
    neighbour_ids: Any = None,
) -> tuple[float, float]:
    """One robot's field vector ``(vx, vy)``, as ``control.robot_velocity`` computes it.

    Args:
        position: the robot's world position ``(x, y)``.
        neighbours: ``[m, 2]`` float64 positions heard from other members (m may be 0); those
            beyond the packed sensing radius are ignored.
        formation_params_packed: from :func:`pack_robot` (float64).
        robot_id, neighbour_ids: the robot's id and the neighbours' ``[m]`` ids: a neighbour
            at the robot's very position pushes it by the tie-break of E23. Without them such
            a neighbour is ignored. The inputs are not checked (this is the fast call).

    Returns:
        ``(vx, vy)`` before any vehicle model.
    """
    nb = neighbours
    if not isinstance(nb, np.ndarray) or nb.dtype != np.float64 or nb.ndim != 2:
        nb = np.asarray(nb, dtype=np.float64).reshape(-1, 2) if len(nb) else _EMPTY
    if robot_id is None:
        vx, vy = robot_kernel(float(position[0]), float(position[1]), nb,
                              formation_params_packed)
    else:
        ids = np.ascontiguousarray(neighbour_ids, dtype=np.int64).reshape(-1)
        vx, vy = robot_kernel_ids(float(position[0]), float(position[1]), nb,
                                  formation_params_packed, int(robot_id), ids)
    return float(vx), float(vy)
