"""GPX-driven runs on the real GPS tracks shipped in examples/gpx (gpxpy's test files).

The tracks live beside the project, not in it: the tests that need them skip, saying why,
where the folder is absent. Bad GPX input (missing, malformed, without timestamps) needs no
track and always runs.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import gpxpy
import numpy as np
import numpy.typing as npt
import pyarrow.parquet as pq
import pytest
from pyproj import Transformer
from typer.testing import CliRunner

import swarmband.metrics as M
import swarmband.scenarios as S
from swarmband.cli import app
from swarmband.io import read_run
from swarmband.sim import CenterPath, gpx_path

GPX_DIR = Path(__file__).resolve().parents[1] / "examples" / "gpx"
WALK = "cerknicko-jezero.gpx"  # a walk with GPS jumps of tens of m/s
WALK2 = "korita-zbevnica.gpx"  # a walk with points without time
DRIVE = "around-visnjan-with-car.gpx"  # a drive, ~8 m/s median, with gaps
TRACKS = (WALK, WALK2, DRIVE)

runner = CliRunner()


def track(name: str) -> Path:
    """The GPX file, shipped with the examples."""
    p = GPX_DIR / name
    assert p.is_file(), f"the GPS track {p} is missing from the project"
    return p


def raw_points(p: Path) -> list[gpxpy.gpx.GPXTrackPoint]:
    g = gpxpy.parse(p.read_text(encoding="utf-8"))
    return [q for trk in g.tracks for seg in trk.segments for q in seg.points]


def haversine(
    lat1: npt.ArrayLike, lon1: npt.ArrayLike, lat2: npt.ArrayLike, lon2: npt.ArrayLike
) -> np.ndarray:
    """Great-circle distance in metres (independent of the package's projection)."""
    R = 6_371_000.0
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dp, dl = p2 - p1, np.radians(np.subtract(lon2, lon1))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return np.asarray(2 * R * np.arcsin(np.sqrt(a)), dtype=np.float64)


def raw_timed(p: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(dt [s], speed [m/s])`` between consecutive timed points of the file, in file order."""
    pts = [q for q in raw_points(p) if q.time is not None]
    t = np.array([q.time.timestamp() for q in pts if q.time is not None])
    lat = np.array([q.latitude for q in pts])
    lon = np.array([q.longitude for q in pts])
    dt = np.diff(t)
    d = haversine(lat[:-1], lon[:-1], lat[1:], lon[1:])
    return dt, d / np.maximum(dt, 1e-9)


def cleaned_speed(path: CenterPath) -> np.ndarray:
    return np.asarray(np.hypot(*np.diff(path.xy, axis=0).T) / np.diff(path.t), dtype=np.float64)


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


# -- loading the tracks -----------------------------------------------------------------------


@pytest.mark.parametrize("name", TRACKS)
def test_each_track_loads_in_a_local_utm_frame(name: str) -> None:
    p = track(name)
    path, frame = gpx_path(p)
    assert path.t.shape[0] > 100 and path.xy.shape == (path.t.shape[0], 2)
    assert path.t[0] == 0.0 and np.all(np.diff(path.t) > 0)
    assert np.all(np.isfinite(path.xy))
    # the tracks are in Slovenia / Istria: UTM zone 33 north
    assert frame.zone == "33N" and frame.epsg == 32633
    meta = frame.as_metadata()
    assert meta["utm_zone"] == "33N" and meta["utm_epsg"] == "32633"
    assert float(meta["origin_easting"]) == frame.origin_easting
    assert float(meta["origin_northing"]) == frame.origin_northing
    # the origin is (about) the first timed point: inverse-project it and compare
    first = next(q for q in raw_points(p) if q.time is not None)
    inv = Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True)
    lon, lat = inv.transform(frame.origin_easting, frame.origin_northing)
    assert haversine(np.array(lat), np.array(lon), first.latitude, first.longitude) < 2.0
    # a local frame: kilometres, not UTM's millions of metres
    assert np.hypot(*path.xy[0]) < 5.0
    assert np.abs(path.xy).max() < 20_000.0


def test_walk_glitches_are_reported_and_removed() -> None:
    p = track(WALK)
    _, v_raw = raw_timed(p)
    assert v_raw.max() > 20.0, "the walk should contain a GPS jump of tens of m/s"
    path, _ = gpx_path(p)
    log = " | ".join(path.log)
    assert "GPS jumps" in log and "dropped" in log, log
    assert all(line.startswith(f"{WALK}: ") for line in path.log)
    assert cleaned_speed(path).max() < 6.0, "a walker's centre faster than 6 m/s"


def test_points_without_time_are_reported() -> None:
    p = track(WALK2)
    untimed = sum(q.time is None for q in raw_points(p))
    assert untimed > 0
    path, _ = gpx_path(p)
    assert any(f"{untimed} points without a timestamp" in line for line in path.log), path.log
    assert cleaned_speed(path).max() < 6.0


def test_drive_gaps_are_reported_and_speed_stays_plausible() -> None:
    p = track(DRIVE)
    dt_raw, v_raw = raw_timed(p)
    assert dt_raw.max() > 30.0
    path, _ = gpx_path(p)
    assert any("gaps longer than" in line for line in path.log), path.log
    v = cleaned_speed(path)
    assert v.max() < 40.0, "a car's centre faster than 144 km/h"
    assert v.max() <= 1.01 * v_raw.max()  # haversine vs UTM scale: ~0.1 %
    assert path.duration > 400.0


def test_time_scale_stretches_time_only() -> None:
    p = track(DRIVE)
    a, _ = gpx_path(p)
    b, _ = gpx_path(p, time_scale=4.0)
    assert np.allclose(b.t, 4.0 * a.t)
    assert np.array_equal(a.xy, b.xy)
    assert np.allclose(cleaned_speed(b), cleaned_speed(a) / 4.0)


# -- runs driven by the tracks -------------------------------------------------------------

WALK_SCENARIO = """\
name = "gpx-walk"
description = "8 robots escort a GPS-tracked walker"

[swarm]
n_robots = 8
vehicle = "holonomic"
max_speed = 3.0
sensing_radius = 40.0

[formation]
shape = "circle"
R_star = 10.0
gamma = 1.0
dR_avoid = 6.0
perp_until = 40.0

[center]
path = "gpx"
file = "{file}"

[init]
spread = 15.0

[sim]
duration = 300.0
dt = 0.1
record_every = 5
"""


def test_gpx_walk_scenario_runs_and_records_the_frame(tmp_path: Path) -> None:
    """8 robots on a 10 m circle around the walker, the first 300 s.

    Measured (seeds 0-3): band_fraction_final 1, time_to_band 7-30 s, no collisions,
    spacing_cv 0.001, centroid within 0.9-1.5 m of the walker after 60 s.
    """
    p = track(WALK)
    scn = tmp_path / "walk.toml"
    scn.write_text(WALK_SCENARIO.format(file=p.as_posix()), encoding="utf-8")
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", str(scn), "--out", str(out), "--no-figures", "--quiet"])
    assert res.exit_code == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "complete"
    for key in M.METRIC_NAMES:
        assert isinstance(metrics[key], int | float) and math.isfinite(metrics[key]), key
    assert metrics["collisions"] == 0
    assert metrics["band_fraction_final"] == 1.0
    assert metrics["time_to_band"] < 120.0
    assert any("GPS jumps" in line for line in metrics["log"])
    _, frame = gpx_path(p)
    meta = pq.read_schema(out / "trajectory.parquet").metadata
    assert meta[b"swarmband.utm_zone"] == b"33N"
    assert meta[b"swarmband.utm_epsg"] == b"32633"
    assert float(meta[b"swarmband.origin_easting"]) == frame.origin_easting
    assert float(meta[b"swarmband.origin_northing"]) == frame.origin_northing
    tr = read_run(out)
    f = tr.formation
    assert np.hypot(f["xc"][-1] - f["xc"][0], f["yc"][-1] - f["yc"][0]) > 20.0
    assert np.nanmax(M.center_offset(tr)[tr.t >= 60.0]) < 3.0


def test_gpx_file_is_resolved_relative_to_the_scenario_file(tmp_path: Path) -> None:
    p = track(WALK)
    sub = tmp_path / "scenarios"
    sub.mkdir()
    scn = sub / "walk.toml"
    rel_file = Path(os.path.relpath(p.resolve(), sub.resolve())).as_posix()
    assert not Path(rel_file).is_absolute()
    scn.write_text(WALK_SCENARIO.format(file=rel_file), encoding="utf-8")
    loaded = S.load(str(scn))
    spec = S.build(loaded.scenario, loaded.source, loaded.base_dir)
    expected, _ = gpx_path(p)
    assert np.array_equal(spec.center.xy, expected.xy)
    assert spec.meta["utm_zone"] == "33N"


CONVOY_SCENARIO = """\
name = "gpx-convoy"

[swarm]
n_robots = 16
max_speed = 3.0
sensing_radius = 15.0

[formation]
shape = "ellipse"
R_star = 27.0
gamma = 0.55
dR_avoid = 3.5
perp_until = 40.0
dR_avoid_fill = 0.9

[convoy]
gpx = "{file}"
time_scale = 4.0
n_vehicles = 3
time_gap = 12.0
margin = 15.0

[init]
spread = 40.0

[sim]
duration = 300.0
dt = 0.1
record_every = 10
"""


def test_convoy_follows_a_recorded_drive_time_scaled(tmp_path: Path) -> None:
    """The drive played at a quarter of its speed (about 2 m/s) as the convoy's road.

    Measured (seeds 0-2): no collisions, robots >= 8.8 m from the vehicles, mean band
    fraction after 60 s 0.94, lead vehicle 174 m from its start after 300 s.
    """
    p = track(DRIVE)
    scn = tmp_path / "convoy.toml"
    scn.write_text(CONVOY_SCENARIO.format(file=p.as_posix()), encoding="utf-8")
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", str(scn), "--out", str(out), "--no-figures", "--quiet"])
    assert res.exit_code == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "complete" and metrics["collisions"] == 0
    meta = pq.read_schema(out / "trajectory.parquet").metadata
    assert meta[b"swarmband.utm_zone"] == b"33N"
    tr = read_run(out)
    assert tr.obstacles.shape == (tr.n_steps, 3, 2)
    # the lead vehicle is where the (time-scaled) recording puts it
    path, _ = gpx_path(p, time_scale=4.0)
    lead = np.array([path.position(float(t)) for t in tr.t])
    assert np.max(np.hypot(*(tr.obstacles[:, 0] - lead).T)) < 1.0
    assert np.hypot(*(tr.obstacles[-1, 0] - tr.obstacles[0, 0])) > 100.0
    d = np.hypot(*(tr.pos[:, :, None, :] - tr.obstacles[:, None, :, :]).transpose(3, 0, 1, 2))
    assert d[tr.t >= 5.0].min() > 1.5 + 0.3
    assert np.nanmean(M.band_fraction(tr)[tr.t >= 60.0]) >= 0.8


# -- bad GPX input: exit 2, one line naming the file and the key -----------------------------

GARBAGE = "this is <not> a GPX & file\n\x01\x02 at all\n"
NO_TIME = (
    '<?xml version="1.0"?>\n'
    '<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">'
    "<trk><trkseg>"
    '<trkpt lat="45.80" lon="14.30"><ele>500</ele></trkpt>'
    '<trkpt lat="45.801" lon="14.301"><ele>501</ele></trkpt>'
    "</trkseg></trk></gpx>\n"
)


@pytest.mark.parametrize(
    ("content", "what"),
    [(None, "no such GPX file"), (GARBAGE, "malformed GPX"), (NO_TIME, "timestamp")],
    ids=["missing", "garbage", "no-timestamps"],
)
def test_bad_gpx_for_center_exits_2_with_one_line(
    tmp_path: Path, content: str | None, what: str
) -> None:
    gpx = tmp_path / "track.gpx"
    if content is not None:
        gpx.write_text(content, encoding="utf-8")
    scn = tmp_path / "walk.toml"
    scn.write_text(WALK_SCENARIO.format(file=gpx.as_posix()), encoding="utf-8")
    res = runner.invoke(app, ["run", str(scn), "--out", str(tmp_path / "out"), "--no-figures"])
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert line.startswith("swarmband: error: ")
    assert str(scn) in line and "center.file" in line and str(gpx) in line, line
    assert what in line, line
    assert not (tmp_path / "out").exists()


def test_bad_gpx_for_convoy_names_convoy_gpx(tmp_path: Path) -> None:
    gpx = tmp_path / "drive.gpx"
    gpx.write_text(NO_TIME, encoding="utf-8")
    scn = tmp_path / "convoy.toml"
    scn.write_text(CONVOY_SCENARIO.format(file=gpx.as_posix()), encoding="utf-8")
    res = runner.invoke(app, ["run", str(scn), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "convoy.gpx" in line and str(gpx) in line and "timestamp" in line, line


def test_bad_gpx_end_to_end_no_traceback(tmp_path: Path) -> None:
    """The same through the real command (a fresh interpreter), malformed file."""
    gpx = tmp_path / "track.gpx"
    gpx.write_text(GARBAGE, encoding="utf-8")
    scn = tmp_path / "walk.toml"
    scn.write_text(WALK_SCENARIO.format(file=gpx.as_posix()), encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "swarmband", "run", str(scn), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    line = one_line(proc.stderr)
    assert "center.file" in line and str(gpx) in line and "malformed GPX" in line
    assert proc.stdout == ""
