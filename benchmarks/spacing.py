"""The even-spacing goal table (docs/spacing.md), measured by sweeps on Dask (not a test).

Run from the repository root::

    .venv/bin/python benchmarks/spacing.py                 # the whole table (26 min, 2 cores)
    .venv/bin/python benchmarks/spacing.py --quick         # a fifth of the seeds
    .venv/bin/python benchmarks/spacing.py --only arc,influx
    .venv/bin/python benchmarks/spacing.py --only ring-ackermann --merge   # one row again

Every row of the table is one or more ``swarmband sweep`` runs (the equivalent command of
each is printed) into ``--out`` (default ``sweeps/spacing``); a sweep interrupted and started
again runs only what it lacks. The table, with the cells that miss a goal and their worst
values, is written to ``benchmarks/spacing-results.json`` and into ``docs/spacing.md``
between the ``spacing:begin`` / ``spacing:end`` markers, with the CPU model and the time
(``--quick``: ``spacing-results-quick.json`` and the ``spacing-quick`` markers).

The cases (the goals of the issue that asked for the even mode):

- rings: circle and ellipse (gamma 0.3, 0.5, 0.8), N = 5, 10, 25, 50 with holonomic
  (100 seeds), unicycle and Ackermann (20 seeds) vehicles; N = 100, 200 holonomic and
  unicycle (20 seeds, the compiled backend). Each ring is sized as a user would size it:
  a perimeter of 6 m per robot (R* at least 10 m), dR_avoid 0.9 of the bound (29),
  dR_in = dR_out = 2 m, sensing radius 25 m, the robots starting anywhere in the square of
  half-width gamma R* around the centre, at most 3 m/s. Goals: every robot in the band by 60 s
  (120 s from N = 100), spacing_cv <= 0.05 (0.08 for N = 200) at the end (90 s; 180 s), no
  contact. dt = 0.2 s (0.1 s for Ackermann cars), the compiled backend from N = 100.

Every sweep records every step (``sim.record_every = 1``): the metrics are functions of the
recorded trajectory, so contacts and the closest approach are looked for at every step.
- influx (``even-influx``, Table III) and outflux (50 robots, 10 failing at once,
  ``benchmarks/spacing/outflux.toml``), 100 seeds: whole again (all in the band,
  spacing_cv <= 0.05) within 60 s of each change, no contact.
- convoy (``even-convoy``, 40 robots), 100 seeds, 200 s (the straight, before the turn):
  all in the band by 120 s, spacing_cv <= 0.05, no contact, min distance >= 2 m.
- arc (``benchmarks/spacing/arc.toml``), arc_fraction 0.5, N = 10, 25, 100 seeds: all in the
  band by 60 s, gaps within 20 % of each other (arc_gap_ratio <= 1.2), no contact.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import cpu_model  # noqa: E402

from swarmband.fields import ellipse_perimeter_exact  # noqa: E402
from swarmband.sweep import run_sweep  # noqa: E402
from swarmband.sweep.cluster import open_client  # noqa: E402

HERE = Path(__file__).resolve().parent
DOC = ROOT / "docs" / "spacing.md"


def results_path(quick: bool) -> Path:
    return HERE / ("spacing-results-quick.json" if quick else "spacing-results.json")


def markers(quick: bool) -> tuple[str, str]:
    """The doc's markers of the table: the quick table has its own."""
    name = "spacing-quick" if quick else "spacing"
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


GAP = 6.0  # metres of perimeter per robot
SHAPES = {"circle": 1.0, "ellipse 0.3": 0.3, "ellipse 0.5": 0.5, "ellipse 0.8": 0.8}


@dataclass
class Sweep:
    """One sweep of a row: a scenario, its overrides, seeds and goals."""

    key: str
    scenario: str
    overrides: dict[str, Any]
    seeds: int
    goals: list[str]
    grid: dict[str, list[Any]] = field(default_factory=dict)


@dataclass
class Row:
    """A row of the goal table and the sweeps that measure it."""

    key: str
    case: str
    sweeps: list[Sweep]


def ring(n: int, gamma: float, vehicle: str, seeds: int, big: bool) -> Sweep:
    """A ring of n robots sized as a user would size it (see the module's docstring)."""
    R = max(10.0, GAP * n / ellipse_perimeter_exact(1.0, gamma))
    P = ellipse_perimeter_exact(R, gamma * R)
    limit, cv = (120.0, 0.08 if n >= 200 else 0.05) if big else (60.0, 0.05)
    over: dict[str, Any] = {
        "swarm.n_robots": n,
        "swarm.vehicle": vehicle,
        "formation.shape": "circle" if gamma == 1.0 else "ellipse",
        "formation.gamma": gamma,
        "formation.R_star": round(R, 3),
        "formation.dR_avoid": round(0.9 * P / n, 3),
        "init.spread": round(gamma * R, 3),
        "sim.duration": 1.5 * limit,
        # steps of 0.2 s (450 for a small ring, 900 for a big one), 0.1 s for cars: at 0.2 s
        # their turning circles let 3 of 320 runs touch; every step is recorded, so that
        # contacts are looked for at every step, not at samples of it
        "sim.dt": 0.1 if vehicle == "ackermann" else 0.2,
        "sim.record_every": 1,
    }
    if big:  # the compiled backend
        over["sim.kernel"] = "numba"
    goals = [f"time_to_band_all<={limit:g}", f"spacing_cv<={cv:g}", "collisions<=0"]
    return Sweep(f"ring-n{n}-g{gamma:g}-{vehicle}", str(HERE / "spacing" / "ring.toml"), over,
                 seeds, goals)  # fmt: skip


