"""``[[events]]`` -> the run's timeline: when each robot joins and fails, and the formation
parameters set at given times (Table III's influx and failures)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import Event
from swarmband.sim import Membership, ParameterChange


class Timeline(NamedTuple):
    """Who takes part when, and the parameter changes in the events' order."""

    membership: Membership
    changes: tuple[ParameterChange, ...]


def timeline(
    events: Sequence[Event],
    *,
    n_robots: int,
    read: Callable[[dict[str, Any]], dict[str, Any]],
    source: str,
) -> Timeline:
    """The events of ``n_robots`` robots; a robot no event names takes part from the start
    and never fails. ``read`` reads a 'set' event's values as the formation's
    (:meth:`~swarmband.scenarios.schema.FormationSection.read`).

    Raises:
        ScenarioError: a robot fails at or before the time it joins.
    """
    join = np.zeros(n_robots)
    fail = np.full(n_robots, np.inf)
    changes: list[ParameterChange] = []
    for e in events:
        if e.kind == "join":
            join[e.robots] = e.time
        elif e.kind == "fail":
            fail[e.robots] = e.time
        else:
            changes.append(ParameterChange(e.time, read(dict(e.values))))
    if np.any(fail <= join):
        bad = int(np.nonzero(fail <= join)[0][0])
        raise ScenarioError(source, "events", f"robot {bad} fails before it joins")
    return Timeline(Membership(join, fail), tuple(changes))
