"""The run folder of DESIGN.md: what ``swarmband run`` writes and ``swarmband plot`` reads.

- ``scenario.toml``: the fully resolved scenario.
- ``trajectory.parquet``: one row per recorded step and robot: t, robot, x, y, heading,
  speed, active; the local frame (UTM zone and origin) in the Parquet metadata.
- ``formation.parquet``: one row per recorded step: t, xc, yc, phi, R_star, gamma, dR_in,
  dR_out, dR_avoid, n_active (and obs{j}_x, obs{j}_y for convoy vehicles).
- ``metrics.json``: the metrics (top-level keys, DESIGN.md's stable names), the package
  version, seed, status ("complete" or "interrupted") and the run's log.
- ``figures/``: PNG figures and a GIF.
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

from swarmband.sim import FORMATION_COLUMNS, Trajectory

SCENARIO_FILE = "scenario.toml"
TRAJECTORY_FILE = "trajectory.parquet"
FORMATION_FILE = "formation.parquet"
METRICS_FILE = "metrics.json"
FIGURES = "figures"

_META_KEYS = ("utm_epsg", "utm_zone", "origin_easting", "origin_northing", "scenario", "source")


class RunFolderError(ValueError):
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


def write_trajectory(path: Path, traj: Trajectory) -> None:
    """trajectory.parquet: long format, one row per (recorded step, robot)."""
    T, n = traj.n_steps, traj.n_robots
    table = pa.table(
        {
            "t": np.repeat(traj.t, n),
            "robot": np.tile(np.arange(n, dtype=np.int32), T),
            "x": traj.pos[..., 0].ravel(),
            "y": traj.pos[..., 1].ravel(),
            "heading": traj.heading.ravel(),
            "speed": traj.speed.ravel(),
            "active": traj.active.ravel(),
        }
    )
    meta = {k: str(traj.meta[k]) for k in _META_KEYS if k in traj.meta}
    meta["vehicle_radius"] = json.dumps(np.asarray(traj.vehicle_radius).tolist())
    table = table.replace_schema_metadata({f"swarmband.{k}": v for k, v in meta.items()})
    _atomic_write(path, lambda p: pq.write_table(table, p))


def write_formation(path: Path, traj: Trajectory) -> None:
    """formation.parquet: one row per recorded step."""
    cols: dict[str, Any] = {"t": traj.t}
    for k in FORMATION_COLUMNS:
        cols[k] = traj.formation[k].astype(np.int32) if k == "n_active" else traj.formation[k]
    obs = traj.obstacles
    if obs.ndim == 3 and obs.shape[1] and obs.shape[0] == traj.n_steps:
        for j in range(obs.shape[1]):
            cols[f"obs{j}_x"] = obs[:, j, 0]
            cols[f"obs{j}_y"] = obs[:, j, 1]
    _atomic_write(path, lambda p: pq.write_table(pa.table(cols), p))


def write_run(
    folder: str | Path, traj: Trajectory, scenario_toml: str, metrics: dict[str, Any], version: str
) -> Path:
    """Write a run folder (figures are drawn separately into ``folder/figures``).

    The data files are written first, each atomically, so an interrupted run still leaves a
    readable folder.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    (out / FIGURES).mkdir(exist_ok=True)
    _atomic_write(out / SCENARIO_FILE, lambda p: p.write_text(scenario_toml, encoding="utf-8"))
    write_trajectory(out / TRAJECTORY_FILE, traj)
    write_formation(out / FORMATION_FILE, traj)
    doc = {
        **metrics,
        "status": "interrupted" if traj.meta.get("interrupted") else "complete",
        "version": version,
        "seed": traj.meta.get("seed"),
        "scenario": traj.meta.get("scenario"),
        "duration_simulated": float(traj.t[-1]) if traj.n_steps else 0.0,
        "log": list(traj.meta.get("log", [])),
    }
    text = json.dumps(_json_safe(doc), indent=2)
    _atomic_write(out / METRICS_FILE, lambda p: p.write_text(text + "\n", encoding="utf-8"))
    return out


def read_metrics(folder: str | Path) -> dict[str, Any]:
    p = Path(folder) / METRICS_FILE
    try:
        return dict(json.loads(p.read_text(encoding="utf-8")))
    except FileNotFoundError:
        raise RunFolderError(f"{folder}: not a run folder (no {METRICS_FILE})") from None
    except json.JSONDecodeError as e:
        raise RunFolderError(f"{p}: malformed JSON ({e.msg})") from None


def read_run(folder: str | Path) -> Trajectory:
    """Read a run folder back into a Trajectory (meta holds the Parquet metadata and the log).

    Raises:
        RunFolderError: a file is missing or unreadable.
    """
    d = Path(folder)
    if not d.is_dir():
        raise RunFolderError(f"{d}: no such run folder")
    missing = [f for f in (TRAJECTORY_FILE, FORMATION_FILE) if not (d / f).is_file()]
    if missing:
        raise RunFolderError(f"{d}: not a run folder (no {missing[0]})")
    try:
        tt = pq.read_table(d / TRAJECTORY_FILE)
        ft = pq.read_table(d / FORMATION_FILE)
    except (pa.ArrowInvalid, OSError) as e:
        raise RunFolderError(f"{d}: unreadable Parquet ({e})") from None
    t = ft.column("t").to_numpy()
    T = t.shape[0]
    robot = tt.column("robot").to_numpy()
    n = int(robot.max()) + 1 if robot.size else 0

    def grid(name: str) -> np.ndarray[Any, Any]:
        g: np.ndarray[Any, Any] = tt.column(name).to_numpy(zero_copy_only=False).reshape(T, n)
        return g

    raw_meta = {k.decode(): v.decode() for k, v in (tt.schema.metadata or {}).items()}
    meta: dict[str, Any] = {k.removeprefix("swarmband."): v for k, v in raw_meta.items()}
    vr = np.asarray(json.loads(meta.pop("vehicle_radius", "[]")) or [0.3] * n, dtype=np.float64)
    form = {k: ft.column(k).to_numpy().astype(np.float64) for k in FORMATION_COLUMNS}
    k_obs = sum(1 for name in ft.column_names if name.startswith("obs") and name.endswith("_x"))
    obs = np.zeros((T, k_obs, 2))
    for j in range(k_obs):
        obs[:, j, 0] = ft.column(f"obs{j}_x").to_numpy()
        obs[:, j, 1] = ft.column(f"obs{j}_y").to_numpy()
    try:
        m = read_metrics(d)
        meta.update(
            log=m.get("log", []), interrupted=m.get("status") == "interrupted", seed=m.get("seed")
        )
    except RunFolderError:
        pass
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
