"""How a line formation holds its path: each robot's crossings of the major axis."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from swarmband.sim.trajectory import Trajectory


def path_crossings(traj: Trajectory, since: float, hysteresis: float) -> npt.NDArray[np.intp]:
    """``[N]`` how often each robot crossed the formation's major axis (its path, for a line
    formation (30) whose centre moves along it) from ``t >= since`` on: the changes of the
    sign of its formation-frame ``y``, a side counted only where ``|y| > hysteresis``
    metres, so that a robot sitting on the axis is not counted for rounding. The zigzag of
    Section IV-C is a robot that keeps crossing.

    Raises:
        ValueError: a negative or non-finite ``hysteresis``.
    """
    if not (np.isfinite(hysteresis) and hysteresis >= 0.0):
        raise ValueError(f"hysteresis = {hysteresis!r} is not allowed: must be metres >= 0")
    y = traj.formation_frame()[traj.t >= since, :, 1]
    out = np.zeros(y.shape[1], dtype=np.intp)
    for k in range(y.shape[1]):
        sides = np.sign(y[:, k])[np.abs(y[:, k]) > hysteresis]
        out[k] = int(np.count_nonzero(sides[1:] != sides[:-1]))
    return out
