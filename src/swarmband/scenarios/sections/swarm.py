"""``[swarm]`` -> the robots: the fleet (each robot's vehicle model and its parameters, per
group), their sizes, sensing and gains, where they start and when they take part."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from swarmband.dynamics import Fleet
from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import SwarmSection
from swarmband.sim import Membership, Swarm

#: m/s: in the even mode a car backs up this fast at most where the contact guard finds it
#: nose to nose with a neighbour (docs/spacing.md), unless ``swarm.params`` sets max_reverse.
EVEN_REVERSE = 0.5

Array = np.ndarray[Any, np.dtype[np.float64]]


def vehicles(section: SwarmSection) -> set[str]:
    """The vehicle models the swarm's robots use."""
    return {section.vehicle, *(g.vehicle for g in section.groups)}


def swarm(
    section: SwarmSection,
    *,
    init_pos: Array,
    init_heading: Array,
    membership: Membership,
    even: bool,
    source: str,
) -> Swarm:
    """The robots starting at ``init_pos [n, 2]`` headed ``init_heading [n]``; ``even``: the
    formation's spacing is the even mode (cars get its reverse gear).

    Raises:
        ScenarioError: the vehicle models refuse a parameter (``swarm``).
    """
    n = section.n_robots
    return Swarm(
        fleet=fleet(section, even=even, source=source),
        vehicle_radius=np.full(n, section.vehicle_radius),
        sensing_radius=section.sensing_radius,
        init_pos=init_pos,
        init_heading=init_heading,
        membership=membership,
        gain=np.full(n, section.gain),
    )


def fleet(section: SwarmSection, *, even: bool, source: str) -> Fleet:
    """One vehicle model per robot: the swarm's, or each group's for its ``count`` robots
    (a group's max_speed and params on top of the swarm's).

    Raises:
        ScenarioError: a vehicle model refuses a parameter (``swarm``).
    """
    sw = section
    try:
        if not sw.groups:
            params = reverse_gear(sw.vehicle, sw.params, even=even)
            return Fleet.uniform(
                sw.n_robots, sw.vehicle, max_speed=sw.max_speed, gain=sw.gain, **params
            )
        specs: list[dict[str, Any]] = []
        for g in sw.groups:
            spec = {
                "model": g.vehicle,
                "max_speed": g.max_speed or sw.max_speed,
                "gain": sw.gain,
                **reverse_gear(g.vehicle, {**sw.params, **g.params}, even=even),
            }
            specs += [spec] * g.count
        return Fleet.from_specs(specs)
    except ValueError as e:
        raise ScenarioError(source, "swarm", str(e)) from None


def reverse_gear(vehicle: str, params: Mapping[str, float], *, even: bool) -> dict[str, float]:
    """A vehicle's parameters, with the even mode's reverse gear (:data:`EVEN_REVERSE`) for
    a car where none is given."""
    if vehicle == "ackermann" and even and "max_reverse" not in params:
        return {**params, "max_reverse": EVEN_REVERSE}
    return dict(params)
