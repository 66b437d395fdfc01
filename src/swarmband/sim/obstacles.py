"""Round obstacles of a run (``[[obstacles]]``): static, or moving at a constant velocity.

The paper avoids obstacles at ``(x_co, y_co)`` with the same S_avoid as members (Section
IV-C); a large one (Section VI, observation 3) is a disc, avoided from its edge
(:func:`swarmband.fields.avoid.edge_avoidance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Obstacles:
    """k round obstacles.

    Attributes:
        position: ``[k, 2]`` centres at t = 0 (m, world frame).
        velocity: ``[k, 2]`` constant velocities (m/s; 0 for a static obstacle).
        radius: ``[k]`` radii (m, >= 0; 0 for the paper's point obstacle).
        kappa: ``[k]`` each obstacle's kappa of (25), NaN where the robots' own applies.
    """

    position: Array
    velocity: Array
    radius: Array
    kappa: Array

    def __post_init__(self) -> None:
        k = self.position.shape[0]
        shapes = {"position": (k, 2), "velocity": (k, 2), "radius": (k,), "kappa": (k,)}
        for name, shape in shapes.items():
            a = getattr(self, name)
            finite = np.isfinite(a) | (np.isnan(a) if name == "kappa" else False)
            if a.shape != shape or not np.all(finite):
                raise InvalidInput(f"obstacles.{name} must be finite with shape {list(shape)}")
        if np.any(self.radius < 0):
            raise InvalidInput("obstacles.radius must be >= 0 (metres)")

    @property
    def k(self) -> int:
        return int(self.position.shape[0])

    def at(self, t: float) -> Array:
        """``[k, 2]`` the centres at time ``t`` (s)."""
        out: Array = self.position + t * self.velocity
        return out
