"""A sweep's results on disk: one part file per finished run, merged into ``runs.parquet``.

Each run's record is written as it arrives, to ``parts/<run>.json`` (written beside and
renamed, so a part is whole or absent): a sweep stopped at any point keeps every run it
finished, and the next call with the same folder reads them back and runs only the rest.
``runs.parquet`` is made from the parts (one row per run, in the grid's order).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from swarmband.io.modes import as_new_file
from swarmband.metrics import METRIC_NAMES
from swarmband.sweep.spec import Run, SweepSpec

PARTS = "parts"
RUNS_FILE = "runs.parquet"
#: Metrics that are counts (int64 columns); the rest are float64 (NaN where undefined).
INT_METRICS = frozenset({"collisions"})


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole: into a sibling temporary file, then renamed."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        as_new_file(fd)  # mkstemp's 0600 -> the umask's mode, as every file swarmband writes
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _jsonable(x: Any) -> Any:
    """NaN and infinities as None (JSON has no NaN)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def write_part(out: Path, run: Run, record: dict[str, Any]) -> None:
    """Keep one finished run's record (``status``, ``error``, ``metrics``, ``elapsed_s``)."""
    body = {
        "run": run.name,
        "cell": run.cell.index,
        "seed": run.seed,
        "values": run.cell.values,
        "status": record["status"],
        "error": record.get("error"),
        "elapsed_s": record.get("elapsed_s"),
        "metrics": {k: record.get("metrics", {}).get(k) for k in METRIC_NAMES},
    }
    text = json.dumps(_jsonable(body), allow_nan=False, indent=1) + "\n"
    write_atomic(out / PARTS / f"{run.name}.json", text.encode())


def read_parts(out: Path, spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """The records of the runs already finished, by run name. A part that cannot be read
    (or names a run the sweep does not have) is ignored: that run is run again."""
    folder = out / PARTS
    if not folder.is_dir():
        return {}
    names = {r.name for r in spec.runs()}
    done: dict[str, dict[str, Any]] = {}
    for p in folder.glob("*.json"):
        if p.stem not in names:
            continue
        try:
            body = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(body, dict) and body.get("status") in ("ok", "error"):
            done[p.stem] = body
    return done


def _metric(v: Any) -> float:
    return math.nan if v is None else float(v)


def _column(values: list[Any]) -> pa.Array:
    """A grid key's column: its values' own Arrow type (ints and floats together as
    float64), else their TOML text."""
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if numbers and any(isinstance(v, float) for v in values):
        return pa.array([float(v) for v in values], pa.float64())
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        from swarmband.sweep.spec import value_text

        return pa.array([value_text(v) for v in values], pa.string())


def build_table(spec: SweepSpec, done: dict[str, dict[str, Any]]) -> pa.Table:
    """``runs.parquet``'s table: one row per finished run, in the grid's order.

    Columns: each grid key (named by the key), ``seed``, every metric of
    :data:`swarmband.metrics.METRIC_NAMES` (``collisions`` int64, null for failed runs; the
    others float64, NaN where undefined or failed), ``status`` (``ok``/``error``),
    ``error`` (the one-line message, null when ok), ``cell`` (the cell's name) and
    ``elapsed_s`` (seconds the run took on its worker).
    """
    rows = [(r, done[r.name]) for r in spec.runs() if r.name in done]
    cols: dict[str, pa.Array] = {}
    for key in spec.grid:
        cols[key] = _column([r.cell.values[key] for r, _ in rows])
    cols["seed"] = pa.array([r.seed for r, _ in rows], pa.int64())
    for m in METRIC_NAMES:
        vals = [b.get("metrics", {}).get(m) for _, b in rows]
        if m in INT_METRICS:
            cols[m] = pa.array([None if v is None else int(v) for v in vals], pa.int64())
        else:
            cols[m] = pa.array([_metric(v) for v in vals], pa.float64())
    cols["status"] = pa.array([str(b["status"]) for _, b in rows], pa.string())
    cols["error"] = pa.array([b.get("error") for _, b in rows], pa.string())
    cols["cell"] = pa.array([r.cell.name for r, _ in rows], pa.string())
    cols["elapsed_s"] = pa.array([_metric(b.get("elapsed_s")) for _, b in rows], pa.float64())
    table = pa.table(cols)
    meta = {b"swarmband.sweep": spec.to_toml().encode()}
    return table.replace_schema_metadata(meta)


def write_table(out: Path, table: pa.Table) -> Path:
    """Write ``runs.parquet`` whole (beside, then renamed)."""
    path = out / RUNS_FILE
    fd, tmp = tempfile.mkstemp(prefix=f".{RUNS_FILE}.", dir=out)
    try:
        as_new_file(fd)  # mkstemp's 0600 -> the umask's mode, as every file swarmband writes
        os.close(fd)
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
