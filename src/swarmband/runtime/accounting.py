"""Every agent of a swarm run accounted for in ``runtime.json``, and the run's miss fraction.

An agent writes its counters when it stops (:class:`~.agent.AgentStats`); one that was killed
by the scenario or ``--kill`` cannot, and neither can one that crashed or was killed for not
stopping in time. Each started robot gets an entry all the same: its counters, or
``{"reported": false, "exitcode": ...}``.

The miss fraction is over the control steps every agent was due (from its start, or t = 0, to
the scenario's end, or where the run stopped), not over those it happened to count: an agent
that began late, ended early, could not open its session or never reported misses every step
it did not do. Agents the launcher killed are apart (``killed``): their steps up to the kill
are not known, and missing those after it is the fault injected.

A run is degraded when more than :data:`MISS_LIMIT` of the steps due were missed, an agent
is unaccounted (it neither reported nor was killed by the launcher, or it never had a
session), or, in a run where every robot was there from the start to the end on perfect
links, an agent never heard every other robot (a link between agents never came up):
metrics.json's ``status`` says ``"degraded"`` and the command line warns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: The share of the control steps due that may be missed before a run is degraded.
MISS_LIMIT = 0.10


@dataclass(frozen=True)
class Started:
    """One agent process the launcher started.

    Attributes:
        robot: its id.
        exitcode: its process's exit code (negative: the signal that ended it; None: running).
        start: scenario time (s) of its first control step.
        end: scenario time (s) its steps were due until (the scenario's end, or where the run
            stopped).
        killed: whether the launcher killed it (the scenario's failure, ``--kill``).
    """

    robot: int
    exitcode: int | None
    start: float
    end: float
    killed: bool = False


def steps_due(start: float, end: float, period: float) -> int:
    """The control steps k with ``start <= k * period <= end`` (an agent's loop takes each)."""
    if not (math.isfinite(start) and math.isfinite(end)) or end < start:
        return 0
    first = math.ceil(max(start, 0.0) / period - 1e-9)
    return max(math.floor(end / period + 1e-9) - first + 1, 0)


def account(
    started: list[Started], stats: dict[int, dict[str, Any]], period: float | None,
    all_hear: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """The agents' part of ``runtime.json``.

    Args:
        started: every agent process started.
        stats: the counters of those that reported, by robot.
        period: the control period (scenario s) the steps were due at; None: the agents'
            own counts are taken (the simulated clock, where no step is due on a wall clock).
        all_hear: every agent should have heard every other robot (every robot there from
            the start to the end, perfect links, and time for a broadcast or two).

    Returns:
        ``processes``, ``agents_reported``, ``agents_unaccounted`` (ids), ``control_steps``,
        ``deadlines_missed`` (the agents' own counts), ``steps_missed`` (every step due and
        not done), ``deadline_miss_fraction``, ``agents`` (an entry per robot started) and,
        for a degraded run, ``degraded`` (one line saying why).
    """
    agents: dict[str, dict[str, Any]] = {}
    steps = own = missed = 0
    unaccounted: list[int] = []
    no_session: list[int] = []
    deaf: list[int] = []
    for s in sorted(started, key=lambda s: s.robot):
        st = stats.get(s.robot)
        if st is None:
            agents[str(s.robot)] = {"reported": False, "exitcode": s.exitcode}
            if s.killed:
                continue
            unaccounted.append(s.robot)
            missed += steps_due(s.start, s.end, period) if period is not None else 0
            continue
        agents[str(s.robot)] = {"reported": True, "exitcode": s.exitcode, **st}
        done, late = int(st.get("steps", 0)), int(st.get("deadlines_missed", 0))
        due = steps_due(s.start, s.end, period) if period is not None and not s.killed else 0
        steps, own = steps + done, own + late
        missed += max(due - done, late)
        if st.get("open_error"):
            no_session.append(s.robot)
        elif all_hear and st.get("heard_all_at", 0.0) is None:
            deaf.append(s.robot)
    fraction = missed / max(steps + missed, 1)
    why = []
    if fraction > MISS_LIMIT:
        why.append(
            f"{fraction:.1%} of the control steps due were missed (more than {MISS_LIMIT:.0%}: "
            "the machine could not keep this many agents at this rate)"
        )
    if unaccounted:
        lost = _ids(unaccounted)
        why.append(f"{len(unaccounted)} of {len(started)} agents never reported ({lost})")
    if no_session:
        why.append(f"{len(no_session)} agents had no Zenoh session ({_ids(no_session)})")
    if deaf:
        why.append(f"{len(deaf)} agents never heard every other robot ({_ids(deaf)}): a link "
                   "between agents never came up")  # fmt: skip
    return {
        "processes": len(started),
        "agents_reported": len(stats.keys() & {s.robot for s in started}),
        "agents_unaccounted": unaccounted,
        "control_steps": steps,
        "deadlines_missed": own,
        "steps_missed": missed,
        "deadline_miss_fraction": fraction,
        **({"degraded": "; ".join(why)} if why else {}),
        "agents": agents,
    }


def _ids(robots: list[int]) -> str:
    shown = ", ".join(map(str, robots[:10]))
    return f"robots {shown}" + (f" and {len(robots) - 10} more" if len(robots) > 10 else "")


__all__ = ["MISS_LIMIT", "Started", "account", "steps_due"]
