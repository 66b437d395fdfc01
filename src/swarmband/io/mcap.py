"""A run as an MCAP file for Foxglove: the swarm, its formation and band, and its GPS track.

One message per recorded step on each topic, logged at the step's time ``t`` (seconds from
the start of the run, as nanoseconds), protobuf-encoded with Foxglove's own schemas:

- ``/robots`` (``foxglove.PosesInFrame``, frame ``world``): one pose per active robot, its
  heading as a rotation about z.
- ``/scene`` (``foxglove.SceneUpdate``, frame ``world``): the R* ellipse and the band's
  inner (R* - dR_in) and outer (R* + dR_out) ellipses as line loops, each active robot as a
  cylinder of its vehicle radius with an arrow along its heading, the formation centre as a
  small sphere and the obstacles (convoy vehicles) as cylinders. Each update deletes the
  previous one's entities first, so that a robot that fails disappears.
- ``/center`` (``foxglove.PoseInFrame``, frame ``world``): the formation centre, oriented
  along the formation's heading phi.
- ``/gps`` and ``/gps/robots`` (``foxglove.LocationFix``): only for a run in a GPS frame
  (a GPX centre path or convoy): the centre, and each active robot (frame ``robot{i}``), in
  latitude and longitude.

In Foxglove, a 3D panel (display frame ``world``) shows ``/scene``, ``/robots`` and
``/center``; a Map panel shows ``/gps`` and ``/gps/robots``.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple, cast

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import to_world_frame
from swarmband.sim.trajectory import Trajectory

FloatArray = npt.NDArray[np.float64]

FRAME = "world"
ELLIPSE_POINTS = 96  # segments of each drawn ellipse: under 0.1 % radial error at R* = 100 m
DEFAULT_OBSTACLE_RADIUS = 0.5  # metres, where the run does not record obstacle_radii
CENTER_DIAMETER = 0.5  # metres, the centre's sphere
BODY_HEIGHT = 0.3  # metres, the robots' and obstacles' cylinders
LINE_PIXELS = 2.0  # thickness of the ellipses, in screen pixels (scale invariant)

# what the file's "swarmband" metadata record holds, where the run has it
_META_KEYS = ("scenario", "seed", "utm_epsg", "utm_zone", "origin_easting", "origin_northing")

# RGBA, 0-1
_R_STAR_COLOR = (0.1, 0.75, 0.25, 1.0)
_BAND_COLOR = (0.55, 0.55, 0.6, 0.8)
_ROBOT_COLOR = (0.15, 0.45, 0.95, 1.0)
_ARROW_COLOR = (1.0, 0.85, 0.1, 1.0)
_CENTER_COLOR = (0.9, 0.15, 0.15, 1.0)
_OBSTACLE_COLOR = (1.0, 0.5, 0.0, 0.9)


def ellipse_points(
    level: float, gamma: float, phi: float, center: tuple[float, float], n: int = ELLIPSE_POINTS
) -> FloatArray:
    """``[n, 2]`` world points of the ellipse of elliptic distance ``level``.

    In the formation frame the ellipse ``r = level`` of (16) is ``(level cos s, gamma level
    sin s)`` (semi-axis R* along the heading, gamma R* across, erratum E1); it is rotated by
    ``R(phi)`` and moved to the centre, the inverse of :func:`~swarmband.fields.to_formation_frame`.
    """
    s = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pf = np.stack([level * np.cos(s), gamma * level * np.sin(s)], axis=-1)
    return np.asarray(to_world_frame(pf, phi) + np.asarray(center, dtype=np.float64))


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of the rotation by ``yaw`` radians about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def _log_times(t: FloatArray) -> list[int]:
    """Nanoseconds of each step's time ``[T]``; MCAP's log times are unsigned."""
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise InvalidInput("trajectory t: times must be finite and >= 0 s to write MCAP")
    ns: list[int] = np.round(t * 1e9).astype(np.int64).tolist()
    return ns


def gps_frame(meta: dict[str, Any]) -> tuple[int, float, float] | None:
    """``(utm_epsg, origin_easting, origin_northing)`` of a run in a GPS frame, else None.

    A GPX run records them (as strings, :class:`swarmband.sim.gpx.LocalFrame`) in its meta,
    and :func:`~swarmband.io.runfolder.read_run` reads them back from the Parquet metadata.

    Raises:
        InvalidInput: the frame is recorded but malformed.
    """
    keys = ("utm_epsg", "origin_easting", "origin_northing")
    if not any(k in meta for k in keys):
        return None
    try:
        epsg = int(str(meta["utm_epsg"]))
        east, north = float(meta["origin_easting"]), float(meta["origin_northing"])
    except (KeyError, ValueError, TypeError):
        got = {k: meta.get(k) for k in keys}
        raise InvalidInput(f"trajectory meta: malformed GPS frame {got!r}") from None
    if not (math.isfinite(east) and math.isfinite(north)):
        raise InvalidInput(f"trajectory meta: GPS origin ({east}, {north}) is not finite")
    return epsg, east, north


def local_to_latlon(
    meta: dict[str, Any],
) -> Callable[[FloatArray], tuple[FloatArray, FloatArray]] | None:
    """For a run in a GPS frame, a function of local positions ``[..., 2]`` (metres east and
    north of the recorded origin in its UTM zone) to ``(lat, lon)`` in degrees, each
    ``[...]``; None for a run without one."""
    frame = gps_frame(meta)
    if frame is None:
        return None
    from pyproj import Transformer  # only GPS runs pay for PROJ's start-up

    epsg, east, north = frame
    to_wgs84 = Transformer.from_crs(f"EPSG:{epsg}", "EPSG:4326", always_xy=True)

    def convert(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        lon, lat = to_wgs84.transform(p[..., 0] + east, p[..., 1] + north)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    return convert


def _check(traj: Trajectory) -> None:
    """Raise InvalidInput for a trajectory that cannot be drawn: empty, or mismatched shapes."""
    T, n = traj.n_steps, traj.n_robots
    if T == 0:
        raise InvalidInput("trajectory: empty (no recorded step), nothing to write to MCAP")
    for name, a, shape in (
        ("pos", traj.pos, (T, n, 2)),
        ("heading", traj.heading, (T, n)),
        ("active", traj.active, (T, n)),
    ):
        if a.shape != shape:
            raise InvalidInput(f"trajectory {name}: shape {a.shape}, must be {shape}")
    if traj.vehicle_radius.shape != (n,):
        raise InvalidInput(
            f"trajectory vehicle_radius: shape {traj.vehicle_radius.shape}, must be ({n},)"
        )


def _obstacles(traj: Trajectory) -> tuple[FloatArray, list[float]]:
    """``[T, k, 2]`` obstacle positions (k = 0 without any) and their k radii."""
    obs = traj.obstacles
    if obs.ndim != 3 or obs.shape[0] != traj.n_steps or obs.shape[1] == 0:
        return np.zeros((traj.n_steps, 0, 2)), []
    radii = [float(r) for r in traj.meta.get("obstacle_radii") or []]
    k = obs.shape[1]
    radii = (radii + [DEFAULT_OBSTACLE_RADIUS] * k)[:k]  # pad: a run may record fewer
    return np.asarray(obs, dtype=np.float64), radii


class _Scene:
    """Builds the Foxglove messages of one step (the module imports foxglove only here)."""

    def __init__(self) -> None:
        import foxglove.messages as fm

        self.fm = fm

    def color(self, rgba: tuple[float, float, float, float]) -> Any:
        r, g, b, a = rgba
        return self.fm.Color(r=r, g=g, b=b, a=a)

    def pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        qx, qy, qz, qw = yaw_quaternion(yaw)
        return self.fm.Pose(
            position=self.fm.Vector3(x=x, y=y, z=z),
            orientation=self.fm.Quaternion(x=qx, y=qy, z=qz, w=qw),
        )

    def loop(self, pts: FloatArray, rgba: tuple[float, float, float, float]) -> Any:
        """A closed line through ``pts`` ``[m, 2]``."""
        return self.fm.LinePrimitive(
            type=self.fm.LinePrimitiveLineType.LineLoop,
            pose=self.pose(0.0, 0.0, 0.0),
            thickness=LINE_PIXELS,
            scale_invariant=True,
            points=[self.fm.Point3(x=x, y=y, z=0.0) for x, y in pts.tolist()],
            color=self.color(rgba),
        )

    def cylinder(
        self, x: float, y: float, radius: float, rgba: tuple[float, float, float, float]
    ) -> Any:
        return self.fm.CylinderPrimitive(
            pose=self.pose(x, y, 0.0, z=BODY_HEIGHT / 2.0),
            size=self.fm.Vector3(x=2.0 * radius, y=2.0 * radius, z=BODY_HEIGHT),
            bottom_scale=1.0,
            top_scale=1.0,
            color=self.color(rgba),
        )

    def arrow(self, x: float, y: float, yaw: float, radius: float) -> Any:
        """An arrow from the robot's centre along its heading, twice its radius beyond it."""
        length = 3.0 * radius
        return self.fm.ArrowPrimitive(
            pose=self.pose(x, y, yaw, z=BODY_HEIGHT + 0.05),
            shaft_length=0.7 * length,
            shaft_diameter=0.3 * radius,
            head_length=0.3 * length,
            head_diameter=0.8 * radius,
            color=self.color(_ARROW_COLOR),
        )

    def entity(self, stamp: Any, name: str, **primitives: Any) -> Any:
        return self.fm.SceneEntity(timestamp=stamp, frame_id=FRAME, id=name, **primitives)


