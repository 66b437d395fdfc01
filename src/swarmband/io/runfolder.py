"""The run folder: what ``swarmband run`` writes and ``swarmband plot`` reads.

- ``scenario.toml``: the fully resolved scenario.
- ``trajectory.parquet``: one row per recorded step and robot: t, robot, x, y, heading,
  speed, active; the local frame (UTM zone and origin) in the Parquet metadata.
- ``formation.parquet``: one row per recorded step: t, xc, yc, phi, R_star, gamma, dR_in,
  dR_out, dR_avoid, n_active (and obs{j}_x, obs{j}_y for convoy vehicles; with several
  surfaces the columns are their template's, and dR_avoid_s{k} each surface's dR_avoid).
- ``metrics.json``: the metrics (top-level keys, their stable names), the package
  version, seed, status ("complete", "interrupted", "failed": a part of the run that
  failed, named in the log, e.g. a swarm's recorder, or "degraded": a swarm that lost agents
  or missed more than 10 % of its control steps, why in the log) and the run's log.
- ``figures/``: PNG figures and a GIF.

How a folder is written so that it is never half-written: :mod:`swarmband.io.staging`.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from swarmband.errors import InvalidInput
from swarmband.formations import Surfaces
from swarmband.metrics import surface_metrics
from swarmband.sim import FORMATION_COLUMNS, Trajectory
from swarmband.sim.trajectory import SURFACE_AVOID_PREFIX

SCENARIO_FILE = "scenario.toml"
TRAJECTORY_FILE = "trajectory.parquet"
FORMATION_FILE = "formation.parquet"
METRICS_FILE = "metrics.json"
FIGURES = "figures"
INCOMPLETE_FILE = "INCOMPLETE"  # present while a folder is being written
#: The files every run folder holds.
DATA_FILES = (SCENARIO_FILE, TRAJECTORY_FILE, FORMATION_FILE, METRICS_FILE)

_META_KEYS = ("utm_epsg", "utm_zone", "origin_easting", "origin_northing", "scenario", "source")


class RunFolderError(InvalidInput):
    """A folder that is not a readable run folder."""


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _atomic_write(path: Path, write: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def trajectory_columns(traj: Trajectory) -> dict[str, np.ndarray[Any, Any]]:
    """The columns of trajectory.parquet, long format: one row per (recorded step, robot)."""
    T, n = traj.n_steps, traj.n_robots
    return {
        "t": np.repeat(traj.t, n),
        "robot": np.tile(np.arange(n, dtype=np.int32), T),
        "x": traj.pos[..., 0].ravel(),
        "y": traj.pos[..., 1].ravel(),
        "heading": traj.heading.ravel(),
        "speed": traj.speed.ravel(),
        "active": traj.active.ravel(),
    }


_ARROW_TYPES = {
    np.dtype(np.float64): pa.float64(),
    np.dtype(np.float32): pa.float32(),
    np.dtype(np.int64): pa.int64(),
    np.dtype(np.int32): pa.int32(),
}


def _arrow_column(a: np.ndarray[Any, Any]) -> pa.Array:
    """One numeric or boolean column as an Arrow array, without a copy of the numbers.

    (``pa.array`` would do the same, but it imports pandas, where installed, to check what
    its input is: one to two seconds of every run's writing.) NaN stays NaN, as there.
    """
    a = np.ascontiguousarray(a).reshape(-1)
    if a.dtype == np.bool_:
        bits = np.packbits(a, bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), a.size, [None, pa.py_buffer(bits)])
    return pa.Array.from_buffers(_ARROW_TYPES[a.dtype], a.size, [None, pa.py_buffer(a)])


def arrow_table(columns: dict[str, np.ndarray[Any, Any]]) -> pa.Table:
    """The columns (each ``[rows]``: float64/32, int64/32 or bool) as an Arrow table."""
    return pa.Table.from_arrays([_arrow_column(v) for v in columns.values()],
                                names=list(columns))


def write_trajectory(path: Path, traj: Trajectory) -> None:
    """trajectory.parquet: long format, one row per (recorded step, robot)."""
    table = arrow_table(trajectory_columns(traj))
    meta = {k: str(traj.meta[k]) for k in _META_KEYS if k in traj.meta}
    meta["vehicle_radius"] = json.dumps(np.asarray(traj.vehicle_radius).tolist())
    if "obstacle_radii" in traj.meta:
        meta["obstacle_radii"] = json.dumps([float(r) for r in traj.meta["obstacle_radii"]])
    if "surfaces" in traj.meta:  # several surfaces (5): which robot followed which
        meta["surfaces"] = str(traj.meta["surfaces"])
    table = table.replace_schema_metadata({f"swarmband.{k}": v for k, v in meta.items()})
    _atomic_write(path, lambda p: pq.write_table(table, p))


def write_formation(path: Path, traj: Trajectory) -> None:
    """formation.parquet: one row per recorded step."""
    cols: dict[str, Any] = {"t": traj.t}
    for k in FORMATION_COLUMNS:
        cols[k] = traj.formation[k].astype(np.int32) if k == "n_active" else traj.formation[k]
    for k, v in traj.formation.items():  # several surfaces, (5): each one's dR_avoid
        if k.startswith(SURFACE_AVOID_PREFIX):
            cols[k] = v
    obs = traj.obstacles
    if obs.ndim == 3 and obs.shape[1] and obs.shape[0] == traj.n_steps:
        for j in range(obs.shape[1]):
            cols[f"obs{j}_x"] = obs[:, j, 0]
            cols[f"obs{j}_y"] = obs[:, j, 1]
    _atomic_write(path, lambda p: pq.write_table(arrow_table(cols), p))


def write_data(folder: str | Path, traj: Trajectory, scenario_toml: str) -> Path:
    """Write a run folder's data: scenario.toml, trajectory.parquet, formation.parquet (and
    create ``figures/``). Each file is written whole under a temporary name, then renamed."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    (out / FIGURES).mkdir(exist_ok=True)
    _atomic_write(out / SCENARIO_FILE, lambda p: p.write_text(scenario_toml, encoding="utf-8"))
    write_trajectory(out / TRAJECTORY_FILE, traj)
    write_formation(out / FORMATION_FILE, traj)
    return out


