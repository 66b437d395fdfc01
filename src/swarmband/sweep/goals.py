"""Which goals hold per grid cell: ``summary.json``'s ``goals`` and ``summary.md``'s table.

A goal (``--goal spacing_cv<=0.05``, :class:`~swarmband.sweep.spec.Goal`) *holds* for a cell
when every successful run of the cell meets it; an undefined value (NaN: ``time_to_band``
when the swarm never settled) does not meet it. A cell with a failed or a missing run decides
no goal: its ``holds`` is None ("incomplete"), though how many of its successful runs meet
each goal is still counted. Per cell, ``summary.json`` gets

- ``goals``: ``{expr: {"holds": true | false | null, "met": k, "runs": n}}``, ``n`` the
  cell's successful runs and ``k`` those that meet the goal;
- ``all_hold``: true when every goal holds, false when one does not, null when the cell is
  incomplete or the sweep has no goals;

and the summary a top-level ``goals``, the goals' expressions. ``summary.md`` gets a table,
a column per goal (``yes (100/100)``, ``no (93/100)``, ``incomplete``), and under it the
cells where a goal is missed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from swarmband.sweep import report
from swarmband.sweep.spec import Goal, SweepSpec, value_text
from swarmband.sweep.store import _jsonable, write_atomic


def meets(goal: Goal, values: np.ndarray) -> np.ndarray:
    """Which of ``values`` (one per run) meet ``goal``; NaN never does."""
    v = np.asarray(values, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        if goal.op == "<=":
            out = v <= goal.value
        elif goal.op == ">=":
            out = v >= goal.value
        else:
            out = v == goal.value
    return np.asarray(out & ~np.isnan(v), dtype=bool)


def judge_cell(goals: tuple[Goal, ...], sub: pd.DataFrame, n_seeds: int) -> dict[str, Any]:
    """One cell's goals, from its rows of ``runs.parquet`` (``sub``) and the sweep's number
    of seeds: ``{"goals": {expr: {"holds", "met", "runs"}}, "all_hold": ...}``."""
    ok = sub[sub["status"] == "ok"]
    failed = int((sub["status"] == "error").sum())
    complete = failed == 0 and len(sub) >= n_seeds and len(ok) > 0
    out: dict[str, dict[str, Any]] = {}
    for g in goals:
        if g.metric in ok.columns:
            v = ok[g.metric].to_numpy(dtype=np.float64, na_value=np.nan)
        else:  # a metric the runs did not record: undefined in each
            v = np.full(len(ok), np.nan)
        met = int(meets(g, v).sum())
        out[g.expr] = {"holds": (met == len(ok)) if complete else None, "met": met,
                       "runs": len(ok)}  # fmt: skip
    holds = [d["holds"] for d in out.values()]
    all_hold: bool | None
    if not goals or not complete:
        all_hold = None
    else:
        all_hold = all(holds)
    return {"goals": out, "all_hold": all_hold}


def add_goals(summary: dict[str, Any], spec: SweepSpec, df: pd.DataFrame) -> dict[str, Any]:
    """``summary`` (:func:`.report.summarise`'s, of the same ``spec`` and ``df``) with the
    goals: the top-level ``goals`` and each cell's ``goals`` and ``all_hold``."""
    out: dict[str, Any] = {}
    for k, v in summary.items():
        out[k] = v
        if k == "overrides":
            out["goals"] = [g.expr for g in spec.goals]
    out.setdefault("goals", [g.expr for g in spec.goals])
    by_name = {c["cell"]: c for c in out["cells"]}
    for cell in spec.cells():
        entry = by_name.get(cell.name)
        if entry is not None:
            entry.update(judge_cell(spec.goals, df[df["cell"] == cell.name], len(spec.seeds)))
    return out


def _label(cell: dict[str, Any]) -> str:
    text = ", ".join(f"{k}={value_text(v)}" for k, v in cell["values"].items())
    return text or "(no grid)"


def goal_text(g: dict[str, Any]) -> str:
    """One cell's result for one goal: ``yes (100/100)``, ``no (93/100)`` or ``incomplete``."""
    if g["holds"] is None:
        return "incomplete"
    return f"{'yes' if g['holds'] else 'no'} ({g['met']}/{g['runs']})"


def goals_markdown(summary: dict[str, Any]) -> str:
    """``summary.md``'s section on the goals (empty when the sweep has none)."""
    exprs: list[str] = summary.get("goals", [])
    if not exprs:
        return ""
    lines = [
        "## Goals",
        "",
        "A goal holds for a cell when every successful run meets it (an undefined value, "
        "such as a time_to_band of never, does not): yes / no (runs that meet it / "
        "successful runs); incomplete: the cell has failed or missing runs.",
        "",
    ]
    head = ["cell", *exprs, "all hold"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    missed, undecided = [], []
    for c in summary["cells"]:
        label = _label(c)
        row = [label.replace("|", "\\|")] + [goal_text(c["goals"][e]) for e in exprs]
        row.append({True: "yes", False: "no", None: "incomplete"}[c["all_hold"]])
        lines.append("| " + " | ".join(row) + " |")
        misses = [f"{e} ({c['goals'][e]['met']}/{c['goals'][e]['runs']})" for e in exprs
                  if c["goals"][e]["holds"] is False]  # fmt: skip
        if misses:
            missed.append(f"{label}: {', '.join(misses)}")
        if c["all_hold"] is None:
            undecided.append(label)
    lines.append("")
    if missed:
        lines.append("Goals missed: " + "; ".join(missed) + ".")
    elif undecided:
        lines.append("Goals missed: none in the complete cells.")
    else:
        lines.append("Goals missed: none (every goal holds in every cell).")
    if undecided:
        lines += ["", "Incomplete (failed or missing runs): " + "; ".join(undecided) + "."]
    return "\n".join(lines) + "\n"


def summary_markdown(summary: dict[str, Any]) -> str:
    """``summary.md``: :func:`.report.summary_markdown`'s, with the goals' section after the
    cells' table (before the errors)."""
    md = report.summary_markdown(summary)
    section = goals_markdown(summary)
    if not section:
        return md
    at = md.find("\n## Errors\n")
    if at < 0:
        return md + "\n" + section
    return md[: at + 1] + section + md[at:]


def write_summary(out: Path, summary: dict[str, Any]) -> list[Path]:
    """Write ``summary.json`` and ``summary.md`` (each whole), goals included."""
    pj, pm = out / report.SUMMARY_JSON, out / report.SUMMARY_MD
    text = json.dumps(_jsonable(summary), allow_nan=False, indent=1) + "\n"
    write_atomic(pj, text.encode())
    write_atomic(pm, summary_markdown(summary).encode())
    return [pj, pm]
