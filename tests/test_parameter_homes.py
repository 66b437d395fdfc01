"""One home for each parameter: the library object that uses a parameter (Formation,
CommsModel, Convoy, LeaderFollower, EvenSpacing, RunSpec, gpx_path) holds its default and its
range, so that the library does the same without a scenario file; the scenario schema's field
gives the same default and accepts exactly the values the object accepts."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import swarmband.scenarios.schema as S
from swarmband.formations import Formation
from swarmband.sim import (
    CommsModel,
    Convoy,
    EvenSpacing,
    FormationPlan,
    LeaderFollower,
    RunSpec,
    Swarm,
    gpx_path,
)

GPX_KEYWORDS = inspect.signature(gpx_path).parameters

#: (schema section, key, the home's default)
DEFAULTS: list[tuple[type[S._Section], str, Any]] = [
    *((S.CommsSection, k, getattr(CommsModel, k)) for k in CommsModel.__dataclass_fields__),
    *(
        (S.ConvoySection, k, getattr(Convoy, k))
        for k in ("n_vehicles", "speed", "turn_speed", "time_gap", "turn_zone", "vehicle_radius")
    ),
    (S.LeaderFollowerSection, "spacing", LeaderFollower.spacing),
    (S.LeaderFollowerSection, "dR", LeaderFollower.dR),
    (S.FormationSection, "spacing_neighbours", EvenSpacing.neighbours),
    (S.FormationSection, "spacing_gain", EvenSpacing.gain),
    *((S.FormationSection, k, Formation.model_fields[k].default) for k in ("shape", "gamma")),
    *((S.FormationSection, k, Formation.model_fields[k].default) for k in ("kappa", "epsilon")),
    (S.ReadingSection, "avoid", Formation.model_fields["avoid"].default),
    *((S.SimSection, k, getattr(RunSpec, k)) for k in ("seed", "record_every", "search")),
    (S.SimSection, "kernel", RunSpec.kernel),
    (S.CenterSection, "feedforward", RunSpec.feedforward),
    (S.CenterSection, "broadcast", RunSpec.center_broadcast),
    (S.CenterSection, "time_scale", GPX_KEYWORDS["time_scale"].default),
    (S.CenterSection, "start", GPX_KEYWORDS["start"].default),
    (S.ConvoySection, "time_scale", GPX_KEYWORDS["time_scale"].default),
    (S.ConvoySection, "margin", RunSpec.convoy_margin),
    (S.SwarmSection, "gain", Swarm.gain),
]


@pytest.mark.parametrize(
    ("section", "key", "home"), DEFAULTS, ids=[f"{s.__name__}.{k}" for s, k, _ in DEFAULTS]
)
def test_the_schema_default_is_the_library_objects(
    section: type[S._Section], key: str, home: Any
) -> None:
    default = section.model_fields[key].default
    assert default == home and type(default) is type(home), f"{section.__name__}.{key}"


def accepts(check: Callable[[float], object], value: float) -> bool:
    try:
        check(value)
    except ValueError:  # pydantic's ValidationError and InvalidInput
        return False
    return True


ROAD = np.array([[0.0, 0.0], [100.0, 0.0]])
BASE = Formation(R_star=12.0, dR_in=2.0, dR_out=2.0, dR_avoid=2.0)
FORMATION: dict[str, Any] = {"R_star": 12.0, "dR_avoid": 2.0}
EVEN = {**FORMATION, "spacing": "even"}

#: (key, values at and around the range's ends, the schema's check, the object's check)
RANGES: list[tuple[str, list[float], Callable[[float], object], Callable[[float], object]]] = [
    *(
        (
            k,
            [-1.0, 0.0, 1e-9, 5.0],
            lambda v, k=k: S.CommsSection.model_validate({k: v}),
            lambda v, k=k: CommsModel(**{k: v}),
        )
        for k in ("period", "latency", "gps_sigma", "timeout")
    ),
    (
        "loss",
        [-1e-9, 0.0, 0.5, 1.0 - 1e-12, 1.0],
        lambda v: S.CommsSection.model_validate({"loss": v}),
        lambda v: CommsModel(loss=v),
    ),
    *(
        (
            k,
            [-1.0, 0.0, 1e-9, 5.0],
            lambda v, k=k: S.ConvoySection.model_validate({"road": [[0, 0], [100, 0]], k: v}),
            lambda v, k=k: Convoy(road=ROAD, **{k: v}),
        )
        for k in ("speed", "turn_speed", "time_gap", "vehicle_radius")
    ),
    (
        "dR_avoid_fill",
        [0.0, 1e-9, 1.0, 1.5, 1.5 + 1e-12],
        lambda v: S.FormationSection.model_validate({**FORMATION, "dR_avoid_fill": v}),
        lambda v: FormationPlan(base=BASE, dR_avoid_fill=v),
    ),
    (
        "circulation",
        [-1e-9, 0.0, 0.5, 1.0 - 1e-12, 1.0],
        lambda v: S.FormationSection.model_validate({**EVEN, "circulation": v}),
        lambda v: EvenSpacing(circulation=v),
    ),
    (
        "clearance",
        [-1.0, 0.0, 1e-9, 5.0],
        lambda v: S.FormationSection.model_validate({**EVEN, "clearance": v}),
        lambda v: EvenSpacing(clearance=v),
    ),
]


@pytest.mark.parametrize(("key", "values", "schema", "home"), RANGES, ids=[r[0] for r in RANGES])
def test_the_schema_accepts_what_the_library_object_accepts(
    key: str,
    values: list[float],
    schema: Callable[[float], object],
    home: Callable[[float], object],
) -> None:
    got = {v: (accepts(schema, v), accepts(home, v)) for v in values}
    assert all(s == h for s, h in got.values()), f"{key}: (schema, object) {got}"
    assert {s for s, _ in got.values()} == {True, False}, f"{key}: both ends not reached"