def write_mcap(path: str | Path, traj: Trajectory) -> Path:
    """Write the run as an MCAP file that Foxglove opens (the topics of the module docstring).

    Written under a temporary name in the same folder, then renamed: ``path`` is either the
    whole file or untouched. An existing file at ``path`` is replaced.

    Args:
        path: the ``.mcap`` file to write.
        traj: the run: T recorded steps of n robots (``pos [T, n, 2]``, ``heading [T, n]``,
            ``active [T, n]``, formation columns ``[T]``, ``vehicle_radius [n]``,
            ``obstacles [T, k, 2]``).

    Returns:
        ``path``.

    Raises:
        InvalidInput: an empty trajectory (no recorded step), negative or non-finite times,
            mismatched array shapes, or a malformed GPS frame in ``traj.meta``.
        OSError: the file cannot be written (a read-only folder, a full disk: ``errno`` says
            which; the filename is ``path``); nothing is left behind.
    """
    _check(traj)
    out = Path(path)
    times = _log_times(np.asarray(traj.t, dtype=np.float64))
    to_latlon = local_to_latlon(traj.meta)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            sink = _Sink(fh)
            _write(sink, traj, times, to_latlon)
            if sink.error is not None:
                raise sink.error
        os.replace(tmp, out)
    except OSError as e:
        raise OSError(e.errno, e.strerror or str(e), str(out)) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return out


