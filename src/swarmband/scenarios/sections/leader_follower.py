"""``[leader_follower]`` -> Section VI-B's line: each robot trails its predecessor."""

from __future__ import annotations

from swarmband.scenarios.schema import LeaderFollowerSection
from swarmband.sim import LeaderFollower


def leader_follower(
    section: LeaderFollowerSection | None, *, n_robots: int
) -> LeaderFollower | None:
    """Robots 0, 1, ..., n_robots - 1 in that order (robot 0 the alpha); None without the
    section."""
    if section is None:
        return None
    return LeaderFollower(order=tuple(range(n_robots)), spacing=section.spacing, dR=section.dR)
