"""From a validated scenario to the engine's RunSpec: fleets, paths, events, initial positions."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from swarmband.dynamics import Fleet
from swarmband.formations import Surfaces
from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import Scenario
from swarmband.sim import (
    CenterPath,
    CommsModel,
    Convoy,
    EvenSpacing,
    FormationPlan,
    GPXError,
    LeaderFollower,
    Membership,
    Obstacles,
    ParameterChange,
    RunSpec,
    Swarm,
    fixed,
    gpx_path,
    track,
    waypoints,
)
from swarmband.sim.resources import check_start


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


def start_overlaps(
    positions: np.ndarray[Any, np.dtype[np.float64]], min_distance: float
) -> tuple[int, float]:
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


def _warn_overlaps(sc: Scenario, init: np.ndarray[Any, np.dtype[np.float64]]) -> None:
    """A :class:`StartOverlapWarning` where two robots start closer than 2 vehicle_radius."""
    vr = float(sc.swarm.vehicle_radius)
    count, closest = start_overlaps(init, 2.0 * vr)
    if count == 0:
        return
    key = "init.positions" if sc.init.positions is not None else "init.spread"
    warnings.warn(
        StartOverlapWarning(
            f"{count} robots start closer than 2 vehicle_radius = {2.0 * vr:g} m to another "
            f"(closest {closest:.3g} m apart); the repulsion separates them (coincident ones "
            "by its tie-break, E23)",
            key=key,
            count=count,
            closest=closest,
        ),
        stacklevel=3,
    )


#: m/s: in the even mode a car backs up this fast at most where the contact guard finds it
#: nose to nose with a neighbour (docs/spacing.md), unless ``swarm.params`` sets max_reverse.
EVEN_REVERSE = 0.5


def _reverse_gear(sc: Scenario, vehicle: str, params: dict[str, float]) -> dict[str, float]:
    """A car's parameters with the even mode's reverse gear where none is given."""
    if vehicle == "ackermann" and sc.formation.spacing == "even" and "max_reverse" not in params:
        return {**params, "max_reverse": EVEN_REVERSE}
    return params


def _fleet(sc: Scenario, source: str) -> Fleet:
    sw = sc.swarm
    try:
        if not sw.groups:
            params = _reverse_gear(sc, sw.vehicle, dict(sw.params))
            return Fleet.uniform(
                sw.n_robots, sw.vehicle, max_speed=sw.max_speed, gain=sw.gain, **params
            )
        specs: list[dict[str, Any]] = []
        for g in sw.groups:
            spec = {
                "model": g.vehicle,
                "max_speed": g.max_speed or sw.max_speed,
                "gain": sw.gain,
                **_reverse_gear(sc, g.vehicle, {**sw.params, **g.params}),
            }
            specs += [spec] * g.count
        return Fleet.from_specs(specs)
    except ValueError as e:
        raise ScenarioError(source, "swarm", str(e)) from None


def _center(sc: Scenario, source: str, base: Path) -> tuple[CenterPath, dict[str, str]]:
    c = sc.center
    if c.path == "fixed":
        return fixed(c.position, 0.0 if c.heading is None else c.heading), {}
    if c.path == "waypoints":
        assert c.waypoints is not None and c.speed is not None
        return waypoints(c.waypoints, c.speed, heading=c.heading, start_time=c.start_time), {}
    if c.path == "track":
        assert c.track is not None
        arr = np.asarray(c.track, dtype=np.float64)
        return track(arr[:, 0], arr[:, 1:], heading=c.heading), {}
    assert c.file is not None
    try:
        path, frame = gpx_path(
            base / c.file,
            time_scale=c.time_scale,
            max_speed=c.max_speed,
            heading=c.heading,
            start=c.start,
        )
    except GPXError as e:
        raise ScenarioError(source, "center.file", str(e)) from None
    return path, frame.as_metadata()


def _convoy(sc: Scenario, source: str, base: Path) -> tuple[Convoy | None, dict[str, str]]:
    cv = sc.convoy
    if cv is None:
        return None, {}
    meta: dict[str, str] = {}
    timing = None
    if cv.gpx is not None:
        try:
            path, frame = gpx_path(base / cv.gpx, time_scale=cv.time_scale)
        except GPXError as e:
            raise ScenarioError(source, "convoy.gpx", str(e)) from None
        road = path.xy
        s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(road, axis=0).T))]
        timing = (path.t, s)
        meta = frame.as_metadata()
    else:
        road = np.asarray(cv.road, dtype=np.float64)
    try:
        return Convoy(
            road=road,
            n_vehicles=cv.n_vehicles,
            speed=cv.speed,
            turn_speed=cv.turn_speed,
            time_gap=cv.time_gap,
            turn_zone=cv.turn_zone,
            vehicle_radius=cv.vehicle_radius,
            timing=timing,
        ), meta
    except ValueError as e:
        raise ScenarioError(source, "convoy", str(e)) from None


def _spread_out(
    rng: np.random.Generator,
    anchor: np.ndarray[Any, np.dtype[np.float64]],
    spread: float,
    min_gap: float,
    keep_off: np.ndarray[Any, np.dtype[np.float64]],
    clearance: np.ndarray[Any, np.dtype[np.float64]],
) -> np.ndarray[Any, np.dtype[np.float64]]:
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


def build(
    sc: Scenario, source: str = "scenario", base_dir: Path | None = None, seed: int | None = None
) -> RunSpec:
    """The RunSpec of a scenario; ``seed`` overrides ``sim.seed``.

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
    center, frame_meta = _center(sc, source, base)
    convoy, convoy_meta = _convoy(sc, source, base)
    obstacles = _obstacles(sc)
    join = np.zeros(n)
    fail = np.full(n, np.inf)
    changes: list[ParameterChange] = []
    for e in sc.events:
        if e.kind == "join":
            join[e.robots] = e.time
        elif e.kind == "fail":
            fail[e.robots] = e.time
        else:
            changes.append(ParameterChange(e.time, sc.formation.read(dict(e.values))))
    if np.any(fail <= join):
        bad = int(np.nonzero(fail <= join)[0][0])
        raise ScenarioError(source, "events", f"robot {bad} fails before it joins")
    rng_init = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    if sc.init.positions is not None:
        init = np.asarray(sc.init.positions, dtype=np.float64)
    else:
        if convoy is not None:
            v0, _ = convoy.positions(join)
            anchor = v0.mean(axis=1)
            keep_off = v0[0]  # the convoy's vehicles at the start
            clearance = np.full(v0.shape[1], convoy.vehicle_radius + 2.0 * sc.swarm.vehicle_radius)
        else:
            anchor = np.array([center.position(float(tj)) for tj in join])
            keep_off, clearance = np.zeros((0, 2)), np.zeros(0)
        if obstacles is not None:  # nobody starts inside an obstacle
            keep_off = np.concatenate([keep_off, obstacles.position])
            edge = obstacles.radius + 2.0 * sc.swarm.vehicle_radius
            clearance = np.concatenate([clearance, edge])
        try:  # before the start's pair list is built: a clear error, not the OOM killer
            check_start(n, sc.init.spread, sc.swarm.vehicle_radius)
        except ValueError as e:
            raise ScenarioError(source, "init.spread", str(e)) from None
        init = _spread_out(
            rng_init, anchor, sc.init.spread, 4.0 * sc.swarm.vehicle_radius, keep_off, clearance
        )
    _warn_overlaps(sc, init)
    init_heading = rng_init.uniform(-np.pi, np.pi, n)
    f = sc.formation
    plan = FormationPlan(
        base=f.formation(),
        stages={s.n_robots: f.read(s.overrides()) for s in f.stages},
        changes=tuple(changes),
        perp=f.perp,
        perp_until=f.perp_until,
        flow=1.0 if f.flow == "front" else -1.0,
        dR_avoid_fill=f.dR_avoid_fill,
        even=_even(sc),
    )
    swarm = Swarm(
        fleet=_fleet(sc, source),
        vehicle_radius=np.full(n, sc.swarm.vehicle_radius),
        sensing_radius=sc.swarm.sensing_radius,
        init_pos=init,
        init_heading=init_heading,
        membership=Membership(join, fail),
        gain=np.full(n, sc.swarm.gain),
    )
    cm = sc.comms
    comms = (
        CommsModel()
        if cm is None
        else CommsModel(cm.period, cm.latency, cm.loss, cm.gps_sigma, cm.timeout)
    )
    lf = None
    if sc.leader_follower is not None:
        lf = LeaderFollower(
            order=tuple(range(n)), spacing=sc.leader_follower.spacing, dR=sc.leader_follower.dR
        )
    meta: dict[str, Any] = {
        "scenario": sc.name or source,
        "source": source,
        **frame_meta,
        **convoy_meta,
    }
    if obstacles is not None:  # for the figures: the convoy's vehicles first, then these
        n_veh = convoy.n_vehicles if convoy is not None else 0
        meta["obstacle_radii"] = [0.0] * n_veh + obstacles.radius.tolist()
    try:
        spec = RunSpec(
            swarm=swarm,
            plan=plan,
            center=center,
            duration=sc.sim.duration,
            dt=sc.sim.dt,
            seed=seed,
            record_every=sc.sim.record_every,
            comms=comms,
            convoy=convoy,
            convoy_margin=sc.convoy.margin if sc.convoy else 10.0,
            obstacles=obstacles,
            center_broadcast=sc.center.broadcast,
            leader_follower=lf,
            search=sc.sim.search,
            kernel=sc.sim.kernel,
            feedforward=sc.center.feedforward,
            surfaces=(
                Surfaces.from_counts(sc.surface_formations(), [s.robots for s in sc.surfaces])
                if sc.surfaces
                else None
            ),
            meta=meta,
        )
    except ValueError as e:
        raise ScenarioError(source, "sim", str(e)) from None
    return spec


