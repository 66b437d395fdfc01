"""``[convoy]`` -> the convoy the swarm encloses: vehicles along a road (given, or a recorded
drive with its timing) and the margin of the ellipse around them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import ConvoySection
from swarmband.sim import Convoy, GPXError, gpx_path

#: The section's keys that are the convoy's own (the rest say where its road comes from,
#: and margin is the run's).
VEHICLE_KEYS = {"n_vehicles", "speed", "turn_speed", "time_gap", "turn_zone", "vehicle_radius"}

Array = np.ndarray[Any, np.dtype[np.float64]]


@dataclass(frozen=True)
class ConvoyPart:
    """The RunSpec's convoy and convoy_margin, and the GPX frame's metadata (or none)."""

    convoy: Convoy
    margin: float
    meta: dict[str, str]


def convoy(section: ConvoySection | None, *, base: Path, source: str) -> ConvoyPart | None:
    """The convoy of the section, None without one; ``base`` is the folder a ``gpx`` file is
    relative to.

    Raises:
        ScenarioError: ``convoy.gpx`` cannot be read, or the road does not make a convoy.
    """
    if section is None:
        return None
    road, timing, meta = _road(section, base=base, source=source)
    try:
        vehicles = Convoy(road=road, timing=timing, **section.model_dump(include=VEHICLE_KEYS))
    except ValueError as e:
        raise ScenarioError(source, "convoy", str(e)) from None
    return ConvoyPart(convoy=vehicles, margin=section.margin, meta=meta)


def _road(
    section: ConvoySection, *, base: Path, source: str
) -> tuple[Array, tuple[Array, Array] | None, dict[str, str]]:
    """``(road [K, 2], timing, meta)``: the given road, or a recorded drive's, with the lead
    vehicle's ``(t [K], s [K])`` distance along it over time and its frame's metadata."""
    if section.gpx is None:
        return np.asarray(section.road, dtype=np.float64), None, {}
    try:
        path, frame = gpx_path(base / section.gpx, time_scale=section.time_scale)
    except GPXError as e:
        raise ScenarioError(source, "convoy.gpx", str(e)) from None
    road = path.xy
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(road, axis=0).T))]
    return road, (path.t, s), frame.as_metadata()
