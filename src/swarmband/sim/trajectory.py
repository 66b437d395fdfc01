"""The result of a run: what every robot did at every recorded step."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.fields import elliptic_distance, to_formation_frame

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


@dataclass
class Trajectory:
    """A recorded run. T recorded steps, n robots (every robot that ever takes part).

    Attributes:
        t: ``[T]`` times in seconds.
        pos: ``[T, n, 2]`` world positions in metres (a local metric frame for GPS paths).
        heading: ``[T, n]`` vehicle headings in radians.
        speed: ``[T, n]`` speeds in m/s.
        active: ``[T, n]`` False before a robot joins and after it fails.
        formation: each of FORMATION_COLUMNS -> ``[T]``: the formation the robots steered to.
        vehicle_radius: ``[n]`` metres.
        obstacles: ``[T, k, 2]`` positions of obstacles (convoy vehicles); k may be 0.
        meta: seed, scenario name, frame origin, log messages and the like.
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