class _Sink:
    """The file foxglove's MCAP writer writes into, which never fails.

    After a failed write the writer prints a line for every message logged later (thousands
    on a full disk) and then raises an error that does not say why. So the first ``OSError``
    is kept, the rest of the writing goes nowhere (the positions the writer asks for are
    still counted), and :func:`write_mcap` raises that error once the writer is done.
    """

    def __init__(self, fh: BinaryIO) -> None:
        self.fh = fh
        self.error: OSError | None = None
        self.pos = 0
        self.end = 0

    def _do(self, op: Callable[[], object]) -> None:
        if self.error is None:
            try:
                op()
            except OSError as e:
                self.error = e

    def write(self, data: bytes) -> int:
        self._do(lambda: self.fh.write(data))
        self.pos += len(data)
        self.end = max(self.end, self.pos)
        return len(data)

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        if whence == os.SEEK_CUR and offset == 0:  # tell, without flushing the buffer
            return self.pos
        self.pos = offset + (0, self.pos, self.end)[whence]
        pos = self.pos
        self._do(lambda: self.fh.seek(pos))
        return pos

    def flush(self) -> None:
        self._do(self.fh.flush)


class _Step(NamedTuple):
    """One recorded step as the messages draw it: the robots shown, their poses, the centre."""

    k: int
    ids: list[int]  # the robots drawn
    xy: list[list[float]]  # [n][2]
    yaw: list[float]  # [n]
    xc: float
    yc: float
    phi: float
    gamma: float


