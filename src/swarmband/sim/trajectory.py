"""The result of a run: what every robot did at every recorded step."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.fields import elliptic_distance, from_formation_frame, to_formation_frame
from swarmband.formations import Formation, Surfaces

FORMATION_COLUMNS: tuple[str, ...] = (
    "xc",
    "yc",
    "phi",
    "R_star",
    "gamma",
    "dR_in",
    "dR_out",
    "dR_avoid",
    "n_active",
)
#: With several surfaces, (5): each one's dR_avoid per step, in columns of this name.
SURFACE_AVOID_PREFIX = "dR_avoid_s"


def surface_avoid_column(k: int) -> str:
    """The formation column of surface k's dR_avoid: ``dR_avoid_s0``, ``dR_avoid_s1``, ..."""
    return f"{SURFACE_AVOID_PREFIX}{k}"


@dataclass
class Trajectory:
    """A recorded run. T recorded steps, n robots (every robot that ever takes part).

    Attributes:
        t: ``[T]`` times in seconds.
        pos: ``[T, n, 2]`` world positions in metres (a local metric frame for GPS paths).
        heading: ``[T, n]`` vehicle headings in radians.
        speed: ``[T, n]`` speeds in m/s.
        active: ``[T, n]`` False before a robot joins and after it fails.
        formation: each of FORMATION_COLUMNS -> ``[T]``: the formation the robots steered to
            (with several surfaces: their template), and ``dR_avoid_s<k>`` -> ``[T]``, each
            surface's dR_avoid, where it was recorded.
        vehicle_radius: ``[n]`` metres.
        obstacles: ``[T, k, 2]`` positions of obstacles (convoy vehicles); k may be 0.
        meta: seed, scenario name, frame origin, log messages and the like; ``surfaces``
            (:meth:`Surfaces.to_json`) when the robots followed several surfaces, (5).
    """

    t: npt.NDArray[np.float64]
    pos: npt.NDArray[np.float64]
    heading: npt.NDArray[np.float64]
    speed: npt.NDArray[np.float64]
    active: npt.NDArray[np.bool_]
    formation: dict[str, npt.NDArray[np.float64]]
    vehicle_radius: npt.NDArray[np.float64]
    obstacles: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 2)))
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_robots(self) -> int:
        return int(self.pos.shape[1])

    def band(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """``(R_in, R_out)``, each ``[T]``, from the recorded formation."""
        f = self.formation
        return f["R_star"] - f["dR_in"], f["R_star"] + f["dR_out"]

    def formation_frame(self) -> npt.NDArray[np.float64]:
        """``[T, n, 2]`` positions in the formation frame of each step: ``R(-phi) (p - c)``."""
        f = self.formation
        c = np.stack([f["xc"], f["yc"]], axis=-1)[:, None, :]
        return to_formation_frame(self.pos, c, f["phi"][:, None])

    def elliptic_distance(self) -> npt.NDArray[np.float64]:
        """``[T, n]`` elliptic distance r of (16) to each step's formation."""
        return elliptic_distance(self.formation_frame(), self.formation["gamma"][:, None])

    def surfaces(self) -> Surfaces | None:
        """The surfaces the robots followed (several summed, (5)); None for one formation."""
        raw = self.meta.get("surfaces")
        return None if raw is None else Surfaces.from_json(raw)

    def placed_surface(self, k: int, step: int = 0) -> Formation:
        """Surface k in the world as the robots steered to it at recorded ``step``."""
        sf = self.surfaces()
        if sf is None or not 0 <= k < sf.k:
            raise IndexError(f"surface {k} does not exist in this trajectory")
        f = self.formation
        c = (float(f["xc"][step]), float(f["yc"][step]))
        return sf.placed(k, c, float(f["phi"][step]))

    def on_surface(self, k: int) -> Trajectory:
        """The robots of surface k alone, with that surface as the recorded formation (its
        centre and heading placed around each step's centre, as the robots steered)."""
        sf = self.surfaces()
        if sf is None or not 0 <= k < sf.k:
            raise IndexError(f"surface {k} does not exist in this trajectory")
        idx = sf.members(k)
        act = np.asarray(self.active, dtype=np.bool_)[:, idx]
        form = surface_columns(self.formation, sf, k)
        form["n_active"] = act.sum(axis=1).astype(np.float64)
        meta = {key: v for key, v in self.meta.items() if key != "surfaces"}
        meta.update(surface=k, robots=idx.tolist())
        return Trajectory(
            t=self.t,
            pos=self.pos[:, idx],
            heading=self.heading[:, idx],
            speed=self.speed[:, idx],
            active=act,
            formation=form,
            vehicle_radius=np.asarray(self.vehicle_radius)[idx],
            obstacles=self.obstacles,
            meta=meta,
        )


def surface_columns(
    formation: dict[str, npt.NDArray[np.float64]], sf: Surfaces, k: int
) -> dict[str, npt.NDArray[np.float64]]:
    """The formation columns (``[T]`` each) of surface k, placed around the recorded centre
    and heading of each step as the robots steered to it."""
    f = sf.formations[k]
    form = dict(formation)
    phi = np.asarray(form["phi"], dtype=np.float64)
    T = phi.shape[0]
    c = from_formation_frame(f.center, np.stack([form["xc"], form["yc"]], axis=-1), phi)
    form["xc"], form["yc"] = c[:, 0], c[:, 1]
    form["phi"] = phi + f.heading
    for name in ("R_star", "gamma", "dR_in", "dR_out", "dR_avoid"):
        form[name] = np.full(T, float(getattr(f, name)))
    return form
