"""The MCAP export for Foxglove (``swarmband.io.mcap``, ``swarmband export RUN --mcap``).

The file is read back with the ``mcap`` package and its protobuf payloads decoded with the
descriptors the file itself carries (a small wire-format reader below: no protobuf runtime),
so that the checks are on what Foxglove would display, not on the writer's inputs.
"""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from pyproj import Transformer
from typer.testing import CliRunner

import swarmband
from cli_output import one_line
from swarmband.cli import app
from swarmband.errors import InvalidInput
from swarmband.fields import elliptic_distance, to_formation_frame
from swarmband.io import read_run, write_run
from swarmband.io.mcap import ellipse_points, write_mcap
from swarmband.sim.trajectory import Trajectory

runner = CliRunner()
GPX_DIR = Path(__file__).resolve().parents[1] / "examples" / "gpx"
WALK = "cerknicko-jezero.gpx"
SCHEMAS = {
    "/robots": "foxglove.PosesInFrame",
    "/scene": "foxglove.SceneUpdate",
    "/center": "foxglove.PoseInFrame",
}
GPS_SCHEMAS = {"/gps": "foxglove.LocationFix", "/gps/robots": "foxglove.LocationFix"}
# a GPS frame: UTM 33N, the origin a point near Cerknica (Slovenia)
LAT0, LON0 = 45.75, 14.36
E0, N0 = Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON0, LAT0)
GPS_META = {
    "utm_epsg": "32633",
    "utm_zone": "33N",
    "origin_easting": repr(E0),
    "origin_northing": repr(N0),
}


# -- a protobuf wire-format reader driven by the file's own descriptors ----------------------


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return value, i


def _wire(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """``(field number, wire type, raw value)`` of each field of one message."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        wt = key & 7
        if wt == 0:
            v, i = _varint(buf, i)
        elif wt == 1:
            v, i = buf[i : i + 8], i + 8
        elif wt == 2:
            n, i = _varint(buf, i)
            v, i = buf[i : i + n], i + n
        elif wt == 5:
            v, i = buf[i : i + 4], i + 4
        else:
            raise AssertionError(f"unexpected wire type {wt}")
        yield key >> 3, wt, v


# FieldDescriptorProto.Type values
DOUBLE, FLOAT, BOOL, STRING, MESSAGE, BYTES = 1, 2, 8, 9, 11, 12
REPEATED = 3


class Decoder:
    """Decodes messages of the types in a FileDescriptorSet (an MCAP protobuf schema)."""

    def __init__(self, descriptor_set: bytes) -> None:
        # full name -> field number -> (name, type, type_name, repeated)
        self.types: dict[str, dict[int, tuple[str, int, str, bool]]] = {}
        for num, _, file in _wire(descriptor_set):
            if num != 1:  # FileDescriptorSet.file
                continue
            fields = list(_wire(file))
            package = next((v.decode() for n, _, v in fields if n == 2), "")
            for n, _, msg in fields:
                if n == 4:  # FileDescriptorProto.message_type
                    self._message(msg, f".{package}" if package else "")

    def _message(self, msg: bytes, scope: str) -> None:
        fields = list(_wire(msg))
        name = next(v.decode() for n, _, v in fields if n == 1)
        full = f"{scope}.{name}"
        table: dict[int, tuple[str, int, str, bool]] = {}
        for n, _, v in fields:
            if n == 2:  # DescriptorProto.field
                f = {k: val for k, _, val in _wire(v)}
                table[f[3]] = (
                    f[1].decode(),
                    f[5],
                    f.get(6, b"").decode(),
                    f.get(4) == REPEATED,
                )
            elif n == 3:  # nested_type
                self._message(v, full)
        self.types[full] = table

    def decode(self, buf: bytes, type_name: str) -> dict[str, Any]:
        table = self.types[type_name if type_name.startswith(".") else f".{type_name}"]
        out: dict[str, Any] = {}
        for num, wt, raw in _wire(buf):
            name, typ, sub, repeated = table[num]
            if typ == DOUBLE and wt == 2:  # packed
                values: list[Any] = list(struct.unpack(f"<{len(raw) // 8}d", raw))
            elif typ == DOUBLE:
                values = [struct.unpack("<d", raw)[0]]
            elif typ == FLOAT:
                values = [struct.unpack("<f", raw)[0]]
            elif typ == STRING:
                values = [raw.decode()]
            elif typ == BYTES:
                values = [raw]
            elif typ == MESSAGE:
                values = [self.decode(raw, sub)]
            elif typ == BOOL:
                values = [bool(raw)]
            else:  # integers and enums
                values = [raw]
            if repeated:
                out.setdefault(name, []).extend(values)
            else:
                out[name] = values[-1]
        return out


def read_mcap(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Each topic's ``(log_time, decoded message)`` in file order."""
    out: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    decoders: dict[int, Decoder] = {}
    with path.open("rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "protobuf"
            assert channel.message_encoding == "protobuf"
            dec = decoders.setdefault(schema.id, Decoder(schema.data))
            out.setdefault(channel.topic, []).append(
                (message.log_time, dec.decode(message.data, schema.name))
            )
    return out


def schema_names(path: Path) -> dict[str, str]:
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}


def xyz(v: dict[str, Any]) -> tuple[float, float, float]:
    """A Vector3/Point3 (proto3 leaves out zeros)."""
    return v.get("x", 0.0), v.get("y", 0.0), v.get("z", 0.0)


def yaw_of(q: dict[str, Any]) -> float:
    assert q.get("x", 0.0) == 0.0 and q.get("y", 0.0) == 0.0
    return 2.0 * math.atan2(q.get("z", 0.0), q.get("w", 0.0))


def same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2.0 * math.pi)) < 1e-9