class _Run:
    """The run's arrays as the writer reads them, step by step (:meth:`at`)."""

    def __init__(
        self,
        traj: Trajectory,
        to_latlon: Callable[[FloatArray], tuple[FloatArray, FloatArray]] | None,
    ) -> None:
        f = self.formation = traj.formation
        self.pos = np.asarray(traj.pos, dtype=np.float64)
        self.heading = np.asarray(traj.heading, dtype=np.float64)
        # a robot is drawn where it takes part and its numbers are usable
        self.shown = (
            np.asarray(traj.active, dtype=bool)
            & np.isfinite(self.pos).all(-1)
            & np.isfinite(self.heading)
        )
        self.radius = np.asarray(traj.vehicle_radius, dtype=np.float64).tolist()
        self.obs, self.obs_radii = _obstacles(traj)
        self.center = np.stack([f["xc"], f["yc"]], axis=-1).astype(np.float64)  # [T, 2]
        self.levels = {
            "R_star": f["R_star"],
            "band_inner": f["R_star"] - f["dR_in"],
            "band_outer": f["R_star"] + f["dR_out"],
        }
        # (lat, lon) of the centre, each [T], and of the robots, each [T, n]
        self.latlon = None if to_latlon is None else (to_latlon(self.center), to_latlon(self.pos))

    def at(self, k: int) -> _Step:
        xc, yc = self.center[k].tolist()
        f = self.formation
        return _Step(
            k, np.flatnonzero(self.shown[k]).tolist(), self.pos[k].tolist(),
            self.heading[k].tolist(), xc, yc, float(f["phi"][k]), float(f["gamma"][k]),
        )  # fmt: skip

    def entities(self, sc: _Scene, s: _Step, stamp: Any) -> list[Any]:
        """The ``/scene`` entities of step ``s``: the ellipses, centre, robots, obstacles."""
        fm, k = sc.fm, s.k
        entities = []
        for name, level in self.levels.items():
            r = float(level[k])
            if r > 0.0 and math.isfinite(r) and math.isfinite(s.gamma) and s.gamma > 0.0:
                pts = ellipse_points(r, s.gamma, s.phi, (s.xc, s.yc))
                rgba = _R_STAR_COLOR if name == "R_star" else _BAND_COLOR
                entities.append(sc.entity(stamp, name, lines=[sc.loop(pts, rgba)]))
        sphere = fm.SpherePrimitive(
            pose=sc.pose(s.xc, s.yc, s.phi),
            size=fm.Vector3(x=CENTER_DIAMETER, y=CENTER_DIAMETER, z=CENTER_DIAMETER),
            color=sc.color(_CENTER_COLOR),
        )
        entities.append(sc.entity(stamp, "center", spheres=[sphere]))
        radius = self.radius
        for i in s.ids:
            x, y = s.xy[i]
            entities.append(
                sc.entity(
                    stamp,
                    f"robot{i}",
                    cylinders=[sc.cylinder(x, y, radius[i], _ROBOT_COLOR)],
                    arrows=[sc.arrow(x, y, s.yaw[i], radius[i])],
                )
            )
        for j, (ox, oy) in enumerate(self.obs[k].tolist()):
            if math.isfinite(ox) and math.isfinite(oy):
                cyl = sc.cylinder(ox, oy, self.obs_radii[j], _OBSTACLE_COLOR)
                entities.append(sc.entity(stamp, f"obstacle{j}", cylinders=[cyl]))
        return entities

    def fixes(self, sc: _Scene, s: _Step, stamp: Any) -> list[tuple[str, float, float]]:
        """``(frame, lat, lon)`` of step ``s``'s ``/gps`` fix (the centre) and then of its
        ``/gps/robots`` fixes (the robots drawn); none for a run without a GPS frame."""
        if self.latlon is None:
            return []
        (c_lat, c_lon), (r_lat, r_lon) = self.latlon
        k = s.k
        robots = [(f"robot{i}", float(r_lat[k, i]), float(r_lon[k, i])) for i in s.ids]
        return [("center", float(c_lat[k]), float(c_lon[k])), *robots]


def _write(
    sink: _Sink,
    traj: Trajectory,
    times: list[int],
    to_latlon: Callable[[FloatArray], tuple[FloatArray, FloatArray]] | None,
) -> None:
    import foxglove
    from foxglove.channels import (
        LocationFixChannel,
        PoseInFrameChannel,
        PosesInFrameChannel,
        SceneUpdateChannel,
    )

    sc = _Scene()
    fm = sc.fm
    run = _Run(traj, to_latlon)
    # a context of its own: no other logger's channels end up in the file, nor ours in theirs
    ctx = foxglove.Context()
    with foxglove.open_mcap(cast(BinaryIO, sink), context=ctx) as writer:
        meta = {k: str(traj.meta[k]) for k in _META_KEYS if traj.meta.get(k) is not None}
        writer.write_metadata("swarmband", meta)
        robots = PosesInFrameChannel("/robots", context=ctx)
        scene = SceneUpdateChannel("/scene", context=ctx)
        centre = PoseInFrameChannel("/center", context=ctx)
        gps = LocationFixChannel("/gps", context=ctx) if to_latlon else None
        gps_robots = LocationFixChannel("/gps/robots", context=ctx) if to_latlon else None

        for k in range(traj.n_steps):
            ns = times[k]
            stamp = fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)
            s = run.at(k)
            poses = [sc.pose(s.xy[i][0], s.xy[i][1], s.yaw[i]) for i in s.ids]
            robots.log(fm.PosesInFrame(timestamp=stamp, frame_id=FRAME, poses=poses), log_time=ns)
            centre.log(
                fm.PoseInFrame(timestamp=stamp, frame_id=FRAME, pose=sc.pose(s.xc, s.yc, s.phi)),
                log_time=ns,
            )
            # each update is a whole snapshot: a failed robot's body must not linger
            clear = fm.SceneEntityDeletion(timestamp=stamp, type=fm.SceneEntityDeletionType.All)
            update = fm.SceneUpdate(deletions=[clear], entities=run.entities(sc, s, stamp))
            scene.log(update, log_time=ns)
            if gps is not None and gps_robots is not None:
                for j, (frame, lat, lon) in enumerate(run.fixes(sc, s, stamp)):
                    fix = fm.LocationFix(
                        timestamp=stamp, frame_id=frame, latitude=lat, longitude=lon
                    )
                    (gps if j == 0 else gps_robots).log(fix, log_time=ns)
        for ch in (robots, scene, centre, gps, gps_robots):
            if ch is not None:
                ch.close()