def rows() -> list[Row]:
    """The table's rows, the cheapest first (a run cut short has measured the most rows)."""
    flux = ["respread_time<=60", "collisions<=0"]
    out = [
        Row("arc", "arc, arc_fraction 0.5, N = 10, 25", [
            Sweep("arc", str(HERE / "spacing" / "arc.toml"), {}, 100,
                  ["time_to_band_all<=60", "arc_gap_ratio<=1.2", "collisions<=0"],
                  grid={"swarm.n_robots": [10, 25]}),
        ]),
        Row("influx", "influx / outflux", [
            Sweep("influx", "even-influx", {"sim.dt": 0.1, "sim.record_every": 1}, 100, flux),
            Sweep("outflux", str(HERE / "spacing" / "outflux.toml"), {}, 100, flux),
        ]),
        Row("convoy", "convoy, 40 robots", [
            Sweep("convoy", "even-convoy", {"sim.duration": 200.0, "sim.record_every": 1}, 100,
                  ["time_to_band_all<=120", "spacing_cv<=0.05", "collisions<=0",
                   "min_separation>=2"]),
        ]),
    ]  # fmt: skip
    for vehicle, seeds in (("unicycle", 20), ("ackermann", 20), ("holonomic", 100)):
        sweeps = [ring(n, g, vehicle, seeds, False)
                  for g in SHAPES.values() for n in (5, 10, 25, 50)]  # fmt: skip
        out.append(Row(f"ring-{vehicle}", f"circle and ellipse, N = 5-50, {vehicle}", sweeps))
    for vehicle in ("holonomic", "unicycle"):
        sweeps = [ring(n, g, vehicle, 20, True) for g in SHAPES.values() for n in (100, 200)]
        out.append(Row(f"big-{vehicle}", f"circle and ellipse, N = 100, 200, {vehicle}", sweeps))
    return out


def merged(before: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """The table measured ``before`` with ``new``'s rows in place of its own, each new row
    marked with when and where it was measured."""
    stamp = {k: new[k] for k in ("date", "cpu", "jobs", "elapsed_min")}
    fresh = {r["key"]: {**r, "measured": stamp} for r in new["rows"]}
    out = dict(before)
    out["rows"] = [fresh.pop(r["key"], r) for r in before["rows"]] + list(fresh.values())
    return out


def command(s: Sweep, out: Path, seeds: int) -> str:
    """The ``swarmband sweep`` command that runs the same sweep."""
    parts = ["swarmband sweep", s.scenario.replace(str(ROOT) + "/", ""), "--out", str(out),
             f"--seeds 0-{seeds - 1}"]  # fmt: skip
    parts += [f"--grid {k}={','.join(map(str, v))}" for k, v in s.grid.items()]
    parts += [f"--set {k}={json.dumps(v)}" for k, v in s.overrides.items()]
    parts += [f"--goal '{g}'" for g in s.goals]
    return " ".join(parts)


def cell_lines(summary: dict[str, Any], goals: list[str]) -> tuple[dict[str, Any], list[str]]:
    """The sweep's totals per goal and a line per cell that misses one."""
    totals: dict[str, Any] = {g: {"met": 0, "runs": 0, "cells": 0, "held": 0} for g in goals}
    misses = []
    for c in summary["cells"]:
        for g in goals:
            res = c["goals"][g]
            t = totals[g]
            t["met"] += res["met"]
            t["runs"] += res["runs"]
            t["cells"] += 1
            t["held"] += 1 if res["holds"] else 0
            if not res["holds"]:
                metric = next(m for m in c["metrics"] if g.startswith(m + "<") or
                              g.startswith(m + ">") or g.startswith(m + "="))  # fmt: skip
                st = c["metrics"][metric]
                worst = st["worst"] if st["worst"] is not None else "never"
                misses.append(f"{g}: {res['met']}/{res['runs']} (worst {fmt(worst)}, seed "
                              f"{st['worst_seed']}, mean {fmt(st['mean'])})")  # fmt: skip
    return totals, misses


def fmt(x: Any) -> str:
    return f"{x:.3g}" if isinstance(x, float) else str(x)


def table(results: dict[str, Any]) -> str:
    quick = " (--quick: a fifth of the seeds)" if results["quick"] else ""
    if not results.get("complete", True):
        quick += f"; {len(results['rows'])} rows measured so far"
    lines = [f"Measured {results['date']} on {results['cpu']}, {results['jobs']} processes, "
             f"{results['elapsed_min']:.0f} min{quick}.",
             "", "| case | goal | cells holding | runs meeting it | worst cell |",
             "|---|---|---|---|---|"]  # fmt: skip
    for row in results["rows"]:
        for g, t in row["totals"].items():
            worst = next((m for m in row["misses"] if m.startswith(g)), "")
            worst = worst.split(": ", 1)[1] if worst else "-"
            lines.append(f"| {row['case']} | `{g}` | {t['held']}/{t['cells']} | "
                         f"{t['met']}/{t['runs']} | {worst} |")  # fmt: skip
    lines.append("")
    for row in results["rows"]:
        m = row.get("measured")
        if m:
            lines.append(f"- {row['case']}: measured again {m['date']} on {m['cpu']}, "
                         f"{m['jobs']} processes, {m['elapsed_min']:.0f} min")  # fmt: skip
    for row in results["rows"]:
        if row["missed_cells"]:
            lines.append(f"- {row['case']}: missed in " + "; ".join(row["missed_cells"]))
    return "\n".join(lines)


def write_doc(text: str, quick: bool) -> None:
    BEGIN, END = markers(quick)
    doc = DOC.read_text(encoding="utf-8")
    if BEGIN not in doc or END not in doc:
        print(f"{DOC}: no {BEGIN} / {END} markers; table not written", file=sys.stderr)
        return
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    DOC.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}", encoding="utf-8")


