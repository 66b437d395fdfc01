"""The scenario file schema (TOML), validated with pydantic. Keys use the paper's symbols.

Unknown keys are errors, never ignored; every value is range-checked. DESIGN.md section 2
lists the keys that must exist; the rest are documented on each field.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from swarmband.formations import Formation

Vehicle = Literal["holonomic", "unicycle", "ackermann"]
Point = tuple[float, float]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @field_validator("*", mode="after")
    @classmethod
    def _finite(cls, v: Any, info: Any) -> Any:
        # TOML allows nan; it is never a valid value here. inf is allowed only where a field
        # says so (sensing_radius).
        if isinstance(v, float) and math.isnan(v):
            raise ValueError(f"{info.field_name} = nan is not allowed: must be a number")
        if isinstance(v, tuple | list):
            for x in v:
                if isinstance(x, float) and not math.isfinite(x):
                    raise ValueError(f"{info.field_name} holds {x!r}: must be finite numbers")
                if isinstance(x, tuple | list) and any(
                    isinstance(y, float) and not math.isfinite(y) for y in x
                ):
                    raise ValueError(
                        f"{info.field_name} holds a non-finite value: must be finite numbers"
                    )
        return v


class VehicleGroup(_Section):
    """A group of robots with their own vehicle model (heterogeneous fleets)."""

    count: int = Field(ge=1)
    vehicle: Vehicle = "holonomic"
    max_speed: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    params: dict[str, float] = Field(default_factory=dict)


class SwarmSection(_Section):
    n_robots: int = Field(ge=1, le=10_000_000)
    vehicle: Vehicle = "holonomic"
    max_speed: float = Field(default=2.0, gt=0, allow_inf_nan=False)
    gain: float = Field(default=2.0, gt=0, allow_inf_nan=False)
    sensing_radius: float = Field(default=20.0, gt=0)
    vehicle_radius: float = Field(default=0.3, gt=0, allow_inf_nan=False)
    params: dict[str, float] = Field(default_factory=dict)  # further vehicle-model parameters
    groups: list[VehicleGroup] = Field(default_factory=list)  # overrides vehicle per group

    @model_validator(mode="after")
    def _groups_fit(self) -> SwarmSection:
        if self.groups and sum(g.count for g in self.groups) != self.n_robots:
            raise ValueError(
                f"groups: the counts add up to {sum(g.count for g in self.groups)}, "
                f"must equal n_robots = {self.n_robots}"
            )
        return self


class Stage(_Section):
    """Overrides used while a robot knows of at least ``n_robots`` members (Table III)."""

    n_robots: int = Field(ge=1)
    R_star: float | None = None
    gamma: float | None = None
    dR_in: float | None = None
    dR_out: float | None = None
    dR_avoid: float | None = None
    kappa: float | None = None
    epsilon: float | None = None

    def overrides(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump(exclude={"n_robots"}).items() if v is not None}


class FormationSection(_Section):
    shape: Literal["ellipse", "circle", "arc", "line", "leader_follower_line"] = "ellipse"
    R_star: float
    gamma: float = 1.0
    dR_in: float = 2.0
    dR_out: float = 2.0
    dR_avoid: float
    kappa: float = 1.0
    epsilon: float = 1e-3
    perp: bool = True  # the N_perp band flow (Section V-A switches it off once spread)
    perp_until: float | None = Field(default=None, ge=0)  # seconds; None: never switched off
    flow: Literal["front", "back"] = "front"
    dR_avoid_fill: float | None = Field(default=None, gt=0, le=1.5)  # re-choose dR_avoid per step
    stages: list[Stage] = Field(default_factory=list)

    @field_validator("R_star", "gamma", "dR_in", "dR_out", "dR_avoid", "kappa", "epsilon")
    @classmethod
    def _param(cls, v: float, info: Any) -> float:
        Formation.check_parameter(info.field_name, v)
        return v

    @model_validator(mode="after")
    def _formation_valid(self) -> FormationSection:
        self.formation()  # cross-parameter checks (dR_in < R_star, kappa > 2 epsilon, circle)
        for s in self.stages:
            self.formation().replace(**s.overrides())
        return self

    def formation(self) -> Formation:
        return Formation(
            shape=self.shape,
            R_star=self.R_star,
            gamma=self.gamma,
            dR_in=self.dR_in,
            dR_out=self.dR_out,
            dR_avoid=self.dR_avoid,
            kappa=self.kappa,
            epsilon=self.epsilon,
        )


class CenterSection(_Section):
    path: Literal["fixed", "waypoints", "track", "gpx"] = "fixed"
    position: Point = (0.0, 0.0)
    heading: float | None = None  # radians; None: 0 for fixed, direction of travel otherwise
    waypoints: list[Point] | None = None
    speed: float | None = Field(default=None, gt=0, allow_inf_nan=False)  # m/s along waypoints
    track: list[tuple[float, float, float]] | None = None  # [[t, x, y], ...] for "track"
    start_time: float = Field(default=0.0, ge=0)  # s the centre waits before moving
    file: str | None = None  # GPX file, relative to the scenario file
    time_scale: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    start: float = Field(default=0.0, ge=0)  # s of the recording to skip
    max_speed: float | None = Field(default=None, gt=0)  # GPS-glitch speed limit of the track
    feedforward: bool = True  # add the centre's velocity to the field (Section VI-C's remedy)

    @model_validator(mode="after")
    def _path_keys(self) -> CenterSection:
        if self.path == "waypoints" and (not self.waypoints or self.speed is None):
            raise ValueError("path = 'waypoints' needs waypoints = [[x, y], ...] and speed (m/s)")
        if self.path == "track":
            if not self.track or len(self.track) < 2:
                raise ValueError(
                    "path = 'track' needs track = [[t, x, y], ...], two points or more"
                )
            times = [p[0] for p in self.track]
            if any(b <= a for a, b in itertools.pairwise(times)):
                raise ValueError("track: the times must increase strictly")
        if self.path == "gpx" and not self.file:
            raise ValueError("path = 'gpx' needs file = 'track.gpx'")
        return self


class InitSection(_Section):
    spread: float = Field(default=30.0, ge=0, allow_inf_nan=False)  # m, half-width of the square
    positions: list[Point] | None = None  # explicit starting positions, one per robot


class SimSection(_Section):
    duration: float = Field(default=60.0, gt=0, allow_inf_nan=False)
    dt: float = Field(default=0.05, gt=0, le=10, allow_inf_nan=False)
    seed: int = Field(default=0, ge=0)
    record_every: int = Field(default=1, ge=0)  # 0: no trajectory, the final step only
    search: Literal["auto", "dense", "kdtree"] = "auto"
    kernel: Literal["auto", "numpy", "numba"] = "auto"  # numba: the compiled fused step


class CommsSection(_Section):
    period: float = Field(default=0.0, ge=0, allow_inf_nan=False)
    latency: float = Field(default=0.0, ge=0, allow_inf_nan=False)
    loss: float = Field(default=0.0, ge=0, lt=1)
    gps_sigma: float = Field(default=0.0, ge=0, allow_inf_nan=False)
    timeout: float = Field(default=3.0, gt=0, allow_inf_nan=False)


class Event(_Section):
    time: float = Field(ge=0, allow_inf_nan=False)
    kind: Literal["join", "fail", "set"]
    robots: list[int] = Field(default_factory=list)  # join / fail: robot indices
    values: dict[str, float | str] = Field(default_factory=dict)  # set: formation parameters

    @model_validator(mode="after")
    def _kind_keys(self) -> Event:
        if self.kind in ("join", "fail") and not self.robots:
            raise ValueError(f"robots: kind = {self.kind!r} needs robots = [indices]")
        if self.kind == "set":
            if not self.values:
                raise ValueError("values: kind = 'set' needs values = {R_star = ..., ...}")
            allowed = {
                "shape",
                "R_star",
                "gamma",
                "dR_in",
                "dR_out",
                "dR_avoid",
                "kappa",
                "epsilon",
            }
            bad = sorted(set(self.values) - allowed)
            if bad:
                raise ValueError(
                    f"values: unknown key {bad[0]!r}; allowed: {', '.join(sorted(allowed))}"
                )
        return self


class ConvoySection(_Section):
    road: list[Point] | None = None
    gpx: str | None = None  # a recorded drive as the road (and its timing)
    time_scale: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    n_vehicles: int = Field(default=3, ge=1)
    speed: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    turn_speed: float = Field(default=0.4, gt=0, allow_inf_nan=False)
    time_gap: float = Field(default=12.0, gt=0, allow_inf_nan=False)
    turn_zone: float = Field(default=20.0, ge=0, allow_inf_nan=False)
    vehicle_radius: float = Field(default=1.5, gt=0, allow_inf_nan=False)
    margin: float = Field(default=12.0, gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _road(self) -> ConvoySection:
        if (self.road is None) == (self.gpx is None):
            raise ValueError("give exactly one of road = [[x, y], ...] or gpx = 'drive.gpx'")
        if self.road is not None and len(self.road) < 2:
            raise ValueError("road needs at least two waypoints")
        return self


class LeaderFollowerSection(_Section):
    spacing: float = Field(default=10.0, gt=0, allow_inf_nan=False)
    dR: float = Field(default=1.0, gt=0, allow_inf_nan=False)


def _first_message(err: ValidationError) -> str:
    return str(err.errors()[0]["msg"]).removeprefix("Value error, ")


class Scenario(_Section):
    name: str = ""
    description: str = ""
    swarm: SwarmSection
    formation: FormationSection
    center: CenterSection = Field(default_factory=CenterSection)
    init: InitSection = Field(default_factory=InitSection)
    sim: SimSection = Field(default_factory=SimSection)
    comms: CommsSection | None = None
    events: list[Event] = Field(default_factory=list)
    convoy: ConvoySection | None = None
    leader_follower: LeaderFollowerSection | None = None

    @model_validator(mode="after")
    def _cross(self) -> Scenario:
        n = self.swarm.n_robots
        for e in self.events:
            bad = [r for r in e.robots if not 0 <= r < n]
            if bad:
                raise ValueError(f"events: robot {bad[0]} does not exist: must be in 0..{n - 1}")
        if self.init.positions is not None and len(self.init.positions) != n:
            raise ValueError(
                f"init.positions has {len(self.init.positions)} points, must have n_robots = {n}"
            )
        self._check_set_events()
        if self.formation.shape == "leader_follower_line" and self.leader_follower is None:
            object.__setattr__(self, "leader_follower", LeaderFollowerSection())
        return self

    def _check_set_events(self) -> None:
        """Every formation a 'set' event leads to (with each stage on top) must be valid, so
        that a bad value is reported now, naming its event, not when the run gets there."""
        base = self.formation.formation()
        applied: dict[str, Any] = {}
        sets = sorted((e.time, i) for i, e in enumerate(self.events) if e.kind == "set")
        for _, i in sets:
            applied.update(self.events[i].values)
            for stage in [{}, *(s.overrides() for s in self.formation.stages)]:
                try:
                    base.replace(**{**applied, **stage})
                except ValidationError as err:
                    raise ValueError(f"events.{i}.values: {_first_message(err)}") from None
