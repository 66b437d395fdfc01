"""A sweep's summary (``summary.json``, ``summary.md``) and its distribution figure.

Per grid cell: the runs finished, the failures, and for each metric its mean and its worst
value over the seeds. "Worst" follows what each metric measures: the lowest band fraction
and separation, the highest time to band, contact count, spacing_cv and centre lag;
``front_fraction`` has no worst (arcs aim for 1, ellipses for 0.5), so its range is given.
A metric that is undefined for a run (NaN: ``time_to_band`` when the swarm never settled,
and the metrics measured after it) is counted, not averaged; a ``time_to_band`` that is
undefined in any run makes the cell's worst ``never``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from swarmband.metrics import METRIC_NAMES
from swarmband.sweep.spec import Cell, SweepSpec, seeds_text, value_text
from swarmband.sweep.store import _jsonable, write_atomic

SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"
FIGURES = "figures"
DISTRIBUTIONS = "distributions.png"
#: Resolution of the sweep's PNGs.
DPI = 120

#: How each metric's worst value is taken over a cell's runs: "min", "max" or None.
WORST: dict[str, str | None] = {
    "band_fraction_final": "min",
    "time_to_band": "max",
    "min_separation": "min",
    "min_separation_all": "min",
    "collisions": "max",
    "spacing_cv": "max",
    "front_fraction": None,
    "center_lag": "max",
    "time_to_band_all": "max",
    "arc_gap_ratio": "max",
    "arc_coverage": None,
    "respread_time": "max",
}
#: The metric whose worst seed a cell's snapshots show.
WORST_BY = "spacing_cv"


def _stats(values: np.ndarray, seeds: np.ndarray, metric: str) -> dict[str, Any]:
    finite = np.isfinite(values)
    out: dict[str, Any] = {"mean": None, "min": None, "max": None, "worst": None,
                           "worst_seed": None, "undefined": int((~finite).sum())}  # fmt: skip
    if finite.any():
        v = values[finite]
        out.update(mean=float(v.mean()), min=float(v.min()), max=float(v.max()))
    how = WORST.get(metric)
    if how is None or values.size == 0:
        return out
    if metric == "time_to_band" and not finite.all():  # never settled: the worst there is
        out["worst_seed"] = int(seeds[~finite][0])
        return out
    if finite.any():
        idx = np.flatnonzero(finite)
        k = idx[int(np.argmin(values[idx]) if how == "min" else np.argmax(values[idx]))]
        out.update(worst=float(values[k]), worst_seed=int(seeds[k]))
    return out


def worst_seed(df: pd.DataFrame) -> int | None:
    """The seed of a cell's worst run by :data:`WORST_BY` (highest; undefined counts as
    worst), among its successful runs; None when it has none."""
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return None
    v = ok[WORST_BY].to_numpy(dtype=np.float64)
    nan = ~np.isfinite(v)
    if nan.any():
        return int(ok["seed"].to_numpy()[np.flatnonzero(nan)[0]])
    return int(ok["seed"].to_numpy()[int(np.argmax(v))])


def summarise(spec: SweepSpec, df: pd.DataFrame, *, complete: bool) -> dict[str, Any]:
    """``summary.json``'s content, from the runs' table (:func:`.store.build_table`)."""
    cells = []
    for cell in spec.cells():
        sub = df[df["cell"] == cell.name]
        ok = sub[sub["status"] == "ok"]
        seeds = ok["seed"].to_numpy()
        errors = sorted(set(sub.loc[sub["status"] == "error", "error"].dropna()))
        cells.append({
            "cell": cell.name,
            "values": cell.values,
            "runs": len(sub),
            "failures": int((sub["status"] == "error").sum()),
            "missing": len(spec.seeds) - len(sub),
            "worst_seed": worst_seed(sub),
            "metrics": {
                m: _stats(ok[m].to_numpy(dtype=np.float64), seeds, m) for m in METRIC_NAMES
            },
            "errors": errors[:5],
        })  # fmt: skip
    total = len(spec.cells()) * len(spec.seeds)
    return {
        "scenario": spec.scenario,
        "grid": spec.grid,
        "seeds": seeds_text(spec.seeds),
        "overrides": spec.overrides,
        "complete": complete,
        "runs": total,
        "finished": len(df),
        "failed": int((df["status"] == "error").sum()),
        "missing": total - len(df),
        "worst_by": WORST_BY,
        "cells": cells,
    }


def _num(x: float | None, metric: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    if metric == "collisions":
        return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"
    return f"{x:.3g}"


def _cell_metric(s: dict[str, Any], metric: str) -> str:
    mean = _num(s["mean"])
    if WORST.get(metric) is None:
        return f"{mean} ({_num(s['min'])}..{_num(s['max'])})"
    if metric == "time_to_band" and s["undefined"]:
        return f"{mean} / never ({s['undefined']})"
    return f"{mean} / {_num(s['worst'], metric)}"


def summary_markdown(summary: dict[str, Any]) -> str:
    """``summary.md``: the sweep and one table row per cell, each metric as mean / worst."""
    lines = [
        f"# Sweep of {Path(summary['scenario']).name}",
        "",
        f"- scenario: `{summary['scenario']}`",
        f"- seeds: {summary['seeds']}",
        "- --set: " + (", ".join(f"`{k}={value_text(v)}`" for k, v in summary["overrides"].items())
                       or "(none)"),
        f"- runs: {summary['finished']} of {summary['runs']} finished, {summary['failed']} failed"
        + ("" if summary["complete"] else " (incomplete: run the same command to finish)"),
        "",
        "Each metric: mean over the cell's successful runs / its worst (front_fraction: mean "
        "(min..max); time_to_band: `never (k)` when k runs never settled). Worst seed: the "
        f"highest {summary['worst_by']}, drawn in figures/worst-<cell>.png.",
        "",
    ]
    head = ["cell", "runs", "failed", "worst seed", *METRIC_NAMES]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for c in summary["cells"]:
        label = ", ".join(f"{k}={value_text(v)}" for k, v in c["values"].items()) or "(no grid)"
        ws = "" if c["worst_seed"] is None else str(c["worst_seed"])
        row = [label.replace("|", "\\|"), str(c["runs"]), str(c["failures"]), ws]
        row += [_cell_metric(c["metrics"][m], m) for m in METRIC_NAMES]
        lines.append("| " + " | ".join(row) + " |")
    errs = [(c, e) for c in summary["cells"] for e in c["errors"]]
    if errs:
        lines += ["", "## Errors", ""]
        lines += [f"- {c['cell']}: {e}" for c, e in errs]
    return "\n".join(lines) + "\n"


def write_summary(out: Path, summary: dict[str, Any]) -> list[Path]:
    """Write ``summary.json`` and ``summary.md`` (each whole)."""
    pj, pm = out / SUMMARY_JSON, out / SUMMARY_MD
    text = json.dumps(_jsonable(summary), allow_nan=False, indent=1) + "\n"
    write_atomic(pj, text.encode())
    write_atomic(pm, summary_markdown(summary).encode())
    return [pj, pm]


def distributions_figure(spec: SweepSpec, df: pd.DataFrame) -> Any:
    """spacing_cv and time_to_band over the seeds, one row per cell (box and points; the
    runs that never settled are counted beside the time-to-band row)."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    # Matplotlib 3.10 renamed boxplot's vert=False (deprecated from 3.11).
    major, minor = (int(x) for x in matplotlib.__version__.split(".")[:2])
    sideways = {"orientation": "horizontal"} if (major, minor) >= (3, 10) else {"vert": False}

    cells: list[Cell] = spec.cells()
    height = min(2.0 + 0.4 * len(cells), 60.0)
    fig = Figure(figsize=(10.0, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    rng = np.random.default_rng(0)  # jitter of the points only
    labels = [c.label for c in cells]
    for j, metric in enumerate(("spacing_cv", "time_to_band")):
        ax = fig.add_subplot(1, 2, j + 1)
        for i, cell in enumerate(cells):
            v = df.loc[(df["cell"] == cell.name) & (df["status"] == "ok"), metric]
            v = v.to_numpy(dtype=np.float64)
            finite = v[np.isfinite(v)]
            if finite.size:
                ax.boxplot([finite], positions=[i], widths=0.5, showfliers=False, **sideways)
                ax.plot(finite, i + rng.uniform(-0.15, 0.15, finite.size), ".", ms=3,
                        alpha=0.6, color="tab:blue")  # fmt: skip
            never = int((~np.isfinite(v)).sum())
            if never:
                what = "never" if metric == "time_to_band" else "n/a"
                ax.annotate(f"{what}: {never}", (1.0, i), xycoords=("axes fraction", "data"),
                            ha="right", va="center", fontsize="small", color="tab:red")  # fmt: skip
        ax.set_yticks(range(len(cells)))
        ax.set_yticklabels(labels if j == 0 else [""] * len(cells), fontsize="small")
        ax.set_ylim(len(cells) - 0.5, -0.5)
        ax.set_xlabel("spacing_cv" if metric == "spacing_cv" else "time_to_band (s)")
        ax.grid(True, axis="x", lw=0.4, alpha=0.4)
    fig.suptitle(f"{Path(spec.scenario).name}: {len(spec.seeds)} seeds per cell")
    return fig
