"""``[[surfaces]]`` -> several surfaces summed, (5): which robots follow which surface."""

from __future__ import annotations

from collections.abc import Sequence

from swarmband.formations import Formation, Surfaces
from swarmband.scenarios.schema import SurfaceSection


def surfaces(
    entries: Sequence[SurfaceSection], *, formations: Sequence[Formation]
) -> Surfaces | None:
    """The surfaces, ``formations[i]`` being entry i's placed in the swarm's frame
    (:meth:`~swarmband.scenarios.schema.Scenario.surface_formations`); None for one surface."""
    if not entries:
        return None
    return Surfaces.from_counts(formations, [s.robots for s in entries])
