"""From a validated scenario to the engine's RunSpec: one builder per section
(:mod:`swarmband.scenarios.sections`) composed by :func:`build`, which places the robots'
start among the pieces (around the centre's path, clear of the convoy and the obstacles)."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import InitSection, Scenario
from swarmband.scenarios.sections.center import center_path
from swarmband.scenarios.sections.comms import comms
from swarmband.scenarios.sections.convoy import ConvoyPart, convoy
from swarmband.scenarios.sections.events import timeline
from swarmband.scenarios.sections.formation import plan
from swarmband.scenarios.sections.leader_follower import leader_follower
from swarmband.scenarios.sections.obstacles import obstacles
from swarmband.scenarios.sections.surfaces import surfaces
from swarmband.scenarios.sections.swarm import swarm, vehicles
from swarmband.sim import CenterPath, Convoy, Obstacles, RunSpec
from swarmband.sim.resources import START_GAP_RADII, check_start

Array = np.ndarray[Any, np.dtype[np.float64]]


class StartOverlapWarning(UserWarning):
    """Robots start closer to each other than the sum of their vehicle radii (they overlap).

    Attributes:
        key: the scenario key that placed them: ``"init.positions"`` where positions were
            given, else ``"init.spread"``.
        count: how many robots start overlapping another.
        closest: the smallest distance between two starting positions, metres.
    """

    def __init__(
        self, message: str, key: str = "init.spread", count: int = 0, closest: float = 0.0
    ) -> None:
        super().__init__(message)
        self.key = key
        self.count = count
        self.closest = closest

    def __reduce__(self) -> tuple[Any, ...]:
        return type(self), (str(self), self.key, self.count, self.closest)


def start_overlaps(positions: Array, min_distance: float) -> tuple[int, float]:
    """``(count, closest)``: how many of the ``[n, 2]`` positions lie closer than
    ``min_distance`` to another, and the smallest distance between two of them (inf for fewer
    than two).

    O(n log n) for any n, coincident points included: duplicates are counted by a sort, and
    a k-d tree of the distinct points gives each one's nearest other point.
    """
    n = positions.shape[0]
    if n < 2:
        return 0, float("inf")
    uniq, inverse, counts = np.unique(
        positions, axis=0, return_inverse=True, return_counts=True
    )
    dup = counts[inverse.reshape(-1)] > 1  # [n] robots sharing their point with another
    closest = 0.0 if dup.any() else float("inf")
    near = np.zeros(uniq.shape[0], dtype=bool)
    if uniq.shape[0] > 1:
        dist, _ = cKDTree(uniq).query(uniq, k=2)
        near = dist[:, 1] < min_distance
        closest = min(closest, float(dist[:, 1].min()))
    overlapping = dup | near[inverse.reshape(-1)]
    return int(overlapping.sum()), closest


def _warn_overlaps(init: InitSection, vehicle_radius: float, position: Array) -> None:
    """A :class:`StartOverlapWarning` where two robots start closer than 2 vehicle_radius,
    reported at the caller of :func:`build`."""
    vr = float(vehicle_radius)
    count, closest = start_overlaps(position, 2.0 * vr)
    if count == 0:
        return
    key = "init.positions" if init.positions is not None else "init.spread"
    warnings.warn(
        StartOverlapWarning(
            f"{count} robots start closer than 2 vehicle_radius = {2.0 * vr:g} m to another "
            f"(closest {closest:.3g} m apart); the repulsion separates them (coincident ones "
            "by its tie-break, E23)",
            key=key,
            count=count,
            closest=closest,
        ),
        stacklevel=4,  # _warn_overlaps, _starts, build, its caller
    )


def _spread_out(
    rng: np.random.Generator,
    anchor: Array,
    spread: float,
    min_gap: float,
    keep_off: Array,
    clearance: Array,
) -> Array:
    """Uniform starting points in the square of half-width ``spread`` around each anchor,
    redrawn where two robots would start closer than ``min_gap`` (or a robot within
    ``clearance`` ``[k]`` of an obstacle ``keep_off`` ``[k, 2]``), so that nobody starts in
    a collision. Vectorised rejection with a k-d tree, a few rounds at most."""
    n = anchor.shape[0]
    pos = anchor + rng.uniform(-spread, spread, (n, 2))
    if spread == 0.0:
        return pos
    for _ in range(50):
        bad = np.zeros(n, dtype=bool)
        pairs = cKDTree(pos).query_pairs(min_gap, output_type="ndarray")
        bad[pairs[:, 1]] = True  # move the later robot of each close pair
        if keep_off.shape[0]:
            off = pos[:, None, :] - keep_off[None, :, :]
            bad |= np.any(np.hypot(off[..., 0], off[..., 1]) < clearance[None, :], axis=1)
        if not bad.any():
            break
        pos[bad] = anchor[bad] + rng.uniform(-spread, spread, (int(bad.sum()), 2))
    return pos


class Starts(NamedTuple):
    """Where the robots start: ``position [n, 2]`` (m) and ``heading [n]`` (rad)."""

    position: Array
    heading: Array


def _starts(
    init: InitSection,
    *,
    vehicle_radius: float,
    seed: int,
    join: Array,
    center: CenterPath,
    convoy: Convoy | None,
    obstacles: Obstacles | None,
    source: str,
) -> Starts:
    """``[init]``: the given positions, or uniform in the square of half-width
    ``init.spread`` around the centre's position at the time ``join [n]`` each robot joins
    (around the convoy's vehicles where there is one), clear of each other, the convoy and
    the obstacles; headings uniform. Its own seed stream: the same seed gives the same start
    whatever else changes.

    Raises:
        ScenarioError: drawing the start apart would not fit in memory (``init.spread``).
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    if init.positions is not None:
        position = np.asarray(init.positions, dtype=np.float64)
    else:
        anchor, keep_off, clearance = _anchors(join, vehicle_radius, center, convoy, obstacles)
        try:  # before the start's pair list is built: a clear error, not the OOM killer
            check_start(join.shape[0], init.spread, vehicle_radius)
        except ValueError as e:
            raise ScenarioError(source, "init.spread", str(e)) from None
        gap = START_GAP_RADII * vehicle_radius
        position = _spread_out(rng, anchor, init.spread, gap, keep_off, clearance)
    _warn_overlaps(init, vehicle_radius, position)
    return Starts(position, rng.uniform(-np.pi, np.pi, join.shape[0]))


def _anchors(
    join: Array,
    vehicle_radius: float,
    center: CenterPath,
    convoy: Convoy | None,
    obstacles: Obstacles | None,
) -> tuple[Array, Array, Array]:
    """``(anchor [n, 2], keep_off [k, 2], clearance [k])``: where each robot's square is
    centred (the centre when it joins, or the convoy's vehicles' mean), and the points it
    must start clear of by their clearance (the convoy's vehicles at the start, then the
    obstacles: their radius plus the robot's vehicle diameter)."""
    if convoy is not None:
        v0, _ = convoy.positions(join)
        anchor = v0.mean(axis=1)
        keep_off = v0[0]  # the convoy's vehicles at the start
        clearance = np.full(v0.shape[1], convoy.vehicle_radius + 2.0 * vehicle_radius)
    else:
        anchor = np.array([center.position(float(tj)) for tj in join])
        keep_off, clearance = np.zeros((0, 2)), np.zeros(0)
    if obstacles is not None:  # nobody starts inside an obstacle
        keep_off = np.concatenate([keep_off, obstacles.position])
        clearance = np.concatenate([clearance, obstacles.radius + 2.0 * vehicle_radius])
    return anchor, keep_off, clearance


def _meta(
    sc: Scenario,
    *,
    source: str,
    frame: dict[str, str],
    convoy: ConvoyPart | None,
    obstacles: Obstacles | None,
) -> dict[str, Any]:
    """The run's metadata: the scenario's name, where it came from, the GPX frames, and the
    obstacles' radii for the figures (the convoy's vehicles first, as points, then these)."""
    meta: dict[str, Any] = {
        "scenario": sc.name or source,
        "source": source,
        **frame,
        **(convoy.meta if convoy is not None else {}),
    }
    if obstacles is not None:
        n_veh = convoy.convoy.n_vehicles if convoy is not None else 0
        meta["obstacle_radii"] = [0.0] * n_veh + obstacles.radius.tolist()
    return meta


def build(
    sc: Scenario, source: str = "scenario", base_dir: Path | None = None, seed: int | None = None
) -> RunSpec:
    """The RunSpec of a scenario, one section builder per piece; ``seed`` overrides
    ``sim.seed``; ``base_dir`` is the folder GPX files are relative to (the working one).

    Initial positions: uniform in the square of half-width ``init.spread`` around the
    centre's position at the time each robot joins (its own seed stream, so the same seed
    gives the same start whatever else changes).

    Warns:
        StartOverlapWarning: two robots start closer than the sum of their vehicle radii
            (``init.spread = 0``, or duplicate ``init.positions``).

    Raises:
        ScenarioError: a file the scenario names cannot be used, or the parts do not fit.
    """
    base = base_dir or Path.cwd()
    seed = sc.sim.seed if seed is None else seed
    n = sc.swarm.n_robots
    center, frame = center_path(sc.center, base=base, source=source)
    cv = convoy(sc.convoy, base=base, source=source)
    obs = obstacles(sc.obstacles)
    events = timeline(sc.events, n_robots=n, read=sc.formation.read, source=source)
    starts = _starts(
        sc.init,
        vehicle_radius=sc.swarm.vehicle_radius,
        seed=seed,
        join=events.membership.join_time,
        center=center,
        convoy=cv.convoy if cv is not None else None,
        obstacles=obs,
        source=source,
    )
    formation_plan = plan(sc.formation, vehicles=vehicles(sc.swarm), changes=events.changes)
    robots = swarm(
        sc.swarm,
        init_pos=starts.position,
        init_heading=starts.heading,
        membership=events.membership,
        even=sc.formation.spacing == "even",
        source=source,
    )
    network = comms(sc.comms)
    line = leader_follower(sc.leader_follower, n_robots=n)
    meta = _meta(sc, source=source, frame=frame, convoy=cv, obstacles=obs)
    try:
        return RunSpec(
            swarm=robots,
            plan=formation_plan,
            center=center,
            duration=sc.sim.duration,
            dt=sc.sim.dt,
            seed=seed,
            record_every=sc.sim.record_every,
            comms=network,
            convoy=cv.convoy if cv is not None else None,
            convoy_margin=cv.margin if cv is not None else RunSpec.convoy_margin,
            obstacles=obs,
            center_broadcast=sc.center.broadcast,
            leader_follower=line,
            search=sc.sim.search,
            kernel=sc.sim.kernel,
            feedforward=sc.center.feedforward,
            surfaces=surfaces(sc.surfaces, formations=sc.surface_formations()),
            meta=meta,
        )
    except ValueError as e:
        raise ScenarioError(source, "sim", str(e)) from None
