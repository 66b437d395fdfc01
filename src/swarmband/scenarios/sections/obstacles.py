"""``[[obstacles]]`` -> the round obstacles the robots avoid with S_avoid (25)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarmband.scenarios.schema import ObstacleSection
from swarmband.sim import Obstacles


def obstacles(entries: Sequence[ObstacleSection]) -> Obstacles | None:
    """The ``[k]`` obstacles of the entries, None for none; an entry without kappa keeps the
    formation's (NaN)."""
    if not entries:
        return None
    return Obstacles(
        position=np.array([o.position for o in entries], dtype=np.float64),
        velocity=np.array([o.velocity for o in entries], dtype=np.float64),
        radius=np.array([o.radius for o in entries], dtype=np.float64),
        kappa=np.array(
            [np.nan if o.kappa is None else o.kappa for o in entries], dtype=np.float64
        ),
    )
