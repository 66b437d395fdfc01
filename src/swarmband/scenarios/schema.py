"""The scenario file schema (TOML), validated with pydantic. Keys use the paper's symbols.

Unknown keys are errors, never ignored; every value is range-checked. Each key is
documented on its field.

Types are strict: a number field takes TOML floats and integers (``2`` for ``2.0``), never
booleans or strings; an integer field takes integers only, a boolean field ``true`` or
``false`` only, a string field strings only, in lists and tables too. The upper bounds are what
a run can do: lengths and coordinates up to 1e9 m (float64 squares and sums stay finite; a UTM
northing is 1e7 m), speeds and gains up to 1e6, times up to 1e10 s, at most 1e9 steps and
1,000,000 robots.

A parameter's default and range belong to the library object that uses it, so that the
library behaves the same without a scenario file: the fields read them from
:class:`~swarmband.formations.Formation`, ``CommsModel``, ``Convoy``, ``EvenSpacing`` and
``FormationPlan``'s module. ``Swarm``, ``LeaderFollower`` and ``RunSpec`` (sim/engine.py, which
loads SciPy) and ``gpx_path`` (pyproj) are not imported here, so that every command that reads a
scenario stays without them: their values are written here too and
tests/test_parameter_homes.py holds each equal to its object's.
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from swarmband.fields import ellipse_perimeter
from swarmband.formations import Formation, Shape
from swarmband.formations.formation import MAX_LENGTH, PARAMETERS, AvoidReading
from swarmband.scenarios.errors import num, shown
from swarmband.scenarios.faults import Attack, Kill, Partition
from swarmband.sim.comms import CommsModel
from swarmband.sim.convoy import Convoy
from swarmband.sim.events import DR_AVOID_FILL_MAX
from swarmband.sim.spacing import EvenSpacing

MAX_ROBOTS = 1_000_000  # the largest swarm run so far (examples/million.toml)
MAX_STEPS = 1e9  # duration / dt
MAX_TIME = 1e10  # s, any time or duration (about 300 years)
MAX_SPEED = 1e6  # m/s, and the gains
MAX_VEHICLES = 1000  # convoy vehicles


def _listed(v: Any) -> Any:
    """TOML has arrays, not tuples: a list stands for a tuple (its items stay strict)."""
    return tuple(v) if isinstance(v, list) else v


Vehicle = Literal["holonomic", "unicycle", "ackermann"]
Coord = Annotated[float, Field(ge=-MAX_LENGTH, le=MAX_LENGTH, allow_inf_nan=False)]
Time = Annotated[float, Field(ge=0, le=MAX_TIME, allow_inf_nan=False)]
Point = Annotated[tuple[Coord, Coord], BeforeValidator(_listed)]
TimedPoint = Annotated[tuple[Time, Coord, Coord], BeforeValidator(_listed)]
#: A recording's playback: multiplies its durations (a GPX centre's or a convoy's drive).
TimeScale = Annotated[float, Field(ge=1e-6, le=1e6, allow_inf_nan=False)]


def _at_most(name: str, v: float | None, top: float, what: str) -> None:
    """Raise ValueError when ``v`` is finite and above ``top`` (inf is left to the field)."""
    if v is not None and math.isfinite(v) and v > top:
        raise ValueError(f"{name} = {v!r} is not allowed: must be at most {num(top)} {what}")


class _Section(BaseModel):
    # A key's docstring is its description: the documentation's scenario reference is
    # generated from these models.
    model_config = ConfigDict(
        extra="forbid", frozen=True, strict=True, use_attribute_docstrings=True
    )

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


def _model_params(params: dict[str, float], own: dict[str, str]) -> dict[str, float]:
    """``params`` without the keys that have their own place (``own``: key -> where)."""
    for key, where in own.items():
        if key in params:
            raise ValueError(
                f"{key} = {params[key]!r} is not allowed in params: set {where} (params holds "
                "the vehicle model's other parameters)"
            )
    return params


class VehicleGroup(_Section):
    """A group of robots with their own vehicle model (heterogeneous fleets)."""

    count: int = Field(ge=1, le=MAX_ROBOTS)
    """robots"""
    vehicle: Vehicle = "holonomic"
    """Allowed: as `swarm.vehicle`."""
    max_speed: float | None = Field(default=None, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s"""
    params: dict[str, float] = Field(default_factory=dict)
    """on top of `swarm.params`. Allowed: as `swarm.params`."""

    @field_validator("params")
    @classmethod
    def _params(cls, v: dict[str, float]) -> dict[str, float]:
        return _model_params(v, {"max_speed": "the group's max_speed", "gain": "swarm.gain"})


