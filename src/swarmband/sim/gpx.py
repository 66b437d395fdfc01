"""A GPX track as a centre path: projection to UTM, a local metric frame, and glitch handling.

Real GPS tracks have outliers (jumps of tens of metres), repeated timestamps, points without
time and gaps. They are detected, reported in the path's log and handled here, so that a
centre that teleports never drags the formation (and the robots) across the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import gpxpy
import gpxpy.gpx
import numpy as np
import numpy.typing as npt
from pyproj import CRS, Transformer
from scipy.ndimage import uniform_filter1d

from swarmband.errors import InvalidInput
from swarmband.sim.centers import CenterPath

Array = npt.NDArray[np.float64]


class GPXError(InvalidInput):
    """A GPX file that cannot be used: missing, malformed, or without usable timed points."""


@dataclass(frozen=True)
class LocalFrame:
    """The local metric frame: UTM zone and the origin subtracted from its coordinates."""

    epsg: int
    zone: str
    origin_easting: float
    origin_northing: float

    def as_metadata(self) -> dict[str, str]:
        return {
            "utm_epsg": str(self.epsg),
            "utm_zone": self.zone,
            "origin_easting": repr(self.origin_easting),
            "origin_northing": repr(self.origin_northing),
        }


@dataclass(frozen=True)
class RawTrack:
    """Timed points of a GPX file, in file order: seconds since epoch, degrees."""

    t: Array
    lat: Array
    lon: Array
    untimed: int  # points dropped because they had no timestamp


def read_gpx(path: str | Path) -> RawTrack:
    """All timed track (or, failing those, route) points of a GPX file.

    Raises:
        GPXError: the file is missing or malformed, or has no timed points.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GPXError(f"{p}: no such GPX file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise GPXError(f"{p}: cannot read the GPX file ({e.__class__.__name__})") from None
    try:
        g = gpxpy.parse(text)
    except (gpxpy.gpx.GPXException, ValueError) as e:
        first = str(e).splitlines()[0] if str(e) else e.__class__.__name__
        raise GPXError(f"{p}: malformed GPX ({first})") from None
    pts: list[gpxpy.gpx.GPXTrackPoint | gpxpy.gpx.GPXRoutePoint] = [
        q for trk in g.tracks for seg in trk.segments for q in seg.points
    ]
    if not pts:
        pts = [q for rte in g.routes for q in rte.points]
    timed = [q for q in pts if q.time is not None]
    if not timed:
        what = "no track points" if not pts else "no track points with a timestamp"
        raise GPXError(f"{p}: {what}; a centre path needs timed points")
    t = np.array([q.time.timestamp() for q in timed if q.time is not None], dtype=np.float64)
    lat = np.array([q.latitude for q in timed], dtype=np.float64)
    lon = np.array([q.longitude for q in timed], dtype=np.float64)
    bad = ~(np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 180))
    if bad.any():
        raise GPXError(f"{p}: {int(bad.sum())} points with invalid latitude/longitude")
    return RawTrack(t, lat, lon, untimed=len(pts) - len(timed))


def utm_frame(lat: float, lon: float) -> tuple[int, str]:
    """EPSG code and name of the UTM zone containing (lat, lon)."""
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    north = lat >= 0
    return (32600 if north else 32700) + zone, f"{zone}{'N' if north else 'S'}"


def project(track: RawTrack) -> tuple[Array, LocalFrame]:
    """Project to the UTM zone of the first point and subtract a rounded origin.

    All later computation happens in this local frame (metres, values of kilometres at most)
    so that float64 keeps sub-millimetre precision (UTM northings are ~5e6 m).
    """
    epsg, zone = utm_frame(float(track.lat[0]), float(track.lon[0]))
    tr = Transformer.from_crs(CRS.from_epsg(4326), CRS.from_epsg(epsg), always_xy=True)
    e, n = tr.transform(track.lon, track.lat)
    e, n = np.asarray(e, dtype=np.float64), np.asarray(n, dtype=np.float64)
    oe, on = float(np.round(e[0])), float(np.round(n[0]))
    return np.stack([e - oe, n - on], axis=-1), LocalFrame(epsg, zone, oe, on)