def write_metrics(
    folder: str | Path,
    traj: Trajectory,
    metrics: dict[str, Any],
    version: str,
    *,
    interrupted: bool | None = None,
    log: list[str] | None = None,
) -> Path:
    """Write metrics.json: the metrics, status, version, seed and the run's log.

    Args:
        interrupted: the status to write; None takes the trajectory's (``meta["interrupted"]``).
        log: the log lines; None takes the trajectory's.
    """
    if interrupted is None:
        interrupted = bool(traj.meta.get("interrupted"))
    status = "interrupted" if interrupted else "complete"
    if status == "complete" and traj.meta.get("degraded"):  # a swarm's lost agents, in the log
        status = "degraded"
    if traj.meta.get("failed"):  # what failed is in the log
        status = "failed"
    doc = {
        **metrics,
        "status": status,
        "version": version,
        "seed": traj.meta.get("seed"),
        "scenario": traj.meta.get("scenario"),
        "duration_simulated": float(traj.t[-1]) if traj.n_steps else 0.0,
        "log": list(traj.meta.get("log", []) if log is None else log),
    }
    if traj.n_steps and traj.surfaces() is not None:  # each surface measured on its own (5)
        doc["surfaces"] = surface_metrics(traj)
    text = json.dumps(_json_safe(doc), indent=2)
    path = Path(folder) / METRICS_FILE
    _atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))
    return path


def write_run(
    folder: str | Path, traj: Trajectory, scenario_toml: str, metrics: dict[str, Any], version: str
) -> Path:
    """Write a run folder's data and metrics.json, in place (figures are drawn separately into
    ``folder/figures``). The command line writes through :mod:`swarmband.io.staging`
    instead, so that no half-written folder is ever at ``folder``."""
    write_data(folder, traj, scenario_toml)
    write_metrics(folder, traj, metrics, version)
    return Path(folder)