class SwarmSection(_Section):
    """``[swarm]`` (required): the robots, their vehicle model and what they sense."""

    n_robots: int = Field(ge=1)
    """robots"""
    vehicle: Vehicle = "holonomic"
    """vehicle model. Allowed: `holonomic`, `unicycle`, `ackermann`."""
    max_speed: float = Field(default=2.0, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s"""
    gain: float = Field(default=2.0, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s per unit of the field vector"""
    sensing_radius: float = Field(default=20.0, gt=0)  # m; inf: every robot sees every other
    """m"""
    vehicle_radius: float = Field(default=0.3, gt=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m; contacts (section 4)"""
    params: dict[str, float] = Field(default_factory=dict)  # further vehicle-model parameters
    """unicycle: `max_turn_rate`, `k_heading`, `max_accel`; ackermann: `wheelbase`, `max_steer`,
    `max_accel`, `k_heading`, `k_speed`, `v_min`, `max_reverse` (`dynamics/`). Allowed: the vehicle
    model's other parameters, not `max_speed` or `gain`.
    """
    groups: list[VehicleGroup] = Field(default_factory=list)  # overrides vehicle per group
    """mixed fleets, robots taken in order. Allowed: counts add up to `n_robots`."""

    @field_validator("n_robots")
    @classmethod
    def _swarm_size(cls, v: int) -> int:
        if v > MAX_ROBOTS:
            raise ValueError(
                f"n_robots = {v} is not allowed: must be at most {MAX_ROBOTS:,} "
                "(the largest swarm run so far, examples/million.toml)"
            )
        return v

    @field_validator("params")
    @classmethod
    def _params(cls, v: dict[str, float]) -> dict[str, float]:
        return _model_params(v, {"max_speed": "swarm.max_speed", "gain": "swarm.gain"})

    @field_validator("sensing_radius")
    @classmethod
    def _sensing(cls, v: float) -> float:
        _at_most("sensing_radius", v, MAX_LENGTH, "m (or inf: no limit)")
        return v

    @model_validator(mode="after")
    def _groups_fit(self) -> SwarmSection:
        if self.groups and sum(g.count for g in self.groups) != self.n_robots:
            raise ValueError(
                f"groups: the counts add up to {sum(g.count for g in self.groups)}, "
                f"must equal n_robots = {self.n_robots}"
            )
        return self


class _FormationOverrides(_Section):
    """Formation parameters a section may set on top of ``[formation]`` (None: keep it)."""

    R_star: float | None = None
    """m, as in `[formation]`; unset: `[formation]`'s."""
    gamma: float | None = None
    """As in `[formation]`; unset: `[formation]`'s."""
    dR_in: float | None = None
    """m, as in `[formation]`; unset: `[formation]`'s."""
    dR_out: float | None = None
    """m, as in `[formation]`; unset: `[formation]`'s."""
    dR_avoid: float | None = None
    """m, as in `[formation]`; unset: `[formation]`'s."""
    kappa: float | None = None
    """As in `[formation]`; unset: `[formation]`'s."""
    epsilon: float | None = None
    """As in `[formation]`; unset: `[formation]`'s. The formation these make is checked whole."""


class Stage(_FormationOverrides):
    """Overrides used while a robot knows of at least ``n_robots`` members (Table III)."""

    n_robots: int = Field(ge=1, le=MAX_ROBOTS)
    """members known"""

    def overrides(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump(exclude={"n_robots"}).items() if v is not None}


def _formation_default(name: str) -> Any:
    """The default of a :class:`Formation` parameter: the formation is its home."""
    return Formation.model_fields[name].default


class ReadingSection(_Section):
    """``[formation] reading``: how the ambiguous printed equations are read (docs/errata.md;
    docs/reproduction.md measures every experiment under each).

    - ``avoid``: S_avoid (25): ``"distance"`` (swarmband's: the logistic of the distance,
      half strength at dR_avoid, E6/E18), ``"sqrt"`` (the printed square root of r_avoid, its
      sign corrected: half strength at dR_avoid**2; the NumPy backend only), ``"uncentred"``
      ((27) solved as printed, S_avoid(dR_avoid) = epsilon: the logistic centred at 0).
    - ``gamma``: ``"ratio"`` (Table I: gamma = B / A, semi-axes R* and gamma R*, E1),
      ``"printed"`` ((4), (15), (16): x^2 + gamma^2 y^2 = R*^2, semi-axes R* and R* / gamma),
      ``"surface"`` ((1): x^2 + gamma y^2, semi-axes R* and R* / sqrt(gamma)).
    """

    avoid: AvoidReading = _formation_default("avoid")
    """S_avoid (25): logistic of the distance; the printed square root (NumPy backend only); (27)
    as printed. Allowed: `distance`, `sqrt`, `uncentred`.
    """
    gamma: Literal["ratio", "printed", "surface"] = "ratio"
    """semi-axes (R*, gamma R*); (R*, R* / gamma); (R*, R* / sqrt(gamma)). Allowed: `ratio`,
    `printed`, `surface`.
    """

    def gamma_of(self, gamma: float) -> float:
        """The B / A that the scenario's ``gamma`` stands for under this reading."""
        if self.gamma == "printed":
            return 1.0 / gamma
        if self.gamma == "surface":
            return 1.0 / math.sqrt(gamma)
        return gamma


class FormationSection(_Section):
    """``[formation]`` (required): the formation the robots take, the field that draws them there
    (Section IV) and how its ambiguous printed equations are read.
    """

    shape: Shape = _formation_default("shape")
    """Section IV. Allowed: `ellipse`, `circle`, `arc`, `line`, `leader_follower_line`."""
    R_star: float
    """m; R*, semi-axis A along the heading. Allowed: [1e-9, 1e9]."""
    gamma: float = _formation_default("gamma")
    """B / A (under `reading.gamma = "ratio"`). Allowed: [1e-6, 1e6]; 1 for a circle."""
    dR_in: float = 2.0
    """m; band inside R*, R_in = R* - dR_in. Allowed: [1e-9, 1e9], < `R_star`."""
    dR_out: float = 2.0
    """m; band outside R*, R_out = R* + dR_out. Allowed: [1e-9, 1e9]."""
    dR_avoid: float
    """m; S_avoid at half strength (25). Allowed: [1e-9, 1e9]."""
    kappa: float = _formation_default("kappa")
    """repulsion strength (25). Allowed: (0, 1e6], > 2 `epsilon`."""
    epsilon: float = _formation_default("epsilon")
    """limiting functions' value at R* (18). Allowed: [1e-15, 0.5)."""
    perp: bool = True  # the N_perp band flow (Section V-A switches it off once spread)
    """the N_perp band flow on"""
    # seconds, or "dispersed" (Section V-A: once the robots are equally dispersed,
    # swarmband.sim.dispersion); None: never switched off
    perp_until: Time | Literal["dispersed"] | None = None
    """s; N_perp switched off from then; `"dispersed"`: once every robot is in the band and the
    gaps along R* have spacing_cv <= 0.1 (Section V-A's rule; ellipse, circle, arc; not with
    `[[surfaces]]` nor in the process runtime; `sim/dispersion.py`). Allowed: [0, 1e10].
    """
    flow: Literal["front", "back"] = "front"
    """direction of the band flow. Allowed: `front`, `back`."""
    dR_avoid_fill: float | None = Field(
        default=None, gt=0, le=DR_AVOID_FILL_MAX
    )  # re-choose dR_avoid per step
    """dR_avoid re-chosen at run time as this share of the bound (29)"""
    stages: list[Stage] = Field(default_factory=list)
    """Table III stages, below"""
    # "paper": the field (28) as published (errata resolved); "even": docs/spacing.md
    spacing: Literal["paper", "even"] = "paper"
    """`paper`: the field (28); `even`: docs/spacing.md. Allowed: `paper`, `even` (`even`:
    ellipse, circle or arc only).
    """
    # even arcs; None: sections.formation.ARC_FRACTION
    arc_fraction: float | None = Field(default=None, gt=0, lt=1)
    """share of the perimeter an arc covers. Allowed: (0, 1); `even` arcs only."""
    spacing_neighbours: int = Field(default=EvenSpacing.neighbours, ge=1, le=8)  # m, per side
    """`even`: neighbours per side"""
    spacing_gain: float = Field(default=EvenSpacing.gain, gt=0, le=100, allow_inf_nan=False)  # 1/m
    """`even`: 1/m"""
    circulation: float | None = Field(default=None, ge=0, lt=1, allow_inf_nan=False)
    """tangential command, field units. Allowed: [0, 1); `even` only."""
    # the even mode's contact guard: the centre distance kept (m); None: 2 vehicle_radius +
    # swarmband.sim.spacing.MARGIN
    clearance: float | None = Field(default=None, gt=0, le=100, allow_inf_nan=False)
    """m; centre distance the contact guard keeps. Allowed: (0, 100]; `even` only."""
    reading: ReadingSection = Field(default_factory=ReadingSection)
    """how ambiguous printed equations are read (the `[formation.reading]` keys)."""

    @field_validator(*PARAMETERS)
    @classmethod
    def _param(cls, v: float, info: Any) -> float:
        Formation.check_parameter(info.field_name, v)
        return v

    @model_validator(mode="after")
    def _formation_valid(self) -> FormationSection:
        self.formation()  # cross-parameter checks (dR_in < R_star, kappa > 2 epsilon, circle)
        if self.perp_until == "dispersed" and self.shape not in ("ellipse", "circle", "arc"):
            raise ValueError(
                f"perp_until = 'dispersed' is not allowed with shape = {self.shape!r}: must "
                "be 'ellipse', 'circle' or 'arc' (the robots spread along a band)"
            )
        if self.spacing == "even" and self.shape not in ("ellipse", "circle", "arc"):
            raise ValueError(
                f"spacing = 'even' is not allowed with shape = {self.shape!r}: must be "
                "'ellipse', 'circle' or 'arc' (a line keeps the paper's field (30))"
            )
        even_keys = {
            k: getattr(self, k)
            for k in ("arc_fraction", "circulation", "clearance")
            if getattr(self, k) is not None
        }
        if self.spacing == "paper" and even_keys:
            key = next(iter(even_keys))
            raise ValueError(
                f"{key} = {even_keys[key]!r} is not allowed with spacing = 'paper': "
                "it belongs to the even-spacing controller (spacing = 'even')"
            )
        if self.arc_fraction is not None and self.shape != "arc":
            raise ValueError(
                f"arc_fraction = {self.arc_fraction!r} is not allowed with shape = "
                f"{self.shape!r}: only an arc covers a share of the perimeter"
            )
        for i, s in enumerate(self.stages):
            try:
                self.formation().replace(**self.read(s.overrides()))
            except ValidationError as err:
                raise ValueError(f"stages.{i}: {_first_message(err)}") from None
        return self

    def read(self, values: dict[str, Any]) -> dict[str, Any]:
        """A stage's or an event's parameters with their gamma read as this formation's is
        (``reading.gamma``), as the run uses them."""
        if "gamma" in values:
            values = {**values, "gamma": self.reading.gamma_of(float(values["gamma"]))}
        return values

    def formation(self) -> Formation:
        return Formation(
            shape=self.shape,
            R_star=self.R_star,
            gamma=self.reading.gamma_of(self.gamma),
            avoid=self.reading.avoid,
            dR_in=self.dR_in,
            dR_out=self.dR_out,
            dR_avoid=self.dR_avoid,
            kappa=self.kappa,
            epsilon=self.epsilon,
        )


class CenterSection(_Section):
    """``[center]``: how the formation's centre moves: fixed, along waypoints, a timed track or a
    GPX recording.
    """

    path: Literal["fixed", "waypoints", "track", "gpx"] = "fixed"
    """Allowed: `fixed`, `waypoints`, `track`, `gpx`."""
    position: Point = (0.0, 0.0)
    """m, world frame (`fixed`). Allowed: each coordinate in [-1e9, 1e9]."""
    # radians; None: 0 for fixed, direction of travel otherwise
    heading: float | None = Field(default=None, allow_inf_nan=False)
    """rad"""
    waypoints: list[Point] | None = None
    """m. Allowed: required for `waypoints`."""
    # m/s along waypoints
    speed: float | None = Field(default=None, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s along the waypoints. Allowed: (0, 1e6]; required for `waypoints`."""
    track: list[TimedPoint] | None = None  # [[t, x, y], ...] for "track"
    """s, m. Allowed: >= 2 points, t in [0, 1e10] strictly increasing; required for `track`."""
    start_time: Time = 0.0  # s the centre waits before moving
    """s the centre waits before moving (`waypoints`). Allowed: [0, 1e10]."""
    file: str | None = None  # GPX file, relative to the scenario file
    """GPX file, relative to the scenario file. Allowed: required for `gpx`."""
    time_scale: TimeScale = 1.0
    """multiplies the track's durations (`gpx`). Allowed: [1e-6, 1e6]."""
    start: Time = 0.0  # s of the recording to skip
    """s of the recording to skip (`gpx`). Allowed: [0, 1e10]."""
    max_speed: float | None = Field(default=None, gt=0)  # GPS-glitch speed limit; inf: none
    """m/s; GPS-glitch limit (`gpx`)"""
    feedforward: bool = True  # add the centre's velocity to the field (Section VI-C's remedy)
    """add the centre's velocity to the field (Section VI-C)"""
    # the centre over the radio at the comms period, latency and loss (Section VI-A)
    broadcast: bool = False
    """the centre received over the radio (`[comms]`). Allowed: not with `[convoy]` or
    `[leader_follower]`.
    """

    @field_validator("max_speed")
    @classmethod
    def _glitch_limit(cls, v: float | None) -> float | None:
        _at_most("max_speed", v, MAX_SPEED, "m/s (or inf: no limit)")
        return v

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
    """``[init]``: where the robots start."""

    # m, half-width of the square
    spread: float = Field(default=30.0, ge=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m, half-width of the square around the centre's position (when each robot joins)"""
    positions: list[Point] | None = None  # explicit starting positions, one per robot
    """m. Allowed: exactly `n_robots` points."""


class SimSection(_Section):
    """``[sim]``: the run's length, step, seed, recording and backend."""

    duration: float = Field(default=60.0, gt=0, le=MAX_TIME, allow_inf_nan=False)
    """s. Allowed: (0, 1e10]; `duration / dt` <= 1e9."""
    dt: float = Field(default=0.05, gt=0, le=10, allow_inf_nan=False)
    """s, the step"""
    seed: int = Field(default=0, ge=0)
    """random seed. Allowed: >= 0."""
    record_every: int = Field(default=1, ge=0)  # 0: no trajectory, the final step only
    """record every k-th step and always the final one; 0: the final step only. Allowed: >= 0."""
    search: Literal["auto", "dense", "kdtree"] = "auto"
    """neighbour search. Allowed: `auto`, `dense`, `kdtree`."""
    kernel: Literal["auto", "numpy", "numba"] = "auto"  # numba: the compiled kernels
    """`numba`: the compiled kernels. Allowed: `auto`, `numpy`, `numba`."""

    @model_validator(mode="after")
    def _steps(self) -> SimSection:
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise ValueError(
                f"duration = {self.duration!r} is not allowed with dt = {self.dt!r}: "
                f"{num(steps)} steps, must be at most {num(MAX_STEPS)} (a shorter duration or a "
                "longer dt)"
            )
        return self


class CommsSection(_Section):
    """``[comms]``: the network between the robots (left out: a perfect one)."""

    period: Time = CommsModel.period
    """s between a robot's broadcasts; 0: every step. Allowed: [0, 1e10]."""
    latency: Time = CommsModel.latency
    """s from broadcast to reception. Allowed: [0, 1e10]."""
    loss: float = Field(default=CommsModel.loss, ge=0, lt=1)
    """probability a receiver misses a broadcast"""
    gps_sigma: float = Field(default=CommsModel.gps_sigma, ge=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m, standard deviation of each GPS fix per axis"""
    timeout: float = Field(default=CommsModel.timeout, gt=0, le=MAX_TIME, allow_inf_nan=False)
    """s without news after which a member is believed failed"""


class Event(_Section):
    """``[[events]]``: joins, failures and formation changes at set times. A robot may not fail
    before it joins; every formation a ``set`` leads to is checked when the file is loaded.
    """

    time: Time
    """s. Allowed: [0, 1e10]."""
    kind: Literal["join", "fail", "set"]
    """Allowed: `join`, `fail`, `set`."""
    robots: list[int] = Field(default_factory=list)  # join / fail: robot indices
    """robot ids. Allowed: in [0, n_robots - 1]; required for `join`, `fail`."""
    values: dict[str, float | str] = Field(default_factory=dict)  # set: formation parameters
    """the formation from then on. Allowed: required for `set`: `shape` (string), `R_star`, `gamma`,
    `dR_in`, `dR_out`, `dR_avoid`, `kappa`, `epsilon` (numbers).
    """

    @model_validator(mode="before")
    @classmethod
    def _value_types(cls, data: Any) -> Any:
        """``values``: a string for ``shape``, a number (not a boolean) for the rest."""
        values = data.get("values") if isinstance(data, dict) else None
        if isinstance(values, dict):
            for k, v in values.items():
                if k == "shape" and not isinstance(v, str):
                    raise ValueError(f"values.{k}: must be a string, got {shown(v)}")
                if k != "shape" and (isinstance(v, bool) or not isinstance(v, int | float)):
                    raise ValueError(f"values.{k}: must be a number, got {shown(v)}")
        return data

    @model_validator(mode="after")
    def _kind_keys(self) -> Event:
        if self.kind in ("join", "fail") and not self.robots:
            raise ValueError(f"robots: kind = {self.kind!r} needs robots = [indices]")
        if self.kind == "set":
            if not self.values:
                raise ValueError("values: kind = 'set' needs values = {R_star = ..., ...}")
            allowed = {"shape", *PARAMETERS}
            bad = sorted(set(self.values) - allowed)
            if bad:
                raise ValueError(
                    f"values: unknown key {bad[0]!r}; allowed: {', '.join(sorted(allowed))}"
                )
        return self


class FaultsSection(_Section):
    """``[faults]``: what ``swarmband swarm`` injects into a run of processes (the simulator
    warns that it does not): ``kill = ["30%@60"]``, ``partition = ["0-4@20-30"]``,
    ``attack = ["1000@20"]``. Radio loss and latency are ``[comms]``'s, for both."""

    kill: list[str] = Field(default_factory=list, max_length=100)
    """%, s"""
    partition: list[str] = Field(default_factory=list, max_length=100)
    """s. Allowed: `ROBOTS@START-END`, robots in [0, n_robots - 1], END > START."""
    attack: list[str] = Field(default_factory=list, max_length=100)
    """s. Allowed: `COUNT@TIME`, COUNT >= 1."""

    @model_validator(mode="after")
    def _texts(self) -> FaultsSection:
        for i, k in enumerate(self.kill):
            Kill.parse(k, f"kill.{i}:")
        for i, a in enumerate(self.attack):
            Attack.parse(a, f"attack.{i}:")
        return self


class ObstacleSection(_Section):
    """A round obstacle (``[[obstacles]]``): avoided with S_avoid from its edge."""

    position: Point  # m, world frame, at t = 0
    """m at t = 0. Allowed: coordinates in [-1e9, 1e9]."""
    radius: float = Field(default=0.0, ge=0, le=MAX_LENGTH, allow_inf_nan=False)  # m
    """m"""
    velocity: Point = (0.0, 0.0)  # m/s: a moving obstacle, at a constant velocity
    """m/s, constant. Allowed: coordinates in [-1e9, 1e9]."""
    # kappa of (25) for this obstacle; None: the formation's
    kappa: float | None = Field(default=None, gt=0, le=100, allow_inf_nan=False)


#: Why several surfaces refuse what reshapes the one formation (or spreads on it) at run time.
SURFACES_KEEP = (
    "each surface keeps the parameters its [[surfaces]] entry gives (the even mode re-chooses "
    "only each surface's dR_avoid for its own members)"
)


class SurfaceSection(_FormationOverrides):
    """One of several surfaces summed, (5) (``[[surfaces]]``): the formation's parameters with
    this surface's own on top, placed ``offset`` metres from the centre along the formation's
    axes and turned by ``turn`` radians; its ``robots`` follow it (the first surface takes
    the first robots, and so on)."""

    robots: int = Field(ge=1, le=MAX_ROBOTS)
    """robots following it"""
    offset: Point = (0.0, 0.0)
    """m from the centre along the formation's axes. Allowed: coordinates in [-1e9, 1e9]."""
    turn: float = Field(default=0.0, ge=-2 * math.pi, le=2 * math.pi, allow_inf_nan=False)
    """rad"""
    shape: Literal["ellipse", "circle", "arc", "line"] | None = None
    """Allowed: `ellipse`, `circle`, `arc`, `line`."""

    @field_validator(*PARAMETERS)
    @classmethod
    def _param(cls, v: float | None, info: Any) -> float | None:
        if v is not None:
            Formation.check_parameter(info.field_name, v)
        return v

    def overrides(self) -> dict[str, Any]:
        """The formation parameters this surface sets."""
        keep = self.model_dump(exclude={"robots", "offset", "turn"})
        return {k: v for k, v in keep.items() if v is not None}

    def formation(self, base: Formation, gamma_of: Any) -> Formation:
        """This surface as a formation placed in the swarm's frame (centre: the offset,
        heading: the turn); ``gamma_of`` reads gamma as the formation's reading does."""
        ov = self.overrides()
        if "gamma" in ov:
            ov["gamma"] = gamma_of(ov["gamma"])
        elif ov.get("shape") == "circle":
            ov["gamma"] = 1.0
        return base.replace(**ov, center=self.offset, heading=self.turn)


class ConvoySection(_Section):
    """``[convoy]`` (Section V-C): the vehicles the swarm escorts, on a road or a recorded GPX
    drive (exactly one of ``road`` and ``gpx``).
    """

    road: list[Point] | None = None
    """m. Allowed: >= 2 points."""
    gpx: str | None = None  # a recorded drive as the road (and its timing)
    """Allowed: a GPX file (a recorded drive)."""
    time_scale: TimeScale = 1.0
    """multiplies the drive's durations. Allowed: [1e-6, 1e6]."""
    n_vehicles: int = Field(default=Convoy.n_vehicles, ge=1, le=MAX_VEHICLES)
    speed: float = Field(default=Convoy.speed, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s"""
    turn_speed: float = Field(default=Convoy.turn_speed, gt=0, le=MAX_SPEED, allow_inf_nan=False)
    """m/s within `turn_zone` of a corner"""
    time_gap: float = Field(default=Convoy.time_gap, gt=0, le=MAX_TIME, allow_inf_nan=False)
    """s behind the predecessor"""
    turn_zone: float = Field(default=Convoy.turn_zone, ge=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m"""
    vehicle_radius: float = Field(
        default=Convoy.vehicle_radius, gt=0, le=MAX_LENGTH, allow_inf_nan=False
    )
    """m"""
    margin: float = Field(default=12.0, gt=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m added to both semi-axes. Allowed: (0, 1e9], > `formation.dR_in`."""

    @model_validator(mode="after")
    def _road(self) -> ConvoySection:
        if (self.road is None) == (self.gpx is None):
            raise ValueError("give exactly one of road = [[x, y], ...] or gpx = 'drive.gpx'")
        if self.road is not None and len(self.road) < 2:
            raise ValueError("road needs at least two waypoints")
        return self


class LeaderFollowerSection(_Section):
    """``[leader_follower]`` (Section VI-B; added with its defaults for ``shape =
    "leader_follower_line"``): each robot follows its predecessor on a line.
    """

    spacing: float = Field(default=10.0, gt=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m to the predecessor"""
    dR: float = Field(default=1.0, gt=0, le=MAX_LENGTH, allow_inf_nan=False)
    """m, band width"""


def _first_message(err: ValidationError) -> str:
    return str(err.errors()[0]["msg"]).removeprefix("Value error, ")


class Scenario(_Section):
    name: str = ""
    """The scenario's name (the run folder's `metrics.json` records it)."""
    description: str = ""
    """One line on what it shows (`swarmband list` prints it)."""
    swarm: SwarmSection
    formation: FormationSection
    center: CenterSection = Field(default_factory=CenterSection)
    init: InitSection = Field(default_factory=InitSection)
    sim: SimSection = Field(default_factory=SimSection)
    comms: CommsSection | None = None
    events: list[Event] = Field(default_factory=list)
    convoy: ConvoySection | None = None
    leader_follower: LeaderFollowerSection | None = None
    obstacles: list[ObstacleSection] = Field(default_factory=list, max_length=10_000)
    faults: FaultsSection | None = None
    surfaces: list[SurfaceSection] = Field(default_factory=list, max_length=1000)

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
        self._check_formations()
        self._check_surfaces()
        if self.faults is not None:
            for i, p in enumerate(self.faults.partition):
                Partition.parse(p, n, f"faults.partition.{i}:")
        if self.center.broadcast and (self.convoy is not None or self.leader_follower):
            raise ValueError(
                "center.broadcast = true is not allowed with [convoy] or [leader_follower]: "
                "there the vehicles or the predecessor set the centre"
            )
        if self.formation.shape == "leader_follower_line" and self.leader_follower is None:
            object.__setattr__(self, "leader_follower", LeaderFollowerSection())
        return self

    def _check_formations(self) -> None:
        """Every formation a 'set' event leads to (with each stage on top) must be valid, so
        that a bad value is reported now, naming its event, not when the run gets there; so
        must the dR_avoid that dR_avoid_fill chooses at run time, for 1 to n_robots members,
        and the formation a convoy shapes."""
        base = self.formation.formation()
        stages = [{}, *(self.formation.read(s.overrides()) for s in self.formation.stages)]
        applied: dict[str, Any] = {}
        everything = [base.replace(**st) for st in stages]
        self._check_fill("formation.dR_avoid_fill", everything)
        sets = sorted((e.time, i) for i, e in enumerate(self.events) if e.kind == "set")
        for _, i in sets:
            applied.update(self.formation.read(dict(self.events[i].values)))
            reached: list[Formation] = []
            for stage in stages:
                try:
                    reached.append(base.replace(**{**applied, **stage}))
                except ValidationError as err:
                    raise ValueError(f"events.{i}.values: {_first_message(err)}") from None
            self._check_fill(f"events.{i}.values", reached)
            everything += reached
        self._check_convoy(everything)

    def surface_formations(self) -> list[Formation]:
        """Each ``[[surfaces]]`` entry as a formation in the swarm's frame."""
        base, f = self.formation.formation(), self.formation
        return [s.formation(base, f.reading.gamma_of) for s in self.surfaces]

    def _check_surfaces(self) -> None:
        """Several surfaces (5): every robot follows one, each surface a valid formation, and
        nothing that reshapes the one formation at run time comes with them."""
        if not self.surfaces:
            return
        total = sum(s.robots for s in self.surfaces)
        if total != self.swarm.n_robots:
            raise ValueError(
                f"surfaces: the robots add up to {total}, must equal swarm.n_robots = "
                f"{self.swarm.n_robots} (every robot follows one surface)"
            )
        f = self.formation
        clashes = {
            "formation.shape = 'leader_follower_line'": f.shape == "leader_follower_line",
            "[convoy]": self.convoy is not None,
            "formation.stages": bool(f.stages),
            "formation.dR_avoid_fill": f.dR_avoid_fill is not None,
            "formation.perp_until = 'dispersed'": f.perp_until == "dispersed",
            "events of kind 'set'": any(e.kind == "set" for e in self.events),
        }
        for what, present in clashes.items():
            if present:
                raise ValueError(f"surfaces: not allowed with {what}: {SURFACES_KEEP}")
        base = f.formation()
        for i, s in enumerate(self.surfaces):
            try:
                s.formation(base, f.reading.gamma_of)
            except ValidationError as err:
                raise ValueError(f"surfaces.{i}: {_first_message(err)}") from None

    def _check_convoy(self, formations: list[Formation]) -> None:
        """A convoy sets R_star = A and gamma = B / A every step, A and B between margin and
        the road's extent / sqrt(2) + margin (:func:`swarmband.sim.convoy.enclosing_ellipse`)."""
        cv = self.convoy
        if cv is None:
            return
        dR_in = max(f.dR_in for f in formations)
        if cv.margin <= dR_in:
            raise ValueError(
                f"convoy.margin: margin = {cv.margin!r} is not allowed: must be > "
                f"formation.dR_in = {dR_in!r} (the convoy's R_star is at least margin, and "
                "R_in = R_star - dR_in must stay positive)"
            )
        if cv.road is None:
            return  # a recorded drive: its extent is known once it is read
        xs, ys = [p[0] for p in cv.road], [p[1] for p in cv.road]
        diagonal = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        top = diagonal / math.sqrt(2.0) + cv.margin
        if top > MAX_LENGTH:
            raise ValueError(
                f"convoy.road: the road's bounding box has a diagonal of {diagonal:.6g} m: the "
                f"convoy's R_star (up to diagonal / sqrt 2 + margin = {top:.6g} m) must be at "
                f"most {num(MAX_LENGTH)} m"
            )
        if top / cv.margin > 1e6:
            raise ValueError(
                f"convoy.margin: margin = {cv.margin!r} is not allowed for this road: the "
                f"convoy's gamma = B / A could reach {cv.margin / top:.3g}, must be at least "
                f"1e-6 (a margin of at least {top / 1e6:.3g} m)"
            )
        fill = self.formation.dR_avoid_fill
        if fill is not None:
            for n, a in ((1, top), (self.swarm.n_robots, cv.margin)):
                d = fill * ellipse_perimeter(a, a) / n
                try:
                    Formation.check_parameter("dR_avoid", d)
                except ValueError as err:
                    raise ValueError(
                        f"formation.dR_avoid_fill: dR_avoid_fill = {fill!r} gives, with {n} "
                        f"robot(s) around the convoy (R_star up to {a:.6g} m), {err}"
                    ) from None

    def _check_fill(self, where: str, formations: list[Formation]) -> None:
        fill = self.formation.dR_avoid_fill
        if fill is None:
            return
        for f in formations:
            for n in (1, self.swarm.n_robots):
                d = fill * f.dR_avoid_max(n)
                try:
                    Formation.check_parameter("dR_avoid", d)
                except ValueError as err:
                    raise ValueError(
                        f"{where}: dR_avoid_fill = {fill!r} gives, with {n} robot(s) on a "
                        f"perimeter of {f.perimeter:.6g} m, {err}"
                    ) from None
