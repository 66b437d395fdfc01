"""Collects the recorded steps of a run into the arrays of a Trajectory."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.formations import Formation
from swarmband.sim.trajectory import FORMATION_COLUMNS, Trajectory, surface_avoid_column

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class StepRecord:
    """What the record phase keeps of one step besides the robots' state: who is active
    ``[n]``, the formation most robots steer to (its ``center``, ``heading`` the step's),
    the obstacles ``[k, 2]`` (None: none) and, with several surfaces, each one's dR_avoid."""

    active: npt.NDArray[np.bool_]
    formation: Formation
    center: tuple[float, float]
    heading: float
    obstacles: Array | None
    surface_avoid: tuple[float, ...] | None = None


class Recorder:
    """Preallocated ``[T, n, ...]`` arrays for up to ``n_rec`` recorded steps.

    Memory is ``n_rec * n * 49`` bytes for the robots, so a long run of a large swarm should
    record every k-th step (``sim.record_every``).
    """

    def __init__(self, n_rec: int, n: int, k_obs: int, k_surfaces: int = 0) -> None:
        self.count = 0
        self.t = np.zeros(n_rec)
        self.pos = np.zeros((n_rec, n, 2))
        self.heading = np.zeros((n_rec, n))
        self.speed = np.zeros((n_rec, n))
        self.active = np.zeros((n_rec, n), dtype=bool)
        self.form = {k: np.zeros(n_rec) for k in FORMATION_COLUMNS}
        self.obstacles = np.zeros((n_rec, k_obs, 2))
        # Several surfaces, (5): each one's dR_avoid per step (the even mode changes it).
        self.surface_avoid = np.full((n_rec, k_surfaces), np.nan)

    def add(self, t: float, state: Array, row: StepRecord) -> None:
        """Record one step: the robots' state ``[n, 4]`` and ``row``, the formation in force
        (with several surfaces: their template, and each surface's dR_avoid)."""
        k = self.count
        self.t[k] = t
        self.pos[k] = state[:, :2]
        self.heading[k] = state[:, 2]
        self.speed[k] = state[:, 3]
        self.active[k] = row.active
        f = row.formation
        vals = (
            row.center[0],
            row.center[1],
            row.heading,
            f.R_star,
            f.gamma,
            f.dR_in,
            f.dR_out,
            f.dR_avoid,
            float(row.active.sum()),
        )
        for name, v in zip(FORMATION_COLUMNS, vals, strict=True):
            self.form[name][k] = v
        if row.obstacles is not None:
            self.obstacles[k] = row.obstacles
        if row.surface_avoid is not None:
            self.surface_avoid[k] = row.surface_avoid
        self.count += 1

    def trajectory(self, vehicle_radius: Array, meta: dict[str, Any]) -> Trajectory:
        """The steps recorded so far (all of them, or fewer after an interruption)."""
        k = self.count
        form = {name: v[:k] for name, v in self.form.items()}
        for j in range(self.surface_avoid.shape[1]):
            form[surface_avoid_column(j)] = self.surface_avoid[:k, j]
        return Trajectory(
            t=self.t[:k],
            pos=self.pos[:k],
            heading=self.heading[:k],
            speed=self.speed[:k],
            active=self.active[:k],
            formation=form,
            vehicle_radius=np.asarray(vehicle_radius, dtype=np.float64),
            obstacles=self.obstacles[:k],
            meta=meta,
        )


def surface_changes(
    t: float, before: tuple[float, ...] | None, now: tuple[float, ...]
) -> list[str]:
    """The log's lines for the surfaces whose dR_avoid changed at time t (none at the first
    step, ``before`` None, and none for a surface with no active robot, nan)."""
    if before is None:
        return []
    return [
        f"t = {t:.2f} s: surface {k} now dR_avoid = {b:.3g}"
        for k, (a, b) in enumerate(zip(before, now, strict=True))
        if a != b and math.isfinite(b)
    ]