def publish(results: dict[str, Any], quick: bool, no_doc: bool) -> None:
    """Write the results' JSON and, unless ``no_doc``, the table into docs/spacing.md."""
    results_path(quick).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if not no_doc:
        write_doc(table(results), quick)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "sweeps" / "spacing")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes")
    ap.add_argument("--quick", action="store_true", help="a fifth of the seeds")
    ap.add_argument("--only", default="", help="comma-separated row keys: " +
                    ", ".join(r.key for r in rows()))  # fmt: skip
    ap.add_argument("--no-doc", action="store_true", help="do not rewrite docs/spacing.md")
    ap.add_argument("--merge", action="store_true",
                    help="with --only: put those rows in place of theirs in the table "
                         "measured before (results file, docs/spacing.md), dated")  # fmt: skip
    a = ap.parse_args(argv)
    chosen = [r for r in rows() if not a.only or r.key in a.only.split(",")]
    if a.only and not chosen:
        ap.error(f"--only: no row named {a.only!r}")
    if a.merge and not a.only:
        ap.error("--merge needs --only (the rows to measure again)")
    before: dict[str, Any] | None = None
    if a.merge:
        try:
            before = json.loads(results_path(a.quick).read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            ap.error(f"--merge: no table to merge into ({err})")
    t0 = time.perf_counter()
    results: dict[str, Any] = {"cpu": cpu_model(), "date": datetime.date.today().isoformat(),
                               "jobs": a.jobs, "quick": a.quick, "rows": []}  # fmt: skip
    with open_client(workers=a.jobs) as client:  # one local cluster for every sweep
        address = str(client.scheduler.address)
        for row in chosen:
            entry: dict[str, Any] = {"key": row.key, "case": row.case, "totals": {},
                                     "misses": [], "missed_cells": [], "commands": []}  # fmt: skip
            for s in row.sweeps:
                seeds = max(2, s.seeds // 5) if a.quick else s.seeds
                out = a.out / s.key
                print(f"[{time.perf_counter() - t0:7.0f} s] {command(s, out, seeds)}", flush=True)
                entry["commands"].append(command(s, out, seeds))
                run_sweep(s.scenario, out, grid=s.grid, seeds=f"0-{seeds - 1}",
                          overrides=s.overrides, goals=s.goals, scheduler=address,
                          figures=False)  # fmt: skip
                summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
                totals, misses = cell_lines(summary, s.goals)
                for g, t in totals.items():
                    zero = {"met": 0, "runs": 0, "cells": 0, "held": 0}
                    acc = entry["totals"].setdefault(g, zero)
                    for k in acc:
                        acc[k] += t[k]
                entry["misses"] += misses
                if misses:
                    entry["missed_cells"].append(f"{s.key} ({len(misses)} goal(s))")
            results["rows"].append(entry)
            # kept after every row: a run cut short leaves the rows it measured
            results["elapsed_min"] = (time.perf_counter() - t0) / 60.0
            results["complete"] = len(results["rows"]) == len(chosen) and not a.only
            if before is None:
                publish(results, a.quick, a.no_doc or bool(a.only))
    if before is not None:
        results = merged(before, results)
        publish(results, a.quick, a.no_doc)
    print(table(results))
    return 0 if not any(r["misses"] for r in results["rows"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