def read_metrics(folder: str | Path) -> dict[str, Any]:
    """metrics.json of a run folder.

    Raises:
        RunFolderError: it is missing, unreadable, not JSON or not a JSON object.
    """
    p = Path(folder) / METRICS_FILE
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunFolderError(f"{folder}: not a run folder (no {METRICS_FILE})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise RunFolderError(f"{p}: cannot read it ({type(e).__name__})") from None
    except json.JSONDecodeError as e:
        raise RunFolderError(f"{p}: malformed JSON ({e.msg}, line {e.lineno})") from None
    if not isinstance(doc, dict):
        raise RunFolderError(f"{p}: malformed: must hold a JSON object")
    return doc


def _read_table(path: Path, columns: tuple[str, ...]) -> pa.Table:
    """A Parquet table with the given columns, or a RunFolderError naming the file."""
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as e:
        raise RunFolderError(f"{path}: unreadable Parquet ({_one_line(str(e))})") from None
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise RunFolderError(f"{path}: malformed: no column {missing[0]!r}")
    return table


def _one_line(text: str) -> str:
    return " ".join(text.split())


def read_run(folder: str | Path) -> Trajectory:
    """Read a run folder back into a Trajectory (meta holds the Parquet metadata and the log).

    Raises:
        RunFolderError: the folder is incomplete, a file is missing, unreadable or malformed;
            the message names the file.
    """
    d = Path(folder)
    _check_run_folder(d)
    tt = _read_table(d / TRAJECTORY_FILE, ("t", "robot", "x", "y", "heading", "speed", "active"))
    ft = _read_table(d / FORMATION_FILE, ("t", *FORMATION_COLUMNS))
    t = ft.column("t").to_numpy()
    T = t.shape[0]
    robot = tt.column("robot").to_numpy()
    n = int(robot.max()) + 1 if robot.size else 0
    if tt.num_rows != T * n or (robot.size and int(robot.min()) < 0):
        raise RunFolderError(
            f"{d / TRAJECTORY_FILE}: malformed: {tt.num_rows} rows, must be one per recorded "
            f"step ({T} in {FORMATION_FILE}) and robot ({n})"
        )

    def grid(name: str) -> np.ndarray[Any, Any]:
        g: np.ndarray[Any, Any] = tt.column(name).to_numpy(zero_copy_only=False).reshape(T, n)
        return g

    meta, vr = _read_meta(tt, n, d / TRAJECTORY_FILE)
    form = {
        k: ft.column(k).to_numpy().astype(np.float64)
        for k in (*FORMATION_COLUMNS, *(c for c in ft.column_names
                                        if c.startswith(SURFACE_AVOID_PREFIX)))
    }  # fmt: skip
    obs = _obstacle_tracks(ft, T)
    m = read_metrics(d)
    log = m.get("log", [])
    meta.update(
        log=log if isinstance(log, list) else [],
        interrupted=m.get("status") == "interrupted",
        seed=m.get("seed"),
    )
    return Trajectory(
        t=t,
        pos=np.stack([grid("x"), grid("y")], axis=-1),
        heading=grid("heading"),
        speed=grid("speed"),
        active=grid("active").astype(bool),
        formation=form,
        vehicle_radius=vr,
        obstacles=obs,
        meta=meta,
    )


def _check_run_folder(d: Path) -> None:
    """Raise RunFolderError unless ``d`` is a run folder written whole, with its two tables."""
    if not d.is_dir():
        raise RunFolderError(f"{d}: no such run folder")
    if (d / INCOMPLETE_FILE).exists():
        raise RunFolderError(
            f"{d}: incomplete run folder (its run stopped before the folder was written whole)"
        )
    missing = [f for f in (TRAJECTORY_FILE, FORMATION_FILE) if not (d / f).is_file()]
    if missing:
        raise RunFolderError(f"{d}: not a run folder (no {missing[0]})")


def _read_meta(
    tt: pa.Table, n: int, path: Path
) -> tuple[dict[str, Any], np.ndarray[Any, np.dtype[np.float64]]]:
    """The run's meta from the metadata of trajectory.parquet (``path``, of ``n`` robots),
    ``swarmband.`` dropped from the keys, and its vehicle radii ``[n]`` (0.3 m where none
    are recorded); obstacle_radii parsed, surfaces checked against ``n``."""
    raw_meta = {k.decode(): v.decode() for k, v in (tt.schema.metadata or {}).items()}
    meta: dict[str, Any] = {k.removeprefix("swarmband."): v for k, v in raw_meta.items()}
    try:
        vr = np.asarray(
            json.loads(meta.pop("vehicle_radius", "[]")) or [0.3] * n, dtype=np.float64
        ).reshape(-1)
    except (ValueError, TypeError):
        raise RunFolderError(f"{path}: malformed metadata swarmband.vehicle_radius") from None
    if "obstacle_radii" in meta:
        try:
            meta["obstacle_radii"] = [float(r) for r in json.loads(meta["obstacle_radii"])]
        except (ValueError, TypeError):
            raise RunFolderError(f"{path}: malformed metadata swarmband.obstacle_radii") from None
    if "surfaces" in meta:
        try:
            surfaces = Surfaces.from_json(meta["surfaces"])
        except ValueError as err:
            raise RunFolderError(
                f"{path}: malformed metadata swarmband.surfaces ({err})"
            ) from None
        if surfaces.n != n:
            raise RunFolderError(
                f"{path}: metadata swarmband.surfaces places {surfaces.n} "
                f"robots, the trajectory has {n}"
            )
    return meta, vr


def _obstacle_tracks(ft: pa.Table, T: int) -> np.ndarray[Any, np.dtype[np.float64]]:
    """``[T, k, 2]`` obstacle positions from formation.parquet's ``obs{j}_x``, ``obs{j}_y``."""
    k_obs = sum(1 for name in ft.column_names if name.startswith("obs") and name.endswith("_x"))
    obs = np.zeros((T, k_obs, 2))
    for j in range(k_obs):
        obs[:, j, 0] = ft.column(f"obs{j}_x").to_numpy()
        obs[:, j, 1] = ft.column(f"obs{j}_y").to_numpy()
    return obs
