"""Shared aliases and small helpers of the metrics package."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeAlias, TypeVar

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


F = TypeVar("F", bound=Callable[..., float])


def _nan_worst(values: list[float], counts: list[int], largest: bool) -> float:
    finite = [v for v in values if not np.isnan(v)]
    if not finite:
        return NAN
    return float(max(finite) if largest else min(finite))


def worst_max(values: list[float], counts: list[int]) -> float:
    """The largest of the surfaces' values (NaN ones left out; NaN if all are)."""
    return _nan_worst(values, counts, True)


def worst_min(values: list[float], counts: list[int]) -> float:
    """The smallest of the surfaces' values (NaN ones left out; NaN if all are)."""
    return _nan_worst(values, counts, False)


def robot_mean(values: list[float], counts: list[int]) -> float:
    """The surfaces' values weighted by their robot counts (NaN ones left out)."""
    pairs = [(v, c) for v, c in zip(values, counts, strict=True) if not np.isnan(v)]
    if not pairs:
        return NAN
    return float(sum(v * c for v, c in pairs) / sum(c for _, c in pairs))


def per_surface(combine: Callable[[list[float], list[int]], float]) -> Callable[[F], F]:
    """A metric of one formation made a metric of several surfaces (5): computed on each
    surface's robots against that surface (:meth:`Trajectory.on_surface`), then combined
    (``combine(values, robot counts)``: the worst, or the robots' mean). A trajectory of one
    formation is measured as before."""

    def wrap(metric: F) -> F:
        @functools.wraps(metric)
        def measured(traj: Trajectory, *args: Any, **kwargs: Any) -> float:
            sf = traj.surfaces()
            if sf is None:
                return metric(traj, *args, **kwargs)
            values = [metric(traj.on_surface(k), *args, **kwargs) for k in range(sf.k)]
            return combine(values, sf.counts())

        return measured  # type: ignore[return-value]

    return wrap