def _obstacles(sc: Scenario) -> Obstacles | None:
    """The scenario's ``[[obstacles]]``, None for none."""
    if not sc.obstacles:
        return None
    return Obstacles(
        position=np.array([o.position for o in sc.obstacles], dtype=np.float64),
        velocity=np.array([o.velocity for o in sc.obstacles], dtype=np.float64),
        radius=np.array([o.radius for o in sc.obstacles], dtype=np.float64),
        kappa=np.array(
            [np.nan if o.kappa is None else o.kappa for o in sc.obstacles], dtype=np.float64
        ),
    )


def _even(sc: Scenario) -> EvenSpacing | None:
    """The even-spacing settings of a scenario (``spacing = "even"``), None for the paper's.

    Vehicles that cannot drive backwards (unicycles, cars) ride the ring: a circulation of
    0.5 with a backward spacing command of at most 0.4, so that they always move forward.
    Holonomic robots and arcs (whose ends are fixed) do not circulate.
    """
    f = sc.formation
    if f.spacing != "even":
        return None
    arc = f.shape == "arc"
    kinds = {sc.swarm.vehicle, *(g.vehicle for g in sc.swarm.groups)}
    rides = not arc and kinds != {"holonomic"}
    circ = f.circulation if f.circulation is not None else (0.5 if rides else 0.0)
    return EvenSpacing(
        neighbours=f.spacing_neighbours,
        gain=f.spacing_gain,
        circulation=circ,
        reverse=0.8 * circ if circ > 0 else 1.0,
        arc_fraction=(0.5 if f.arc_fraction is None else f.arc_fraction) if arc else None,
        clearance=f.clearance,
    )
