"""Shared aliases and small helpers of the metrics package."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from swarmband.fields import to_formation_frame
from swarmband.sim.trajectory import Trajectory

FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
IntArray: TypeAlias = npt.NDArray[np.intp]

NAN = float("nan")


def step_index(traj: Trajectory, step: int) -> int:
    """A recorded step's index, negative values counting from the end (``-1`` = last step).

    Raises:
        IndexError: if the trajectory has no such step.
    """
    T = traj.n_steps
    k = step + T if step < 0 else step
    if not 0 <= k < T:
        raise IndexError(f"step {step} out of range for a trajectory of {T} recorded steps")
    return k


def active_counts(traj: Trajectory) -> IntArray:
    """``[T]`` number of active robots at each recorded step."""
    return np.asarray(np.asarray(traj.active, dtype=np.bool_).sum(axis=1), dtype=np.intp)


def frame_at(traj: Trajectory, k: int) -> FloatArray:
    """``[n, 2]`` positions at step index k in that step's formation frame ``R(-phi)(p - c)``."""
    f = traj.formation
    c = np.array([f["xc"][k], f["yc"][k]], dtype=np.float64)
    return to_formation_frame(np.asarray(traj.pos[k], dtype=np.float64), c, float(f["phi"][k]))