# -- trajectories -----------------------------------------------------------------------------


def hand_trajectory(meta: dict[str, Any] | None = None) -> Trajectory:
    """5 steps, 3 robots (robot 2 fails after step 2), one obstacle, a rotated ellipse."""
    T, n = 5, 3
    t = np.arange(T) * 0.5
    rng = np.random.default_rng(1)
    pos = rng.uniform(-15.0, 15.0, size=(T, n, 2))
    heading = rng.uniform(-math.pi, math.pi, size=(T, n))
    active = np.ones((T, n), dtype=bool)
    active[3:, 2] = False
    form = {
        "xc": 2.0 + t,
        "yc": -1.0 + 0.5 * t,
        "phi": np.full(T, 0.7),
        "R_star": np.full(T, 10.0),
        "gamma": np.full(T, 0.5),
        "dR_in": np.full(T, 2.0),
        "dR_out": np.full(T, 3.0),
        "dR_avoid": np.full(T, 4.0),
        "n_active": active.sum(1).astype(np.float64),
    }
    obstacles = np.stack([20.0 + t, np.full(T, 5.0)], axis=-1)[:, None, :]  # [T, 1, 2]
    return Trajectory(
        t=t,
        pos=pos,
        heading=heading,
        speed=np.ones((T, n)),
        active=active,
        formation=form,
        vehicle_radius=np.array([0.3, 0.4, 0.5]),
        obstacles=obstacles,
        meta={"scenario": "hand", "obstacle_radii": [1.5], **(meta or {})},
    )


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory) -> tuple[Trajectory, Path]:
    traj = hand_trajectory()
    return traj, write_mcap(tmp_path_factory.mktemp("mcap") / "hand.mcap", traj)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real (2 s) run folder of paper-circle."""
    out = tmp_path_factory.mktemp("cli") / "run"
    swarmband.simulate("paper-circle", overrides={"sim.duration": 2.0}).write(out)
    return out


# -- the ellipse convention -------------------------------------------------------------------


@pytest.mark.parametrize(("gamma", "phi"), [(1.0, 0.0), (0.5, 0.7), (0.2, -2.5), (0.9, 3.1)])
def test_ellipse_points_lie_at_their_elliptic_distance(gamma: float, phi: float) -> None:
    c = (3.0, -4.0)
    for level in (0.5, 8.0, 24.0):
        pts = ellipse_points(level, gamma, phi, c)
        r = elliptic_distance(to_formation_frame(pts, c, phi), gamma)
        np.testing.assert_allclose(r, level, rtol=1e-12)
        # the semi-axis R* lies along the heading, gamma R* across it (erratum E1)
        np.testing.assert_allclose(
            pts[0], [c[0] + level * math.cos(phi), c[1] + level * math.sin(phi)], atol=1e-12
        )
        assert np.hypot(*(pts - c).T).min() == pytest.approx(gamma * level, rel=1e-3)


# -- the file ---------------------------------------------------------------------------------


def test_topics_schemas_counts_and_log_times(hand: tuple[Trajectory, Path]) -> None:
    traj, path = hand
    assert schema_names(path) == SCHEMAS, "no /gps without a GPS frame"
    msgs = read_mcap(path)
    ns = [round(x * 1e9) for x in traj.t]
    for topic in SCHEMAS:
        assert [lt for lt, _ in msgs[topic]] == ns, topic  # one per step, at t
        for lt, m in msgs[topic]:  # a SceneUpdate has no stamp of its own; its entities do
            for stamped in m["entities"] if topic == "/scene" else [m]:
                stamp = stamped.get("timestamp", {})
                assert stamp.get("seconds", 0) * 10**9 + stamp.get("nanos", 0) == lt
    assert not list(path.parent.glob(".*.tmp")), "the temporary file was left behind"


def test_robot_poses_are_the_trajectory(hand: tuple[Trajectory, Path]) -> None:
    traj, path = hand
    for k, (_, m) in enumerate(read_mcap(path)["/robots"]):
        assert m["frame_id"] == "world"
        ids = np.flatnonzero(traj.active[k])
        poses = m.get("poses", [])
        assert len(poses) == ids.size  # inactive robots left out
        for i, pose in zip(ids, poses, strict=True):
            assert xyz(pose["position"]) == (*traj.pos[k, i], 0.0)
            assert same_angle(yaw_of(pose["orientation"]), traj.heading[k, i])


def test_center_pose_is_the_formation_centre(hand: tuple[Trajectory, Path]) -> None:
    traj, path = hand
    f = traj.formation
    for k, (_, m) in enumerate(read_mcap(path)["/center"]):
        assert m["frame_id"] == "world"
        assert xyz(m["pose"]["position"]) == (f["xc"][k], f["yc"][k], 0.0)
        assert same_angle(yaw_of(m["pose"]["orientation"]), f["phi"][k])


def test_scene_draws_the_band_robots_centre_and_obstacles(hand: tuple[Trajectory, Path]) -> None:
    traj, path = hand
    f = traj.formation
    updates = read_mcap(path)["/scene"]
    for k, (_, m) in enumerate(updates):
        assert [d.get("type", 0) for d in m["deletions"]] == [1], "each update clears all"
        ents = {e["id"]: e for e in m["entities"]}
        assert all(e["frame_id"] == "world" for e in ents.values())
        c = (f["xc"][k], f["yc"][k])
        for name, level in (("R_star", 10.0), ("band_inner", 8.0), ("band_outer", 13.0)):
            (line,) = ents[name]["lines"]
            pts = np.array([xyz(p) for p in line["points"]])
            assert pts.shape[0] >= 64 and np.all(pts[:, 2] == 0.0)
            r = elliptic_distance(to_formation_frame(pts[:, :2], c, f["phi"][k]), f["gamma"][k])
            np.testing.assert_allclose(r, level, rtol=1e-12)
        robots = sorted(i for i in ents if i.startswith("robot"))
        assert robots == [f"robot{i}" for i in np.flatnonzero(traj.active[k])]
        for name in robots:
            i = int(name.removeprefix("robot"))
            (cyl,) = ents[name]["cylinders"]
            x, y, _ = xyz(cyl["pose"]["position"])
            assert (x, y) == tuple(traj.pos[k, i])
            assert xyz(cyl["size"])[:2] == (2 * traj.vehicle_radius[i],) * 2
            (arrow,) = ents[name]["arrows"]
            assert same_angle(yaw_of(arrow["pose"]["orientation"]), traj.heading[k, i])
        (sphere,) = ents["center"]["spheres"]
        assert xyz(sphere["pose"]["position"])[:2] == c
        (obs,) = ents["obstacle0"]["cylinders"]
        assert xyz(obs["pose"]["position"])[:2] == tuple(traj.obstacles[k, 0])
        assert xyz(obs["size"])[:2] == (3.0, 3.0)  # obstacle_radii [1.5]


def test_obstacle_radius_defaults_to_half_a_metre(tmp_path: Path) -> None:
    traj = hand_trajectory()
    del traj.meta["obstacle_radii"]
    (_, m) = read_mcap(write_mcap(tmp_path / "x.mcap", traj))["/scene"][0]
    (obs,) = next(e for e in m["entities"] if e["id"] == "obstacle0")["cylinders"]
    assert xyz(obs["size"])[:2] == (1.0, 1.0)


def test_gps_frame_gives_latitude_and_longitude(tmp_path: Path) -> None:
    traj = hand_trajectory(GPS_META)
    traj.formation["xc"][:] = 0.0
    traj.formation["yc"][:] = np.arange(traj.n_steps) * 100.0  # 100 m north per step
    path = write_mcap(tmp_path / "gps.mcap", traj)
    assert schema_names(path) == {**SCHEMAS, **GPS_SCHEMAS}
    msgs = read_mcap(path)
    centre = msgs["/gps"]
    assert [lt for lt, _ in centre] == [round(x * 1e9) for x in traj.t]
    lat = np.array([m["latitude"] for _, m in centre])
    lon = np.array([m["longitude"] for _, m in centre])
    assert abs(lat[0] - LAT0) < 1e-9 and abs(lon[0] - LON0) < 1e-9  # the origin itself
    np.testing.assert_allclose(np.diff(lat), 100.0 / 111_132.0, rtol=2e-3)  # ~111.1 km/deg
    assert np.all(np.abs(lon - LON0) < 1e-4)
    robots = msgs["/gps/robots"]
    assert len(robots) == int(traj.active.sum())
    assert {m["frame_id"] for _, m in robots} == {"robot0", "robot1", "robot2"}
    for _, m in robots:  # within the 15 m square around the origin
        assert abs(m["latitude"] - LAT0) < 2e-4 and abs(m["longitude"] - LON0) < 3e-4


def test_gps_frame_survives_the_run_folder(tmp_path: Path) -> None:
    write_run(tmp_path / "run", hand_trajectory(GPS_META), "", {}, swarmband.__version__)
    path = write_mcap(tmp_path / "x.mcap", read_run(tmp_path / "run"))
    assert set(schema_names(path)) == {*SCHEMAS, *GPS_SCHEMAS}


def test_malformed_gps_frame_is_invalid_input(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="GPS frame"):
        write_mcap(tmp_path / "x.mcap", hand_trajectory({**GPS_META, "utm_epsg": "zone 33"}))
    assert not list(tmp_path.iterdir())


def test_gpx_walk_run_has_a_plausible_track(tmp_path: Path) -> None:
    assert (GPX_DIR / WALK).is_file(), f"the GPS track {GPX_DIR / WALK} is missing"
    scn = tmp_path / "walk.toml"
    scn.write_text(
        f'name = "gpx-walk"\n[swarm]\nn_robots = 4\nvehicle = "holonomic"\n'
        f'[formation]\nshape = "circle"\nR_star = 10.0\ngamma = 1.0\ndR_avoid = 6.0\n'
        f'[center]\npath = "gpx"\nfile = "{(GPX_DIR / WALK).as_posix()}"\n'
        f"[sim]\nduration = 20.0\ndt = 0.1\nrecord_every = 5\n",
        encoding="utf-8",
    )
    traj = swarmband.simulate(str(scn)).trajectory
    msgs = read_mcap(write_mcap(tmp_path / "walk.mcap", traj))
    assert len(msgs["/gps"]) == traj.n_steps
    lat = np.array([m["latitude"] for _, m in msgs["/gps"]])
    lon = np.array([m["longitude"] for _, m in msgs["/gps"]])
    # the walk around Cerknica lake, Slovenia; a walker covers well under 100 m in 20 s
    assert np.all((45.6 < lat) & (lat < 45.9)) and np.all((14.2 < lon) & (lon < 14.5))
    assert np.ptp(lat) < 1e-3 and np.ptp(lon) < 1.5e-3
    assert len(msgs["/gps/robots"]) == 4 * traj.n_steps


def test_empty_trajectory_is_invalid_input(tmp_path: Path) -> None:
    traj = hand_trajectory()
    traj.t, traj.pos, traj.heading = traj.t[:0], traj.pos[:0], traj.heading[:0]
    traj.active, traj.speed = traj.active[:0], traj.speed[:0]
    with pytest.raises(InvalidInput, match="empty") as err:
        write_mcap(tmp_path / "x.mcap", traj)
    assert "\n" not in str(err.value)
    assert not list(tmp_path.iterdir())


def test_write_replaces_an_existing_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"old")
    write_mcap(path, hand_trajectory())
    assert set(read_mcap(path)) == set(SCHEMAS)
    assert [p.name for p in tmp_path.iterdir()] == ["x.mcap"]


# -- swarmband export -------------------------------------------------------------------------


def test_export_writes_run_mcap_and_refuses_to_overwrite(run_dir: Path) -> None:
    target = run_dir / "run.mcap"
    res = runner.invoke(app, ["export", str(run_dir), "--mcap"])
    assert res.exit_code == 0, res.stderr
    assert res.stdout.strip() == str(target)
    traj = read_run(run_dir)
    msgs = read_mcap(target)
    assert {t: len(m) for t, m in msgs.items()} == dict.fromkeys(SCHEMAS, traj.n_steps)
    mtime = target.stat().st_mtime_ns

    res = runner.invoke(app, ["export", str(run_dir), "--mcap"])
    assert res.exit_code == 2
    assert "--force" in one_line(res.stderr)
    assert target.stat().st_mtime_ns == mtime, "overwritten without --force"

    res = runner.invoke(app, ["export", str(run_dir), "--mcap", "--force"])
    assert res.exit_code == 0, res.stderr
    assert {t: len(m) for t, m in read_mcap(target).items()} == dict.fromkeys(SCHEMAS, traj.n_steps)


def test_export_out_file(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "elsewhere.mcap"
    res = runner.invoke(app, ["export", str(run_dir), "--mcap", "--out", str(out)])
    assert res.exit_code == 0, res.stderr
    assert res.stdout.strip() == str(out) and set(read_mcap(out)) == set(SCHEMAS)
    res = runner.invoke(app, ["export", str(run_dir), "--mcap", "--out", str(tmp_path / "no/x")])
    assert res.exit_code == 2 and "no such folder" in one_line(res.stderr)


def test_export_without_a_format_names_the_formats(run_dir: Path) -> None:
    res = runner.invoke(app, ["export", str(run_dir)])
    assert res.exit_code == 2
    assert "--mcap" in one_line(res.stderr)


def test_export_of_a_folder_that_is_not_a_run_exits_2(tmp_path: Path) -> None:
    res = runner.invoke(app, ["export", str(tmp_path), "--mcap"])
    assert res.exit_code == 2
    assert "not a run folder" in one_line(res.stderr)
    # end to end, in a fresh interpreter: no traceback either
    proc = subprocess.run(
        [sys.executable, "-m", "swarmband", "export", str(tmp_path / "nope"), "--mcap"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "no such run folder" in one_line(proc.stderr)
    assert not list(tmp_path.iterdir())