def clean(
    t: Array,
    xy: Array,
    max_speed: float | None = None,
    gap: float | None = None,
    smooth: float = 5.0,
) -> tuple[Array, Array, list[str]]:
    """Remove GPS glitches from a timed track and resample it at 1 s, smoothed.

    1. Sort by time; drop repeated timestamps (keeping the first).
    2. Drop points that would need a speed above ``max_speed`` from the last kept point
       (default: 4x the median speed of the track, and at least 3 m/s above it: a centre
       the robots can follow; ``max_speed`` keeps faster stretches of real travel).
    3. Report gaps longer than ``gap`` seconds (default: 10x the median interval, >= 30 s);
       the centre moves straight and at constant speed across them.
    4. Resample at 1 s and smooth with a moving average of ``smooth`` seconds.

    Returns:
        ``(t [K], xy [K, 2], log)``, t from 0.
    """
    log: list[str] = []
    order = np.argsort(t, kind="stable")
    if np.any(order != np.arange(t.size)):
        log.append(f"{int(np.sum(order != np.arange(t.size)))} points out of time order: sorted")
    t, xy = t[order], xy[order]
    dup = np.r_[False, np.diff(t) <= 0]
    if dup.any():
        log.append(f"{int(dup.sum())} repeated timestamps: dropped the later points")
        t, xy = t[~dup], xy[~dup]
    if t.size >= 2:
        v = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
        med = float(np.median(v))
        limit = max(4.0 * med, med + 3.0) if max_speed is None else max_speed
        keep = np.ones(t.size, dtype=bool)
        last = 0
        for k in range(1, t.size):  # sequential by nature: each test is against the last kept point
            d = math.hypot(*(xy[k] - xy[last]))
            if d / (t[k] - t[last]) > limit:
                keep[k] = False
            else:
                last = k
        if (~keep).any():
            log.append(
                f"{int((~keep).sum())} GPS jumps faster than {limit:.3g} m/s "
                f"(median speed {med:.3g} m/s): dropped"
            )
        t, xy = t[keep], xy[keep]
    if t.size >= 2:
        dts = np.diff(t)
        g = max(10.0 * float(np.median(dts)), 30.0) if gap is None else gap
        big = dts > g
        if big.any():
            log.append(
                f"{int(big.sum())} gaps longer than {g:.3g} s (longest {dts.max():.0f} s): "
                "the centre moves straight across them"
            )
    t = t - t[0]
    if t.size >= 2:
        tu = np.arange(0.0, t[-1] + 1e-9, 1.0)
        xu = np.stack([np.interp(tu, t, xy[:, 0]), np.interp(tu, t, xy[:, 1])], axis=-1)
        if smooth > 1.0 and tu.size > 2:
            xu = uniform_filter1d(xu, size=max(round(smooth), 1), axis=0, mode="nearest")
        t, xy = tu, xu
    return t, xy, log


def gpx_path(
    path: str | Path,
    *,
    time_scale: float = 1.0,
    max_speed: float | None = None,
    heading: float | None = None,
    start: float = 0.0,
) -> tuple[CenterPath, LocalFrame]:
    """A centre path that follows a GPX track in time.

    Args:
        path: the GPX file.
        time_scale: multiplies the track's durations: 4 plays an 8 m/s drive at 2 m/s.
        max_speed: glitch limit in m/s of the recorded track (see :func:`clean`).
        heading: a fixed formation heading; None follows the direction of travel.
        start: seconds of the recording to skip.

    Raises:
        GPXError: the file cannot be used.
    """
    raw = read_gpx(path)
    xy, frame = project(raw)
    t, xyc, log = clean(raw.t, xy, max_speed=max_speed)
    if raw.untimed:
        log.insert(0, f"{raw.untimed} points without a timestamp: dropped")
    if start > 0:
        keep = t >= start
        if not keep.any():
            raise GPXError(
                f"{path}: start = {start} s is after the end of the track ({t[-1]:.0f} s)"
            )
        t, xyc = t[keep] - start, xyc[keep]
    log = [f"{Path(path).name}: {m}" for m in log]
    return CenterPath(t * time_scale, xyc, fixed_heading=heading, log=tuple(log)), frame
