"""``[center]`` -> the path of the formation's centre: fixed, waypoints, a time-stamped
track or a GPX recording (with the local frame it was projected into)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.schema import CenterSection
from swarmband.sim import CenterPath, GPXError, fixed, gpx_path, track, waypoints


def center_path(
    section: CenterSection, *, base: Path, source: str
) -> tuple[CenterPath, dict[str, str]]:
    """The path, and the GPX frame's metadata (empty for the other paths); ``base`` is the
    folder a GPX ``file`` is relative to.

    Raises:
        ScenarioError: ``center.file`` cannot be read as a GPS track.
    """
    c = section
    if c.path == "fixed":  # without a heading: the path's own (0)
        return (fixed(c.position) if c.heading is None else fixed(c.position, c.heading)), {}
    if c.path == "waypoints":
        assert c.waypoints is not None and c.speed is not None
        return waypoints(c.waypoints, c.speed, heading=c.heading, start_time=c.start_time), {}
    if c.path == "track":
        assert c.track is not None
        arr = np.asarray(c.track, dtype=np.float64)  # [K, 3]: t, x, y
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
