"""Regenerate docs/reproduction.md: each paper experiment, its claim, what swarmband measures.

Run from the repository root:  .venv/bin/python scripts/reproduction.py  [--seeds 5]
Each built-in scenario is simulated for several seeds; the table gives the mean (and range)
of the metrics that speak to the claim.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import swarmband
import swarmband.scenarios as S
from swarmband.metrics import (
    all_metrics,
    final_arc_spacing,
    member_distances,
    path_crossings,
    surface_metrics,
)
from swarmband.metrics.center import center_offset
from swarmband.sim import Trajectory
from swarmband.workflow import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import FIGURES, index_table  # the figures script beside this one

Measure = Callable[[Trajectory], dict[str, float]]


def _std(tr: Trajectory) -> dict[str, float]:
    m = all_metrics(tr)
    return {k: float(v) for k, v in m.items()}


def _arc(tr: Trajectory) -> dict[str, float]:
    gaps = np.sort(final_arc_spacing(tr))[:-1]  # all but the empty part of the circle
    dra = tr.formation["dR_avoid"][-1]
    return {"arc gap / dR_avoid (median)": float(np.median(gaps) / dra),
            "arc covered (fraction of perimeter)": float(gaps.sum() / final_arc_spacing(tr).sum())}


def _influx(tr: Trajectory) -> dict[str, float]:
    R = tr.formation["R_star"]
    ch = np.nonzero(np.diff(R))[0] + 1
    up = [tr.t[i] for i in ch if R[i] > R[i - 1]]
    down = [tr.t[i] for i in ch if R[i] < R[i - 1]]
    return {"R* -> 24 at (s)": up[0] if up else math.nan,
            "R* -> 12 at (s)": down[0] if down else math.nan,
            "R* at end (m)": float(R[-1])}


def _obstacle(tr: Trajectory) -> dict[str, float]:
    off = center_offset(tr)
    d = np.hypot(*(tr.pos - tr.obstacles[:, :1, :]).transpose(2, 0, 1))
    before, passing = (tr.t >= 60) & (tr.t < 140), (tr.t >= 180) & (tr.t < 260)
    return {"centre offset before the disc, t 60-140 s (m)": float(off[before].mean()),
            "centre offset passing it, t 180-260 s (m)": float(off[passing].mean()),
            "centre offset from t = 340 s (m)": float(off[tr.t >= 340].mean()),
            "closest robot to the disc's centre (m; radius 6)": float(d.min())}


def _skinny(tr: Trajectory) -> dict[str, float]:
    pf = tr.formation_frame()
    x, y = pf[-1, :, 0], pf[-1, :, 1]
    side = np.sign(y[np.argsort(x)])
    # The zigzag in time: crossings of the path in the last 100 s, a side counted only beyond
    # 0.1 B of it (the robots that sit on the path jitter around it by rounding).
    since = tr.t[-1] - 100
    crossing = path_crossings(tr, since, 0.1 * float(tr.formation["gamma"][-1]
                                                     * tr.formation["R_star"][-1]))
    late = pf[tr.t >= since, :, 1]
    swing = [np.abs(late[:, k]).max() for k, n in enumerate(crossing) if n]
    return {"mean distance from the path at the end (m)": float(np.abs(y).mean()),
            "share of neighbours on opposite sides": float(np.mean(side[1:] != side[:-1])),
            "length of the line (m)": float(np.ptp(x)),
            "robots crossing the path, last 100 s": float(np.count_nonzero(crossing)),
            "their crossings per second": float(crossing.sum() / 100.0),
            "their swing off the path (m)": float(max(swing)) if swing else 0.0}


def _convoy(tr: Trajectory) -> dict[str, float]:
    g = tr.formation["gamma"]
    return {"gamma on the straight (t < 150 s)": float(np.median(g[tr.t < 150])),
            "gamma max (in the turn)": float(g.max()),
            "R* min (m)": float(tr.formation["R_star"].min()),
            "R* max (m)": float(tr.formation["R_star"].max())}


def _line(tr: Trajectory) -> dict[str, float]:
    d = member_distances(tr)
    last = tr.t >= tr.t[-1] - 60
    p = tr.pos[-1]
    a, b = p[0] - p[1], p[1] - p[2]
    ang = math.degrees(math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))
    return {"distance alpha-beta1, last 60 s (m)": float(np.nanmean(d[last, 0, 1])),
            "distance beta1-beta2, last 60 s (m)": float(np.nanmean(d[last, 1, 2])),
            "bend of the line at the end (deg)": ang}


def _surfaces(tr: Trajectory) -> dict[str, float]:
    out = {}
    for s in surface_metrics(tr):
        what = f"surface {s['surface']} (R* {s['R_star']:g} m, {len(s['robots'])} robots)"
        out[f"{what}: spacing_cv"] = s["metrics"]["spacing_cv"]
        out[f"{what}: in its band at the end"] = s["metrics"]["band_fraction_final"]
    return out


EXPERIMENTS: list[tuple[str, str, str, list[str], Measure]] = [
    ("paper-ellipse", "Table II ellipse, Fig. 10 (as printed, dR_avoid = 4.4 m)",
     "10 robots in the band by t = 45 s, no collisions, spread around the ellipse",
     ["band_fraction_final", "time_to_band", "collisions", "min_separation", "spacing_cv"], _std),
    ("tuned-ellipse", "Table II ellipse, dR_avoid re-chosen: 10.5 m",
     "(the same claim)",
     ["band_fraction_final", "time_to_band", "collisions", "min_separation", "spacing_cv"], _std),
    ("paper-circle", "Table II circle, Fig. 11 (as printed, dR_avoid = 3 m)",
     "10 robots evenly on the circle R* = 12 m",
     ["band_fraction_final", "time_to_band", "collisions", "spacing_cv"], _std),
    ("tuned-circle", "Table II circle, dR_avoid re-chosen: 6.8 m", "(the same claim)",
     ["band_fraction_final", "time_to_band", "collisions", "spacing_cv"], _std),
    ("paper-arc", "Table II arc, Fig. 12",
     "robots gather on the front of a circle of R* = 100 m, about half of its perimeter empty "
     "(Section IV-B)",
     ["band_fraction_final", "front_fraction", "collisions"], _arc),
    ("paper-influx", "Table III, Fig. 13",
     "5 join at t3: R* 12 -> 24; they fail at t8; the rest notice after a timeout, back to 12 "
     "(how the five survivors spread is not claimed: spacing_cv and front_fraction say it; "
     "under swarmband's reading with the centre-velocity term they end bunched at the front, "
     "spacing_cv 1.17, front_fraction 1)",
     ["band_fraction_final", "collisions", "spacing_cv", "front_fraction"], _influx),
    ("paper-convoy", "Section V-C, Figs. 14-15",
     "40 robots surround a 3-vehicle convoy; the ellipse turns circular as the convoy bunches "
     "(not reproduced by (28) alone: the robots trail the convoy, bunched behind it; with the "
     "centre-velocity term every seed holds the band, see the readings matrix)",
     ["band_fraction_final", "collisions", "spacing_cv"], _convoy),
    ("skinny-line", "Section IV-C, (30), Fig. 9 (gamma 0.02)",
     "a small gamma gives a zigzag line, a large one an offset line (run with gamma 0.3)",
     ["band_fraction_final", "collisions"], _skinny),
    ("obstacle-pass", "Section VI, observation 3 (a large static obstacle)",
     "large static obstacles cause deviations of the swarm's centre from the formation's",
     ["band_fraction_final", "collisions", "spacing_cv"], _obstacle),
    ("surfaces-rings", "an extension, the paper's future work (Sections I, VII): several "
     "surfaces, each with its own robots (two rings, one centre); (5) weighs the fields of one "
     "surface", "\"multiple surfaces could be used to create more complicated formations\"",
     ["band_fraction_final", "time_to_band_all", "collisions", "spacing_cv"], _surfaces),
    ("surfaces-pair", "the same extension: two ellipses around two centres, moving and turning",
     "(the same, around a moving centre)",
     ["band_fraction_final", "time_to_band_all", "collisions", "spacing_cv"], _surfaces),
    ("field-ellipse", "Table IV ellipse, Fig. 17",
     "4 Ackermann UGVs with GPS hold an ellipse around a moving centre, dR_avoid apart",
     ["band_fraction_final", "time_to_band", "collisions", "min_separation", "center_lag"], _std),
    ("field-line", "Table IV line, Figs. 18-19 (10 m is the input leader_follower.spacing: the "
     "paper gives no distance, only Fig. 18's result)",
     "3 UGVs, leader-follower, end up about 10 m apart in a line",
     ["collisions", "min_separation_all"], _line),
]


# -- the readings of the ambiguous printed equations (docs/errata.md E1, E6, E18) ------------

AVOID_READINGS = ("distance", "sqrt", "uncentred")
GAMMA_READINGS = ("ratio", "printed", "surface")

Claim = Callable[[dict[str, float], Trajectory], tuple[bool, str]]


def _spread(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    ok = m["band_fraction_final"] == 1 and m["time_to_band"] <= 45 and m["collisions"] == 0
    return ok and m["spacing_cv"] <= 0.1, (
        f"band {m['band_fraction_final']:.2g}, in by {m['time_to_band']:.3g} s, "
        f"cv {m['spacing_cv']:.2f}, {m['collisions']:.0f} contacts")


def _front(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    cover = _arc(tr)["arc covered (fraction of perimeter)"]
    ok = m["band_fraction_final"] == 1 and m["front_fraction"] >= 0.9 and m["collisions"] == 0
    return ok and 0.3 <= cover <= 0.7, (
        f"band {m['band_fraction_final']:.2g}, front {m['front_fraction']:.2g}, "
        f"covers {cover:.2f} of the circle")


def _joins(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    R = _influx(tr)
    ok = m["band_fraction_final"] == 1 and m["collisions"] == 0 and R["R* at end (m)"] == 12
    return ok and not math.isnan(R["R* -> 24 at (s)"]), (
        f"band {m['band_fraction_final']:.2g}, {m['collisions']:.0f} contacts, "
        f"cv {m['spacing_cv']:.2f}")


def _escort(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    return m["band_fraction_final"] >= 0.95 and m["collisions"] == 0, (
        f"band {m['band_fraction_final']:.2g}, {m['collisions']:.0f} contacts")


def _held(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    dra = float(tr.formation["dR_avoid"][-1])
    ok = m["band_fraction_final"] == 1 and m["collisions"] == 0
    return ok and m["min_separation"] >= 0.8 * dra, (
        f"band {m['band_fraction_final']:.2g}, min distance {m['min_separation']:.2g} m "
        f"(dR_avoid {dra:.3g})")


def _tenm(m: dict[str, float], tr: Trajectory) -> tuple[bool, str]:
    L = _line(tr)
    a, b = L["distance alpha-beta1, last 60 s (m)"], L["distance beta1-beta2, last 60 s (m)"]
    return abs(a - 10) <= 3 and abs(b - 10) <= 3 and m["collisions"] == 0, (
        f"{a:.3g} m and {b:.3g} m apart")


#: The printed-parameter experiments, the claim each is judged by, and its test.
READING_EXPERIMENTS: list[tuple[str, str, Claim]] = [
    ("paper-ellipse", "in the band by 45 s, no contact, spread (cv <= 0.1)", _spread),
    ("paper-circle", "in the band by 45 s, no contact, even (cv <= 0.1)", _spread),
    ("paper-arc", "all at the front (>= 90 %), about half the circle covered (0.3-0.7)", _front),
    ("paper-influx", "grows to R* 24 and back to 12, all in the band, no contact", _joins),
    ("paper-convoy", ">= 95 % in the band, no contact", _escort),
    ("field-ellipse", "all in the band, no contact, >= 0.8 dR_avoid apart", _held),
    ("field-line", "the followers 10 +- 3 m apart, no contact", _tenm),
]


def _cell(job: tuple[str, dict[str, object], int, Claim]) -> tuple[int, str, list[float]]:
    """One cell of the matrix: in how many of the seeds the claim holds, seed 0's numbers, and
    the times at which N_perp was switched off (one per seed that switched it off)."""
    name, ov, seeds, judge = job
    held, first, off = 0, "", []
    for seed in range(seeds):
        tr = simulate(name, ov, seed=seed).trajectory
        ok, text = judge(_std(tr), tr)
        held += ok
        first = first or text
        off += [float(line.split("t = ")[1].split(" s")[0]) for line in tr.meta["log"]
                if line.endswith("N_perp switched off")]  # fmt: skip
    return held, first, off


def readings_matrix(seeds: int, jobs: int = 2) -> str:
    """The experiment x reading matrix: with the printed parameters, in how many of the seeds
    the paper's claim holds, with the numbers of seed 0. Where the centre moves, each reading
    runs twice: with swarmband's centre-velocity term and with (28) as printed (without it)."""
    head = ("| experiment | claim judged | gamma reading | centre-velocity term | "
            + " | ".join(f"avoid = {a}" for a in AVOID_READINGS) + " |\n"
            + "|---|---|---|---|" + "---|" * len(AVOID_READINGS) + "\n")
    layout = []  # (name, claim, label, ff, gammas it stands for, [jobs])
    for name, claim, judge in READING_EXPERIMENTS:
        sc = S.load(name).scenario
        # gamma = 1 reads alike every way; a convoy sets its own gamma from its vehicles.
        alike = float(sc.formation.gamma) == 1.0 or sc.convoy is not None
        moving = sc.center.path != "fixed" or sc.convoy is not None
        for g in ("ratio",) if alike else GAMMA_READINGS:
            label = g if not alike else (
                "(the convoy sets gamma)" if sc.convoy is not None else "(gamma = 1: all alike)"
            )
            for ff in (True, False) if moving else (None,):
                cell_jobs = []
                for a in AVOID_READINGS:
                    ov: dict[str, object] = {
                        "formation.reading.avoid": a, "formation.reading.gamma": g}
                    if ff is not None:
                        ov["center.feedforward"] = ff
                    cell_jobs.append((name, ov, seeds, judge))
                stands = GAMMA_READINGS if alike else (g,)
                layout.append((name, claim, label, ff, stands, cell_jobs))
    flat = [j for *_, cj in layout for j in cj]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        done = iter(list(pool.map(_cell, flat)))
    rows = []
    score: dict[tuple[str, str, bool], list[int]] = {}
    for name, claim, label, ff, stands, cell_jobs in layout:
        cells = []
        for a, _ in zip(AVOID_READINGS, cell_jobs, strict=True):
            held, first, _ = next(done)
            for variant in (True, False) if ff is None else (ff,):
                for gg in stands:
                    score.setdefault((a, gg, variant), []).append(held)
            cells.append(f"{held}/{seeds}: {first}")
        term = "(the centre is fixed)" if ff is None else ("on" if ff else "off: (28) as printed")
        rows.append(f"| `{name}` | {claim} | {label} | {term} | " + " | ".join(cells) + " |")
    runs = seeds * len(READING_EXPERIMENTS)
    tallies = []
    for variant, what in ((True, "with the centre-velocity term"),
                          (False, "with (28) as printed (no centre-velocity term)")):
        total = {(a, g): sum(v) for (a, g, f), v in score.items() if f is variant}
        tallies.append(f"{what}: " + ", ".join(
            f"avoid = {a} with gamma = {g}: {n}"
            for (a, g), n in sorted(total.items(), key=lambda kv: -kv[1])
        ))
    return (
        head + "\n".join(rows)
        + f"\n\nRuns (of {runs}: every experiment, {seeds} seeds, per reading) in which the "
        "claim held, " + "; ".join(tallies) + ".\n"
    )


def perp_rule_table(seeds: int, jobs: int = 2) -> str:
    """Section V-A's experiments with N_perp switched off by the paper's own words
    (``perp_until = "dispersed"``) and as the scenario does otherwise (a fixed time; never,
    for the arc, which takes the rule), under swarmband's reading and under the printed
    square root with gamma as printed."""
    readings = (("distance", "ratio"), ("sqrt", "printed"))
    layout = []
    for name, claim, judge in READING_EXPERIMENTS[:3]:
        sc = S.load(name).scenario
        own = sc.formation.perp_until
        rules: tuple[tuple[str, dict[str, object]], ...]
        if own == "dispersed":  # the scenario takes the rule: against N_perp never off
            never = {"formation.perp_until": 10 * sc.sim.duration}
            rules = (("never", never), ('once dispersed ("dispersed", the scenario\'s)', {}))
        else:
            timer = f"at {own:g} s (the scenario's)" if own is not None else "never"
            rules = ((timer, {}), ('once dispersed ("dispersed")',
                                   {"formation.perp_until": "dispersed"}))
        for rule, ov_rule in rules:
            cell_jobs = [
                (name, {"formation.reading.avoid": a, "formation.reading.gamma": g, **ov_rule},
                 seeds, judge)
                for a, g in readings
            ]
            layout.append((name, claim, rule, cell_jobs))
    flat = [j for *_, cj in layout for j in cj]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        done = iter(list(pool.map(_cell, flat)))
    head = ("| experiment | claim judged | N_perp switched off | "
            + " | ".join(f"avoid = {a}, gamma = {g}" for a, g in readings) + " |\n"
            + "|---|---|---|" + "---|" * len(readings) + "\n")
    rows = []
    for name, claim, rule, cell_jobs in layout:
        cells = []
        for _ in cell_jobs:
            held, first, off = next(done)
            span = f"{min(off):.0f}" if off and min(off) == max(off) else (
                f"{min(off):.0f}-{max(off):.0f}" if off else "")
            when = f"off in {len(off)}/{seeds} runs" + (f" (t = {span} s)" if off else "")
            cells.append(f"{held}/{seeds}: {first}; {when}")
        rows.append(f"| `{name}` | {claim} | {rule} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows) + "\n"


def _run_as(name: str) -> str:
    """How a scenario reads (25) and gamma, and whether it runs (28) alone."""
    sc = S.load(name).scenario
    r = S.reading(sc)
    moving = sc.center.path != "fixed" or sc.convoy is not None
    term = ("the centre is fixed" if not moving else
            "with the centre-velocity term" if sc.center.feedforward else "(28) alone")
    extra = "; the even-spacing term" if sc.formation.spacing == "even" else ""
    return f"avoid = {r['avoid']}, gamma = {r['gamma']}; {term}{extra}"


def _fmt(vals: list[float]) -> str:
    v = np.asarray(vals, dtype=float)
    if np.all(np.isnan(v)):
        return "n/a"
    lo, hi, mean = np.nanmin(v), np.nanmax(v), np.nanmean(v)
    if math.isclose(lo, hi, rel_tol=1e-9, abs_tol=1e-12):
        return f"{mean:.3g}"
    return f"{mean:.3g} ({lo:.3g}-{hi:.3g})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--reading-seeds", type=int, default=10, help="seeds per reading cell")
    ap.add_argument("--jobs", type=int, default=2, help="processes for the reading matrix")
    ap.add_argument("--out", type=Path, default=Path("docs/reproduction.md"))
    args = ap.parse_args()
    known = set(S.builtin_names())
    rows = []
    for name, source, claim, keys, extra in EXPERIMENTS:
        if name not in known:
            continue
        t0 = time.time()
        results: dict[str, list[float]] = {}
        for seed in range(args.seeds):
            tr = simulate(name, seed=seed).trajectory
            std = _std(tr)
            vals = {k: std[k] for k in keys}
            if extra is not _std:
                vals.update(extra(tr))
            for k, v in vals.items():
                results.setdefault(k, []).append(v)
        measured = "<br>".join(f"{k}: {_fmt(v)}" for k, v in results.items())
        rows.append(f"| `{name}` | {source} | {_run_as(name)} | {claim} | {measured} |")
        print(f"{name}: {time.time() - t0:.1f} s")
    head = HEADER.format(
        version=swarmband.__version__, seeds=args.seeds, seeds_last=args.seeds - 1
    )
    figures = (
        "\n## The paper's figures\n\nEvery figure of the paper that shows a result, drawn by "
        "`.venv/bin/python scripts/figures.py` (seed 0) into `docs/figures/paper/`:\n\n"
        + index_table(FIGURES, "figures/paper") + "\n"
    )
    t0 = time.time()
    matrix = READINGS_HEAD.format(seeds_last=args.reading_seeds - 1) + readings_matrix(
        args.reading_seeds, args.jobs
    ) + READINGS_NOTES + PERP_HEAD.format(seeds_last=args.reading_seeds - 1) + perp_rule_table(
        args.reading_seeds, args.jobs
    ) + PERP_NOTES
    print(f"readings: {time.time() - t0:.1f} s")
    text = head + "\n".join(rows) + "\n" + NOTES + matrix + figures
    args.out.write_text(text, encoding="utf-8")
    print(f"wrote {args.out}")


HEADER = """# Reproduction of the paper's experiments

Generated by `scripts/reproduction.py` (swarmband {version}, seeds 0-{seeds_last}); do not edit
by hand, run `.venv/bin/python scripts/reproduction.py` to refresh it. Each row is a built-in
scenario (`swarmband run NAME --out DIR`); values are the mean over {seeds} seeds with the range
in brackets. "Run as" is the scenario's reading of (25) and gamma (docs/errata.md E1, E6, E18;
decided per experiment by the matrix below) and whether it runs (28) alone or adds swarmband's
centre-velocity term; `swarmband params NAME --json` lists everything a scenario adds to the
paper's equations (`"departures"`). Metric names are the stable names of `metrics.json`
(see `swarmband.metrics`).

| scenario | paper | run as (reading; (28)) | the paper's claim | swarmband measures |
|---|---|---|---|---|
"""

NOTES = """
## Where the paper's own parameters do not give the claimed behaviour

- **Ellipse and circle spacing (Table II).** `paper-ellipse`, `paper-circle` and `paper-arc`
  run the printed parameters (what `swarmband params` shows) with the reading Table II's
  numbers reproduce (the readings matrix below): S_avoid (25) with the printed square root,
  half strength at dR_avoid^2 (19.4 m for the ellipse's 4.4 m), and gamma as printed in (4),
  which draws the ellipse with semi-axes 24 m and 48 m (E1). The ellipse then spreads
  (spacing_cv 0.04-0.12 on seeds 0-5; in the band by 45 s and spread to 0.1 in 7 of 10
  seeds), the circle spreads evenly (spacing_cv 0.001-0.004) but slowly, its last robot in
  the band after 36-50 s (seeds 1-5; on seed 0 two stay outside), and the arc covers about
  0.43 of its circle.
  Under swarmband's reading (S_avoid of the distance, gamma = B/A: semi-axes 24 m and 12 m)
  the printed dR_avoid leaves the spread uneven: the repulsion, half-strength at dR_avoid and
  negligible beyond 2 dR_avoid, does not reach neighbours that are perimeter / N = 11.6 m
  apart, so robots stay where they landed once N_perp is switched off. An even ring then needs
  dR_avoid close to the bound (29) itself; `tuned-ellipse` and `tuned-circle` keep
  swarmband's reading, use 90 % of the bound (10.5 m, 6.8 m) and the N_perp switch-off of
  Section V-A at t = 20 s, and the spread becomes even (spacing_cv about 0.02). The price:
  the stronger repulsion slows the last robot to arrive when it must squeeze in between
  robots already in the band; over seeds 0-39, 36 runs have every robot in the band by
  t = 45 s and the other four by t = 56 s
  (`tests/test_scenarios.py::test_table2_ellipse_in_band_by_45_s_on_the_slow_seeds`, an
  expected failure that documents it).
- **Arc (Table II).** With R* = 100 m, N = 10 and dR_avoid = 6 m the robots gather at the
  front; with the printed square root of (25) they cover about 0.43 of the circle, Section
  IV-B's "about half". Read by distance, they gather dR_avoid apart and cover only about a
  tenth of it (Section IV-B's rule would then need dR_avoid near 31 m;
  `swarmband.formations.propose(10, "arc")` gives that). See docs/errata.md, E20.
- **Moving centre.** The `paper-*` and `field-*` scenarios run (28) as printed: the paper adds
  nothing for a moving centre, and proposes "supplying the formation vector to each team
  member" only as a remedy (Section VI-C). Without it a formation whose centre moves drags its
  robots behind it (Section VI, observation 1): `paper-convoy`'s 40 robots trail the convoy,
  bunched behind it (band fraction 0.35 at the end, the robots' mean 28 m behind the centre),
  and `field-ellipse`'s four trail the centre by about 8 m (R* = 7 m) though they stay in the
  band. swarmband's centre-velocity term (`center.feedforward = true`, the schema's default,
  which the `even-*`, `skinny-line` and `obstacle-pass` scenarios keep) holds the convoy in
  the band in 10 of 10 seeds (the readings matrix below); `swarmband params NAME` lists it
  among a scenario's departures where it is on. Table III holds without it when gamma is read
  as printed (10 of 10 seeds), not when it is read as B / A (0 of 10: two of the five robots
  end outside the band, behind the centre).
- **Influx and failure (Table III).** The switch back to R* = 12 m happens one communication
  timeout after the failure, counted from the last broadcast heard (broadcast period 0.5 s,
  timeout 3 s: about 2.6 s after the failure).
- **Field ellipse (Table IV).** The band flow N_perp is off: four robots on a 44 m circle
  spread by repulsion alone, while with N_perp on they bunch at the front of the moving
  formation and, switched off as the centre starts to move, two of them pass within 0.8
  dR_avoid (seed 5). With it off and (28) as printed, in 9 of seeds 0-9 the robots stay in
  the band and at least 0.8 dR_avoid apart, despite 1 m GPS noise and 5 % packet loss, but
  trailing the centre (center_lag about 8 m); with the centre-velocity term they are in the
  band by 34 s and never closer than 0.92 dR_avoid afterwards.
- **Convoy (Section V-C).** The paper gives no parameter table for the convoy; the enclosing
  ellipse is the convoy's extent along and across its direction of travel plus a 15 m margin,
  and dR_avoid is re-chosen every step as 90 % of the bound (29) for the current ellipse. The
  ellipse turns circular in the turn as Fig. 15 shows, but (28) alone does not carry the 40
  robots around the convoy as Fig. 14 shows: they trail it, bunched behind (a shortfall,
  measured over 10 seeds in the matrix below); with the centre-velocity term they surround it
  (`--set center.feedforward=true`; `even-convoy` also spreads them evenly).
- **Leader-follower line (Table IV).** The paper does not say how a beta robot follows its
  predecessor, only that it "stays at a minimum specified distance away", nor what that
  distance is: 10 m is the result of its Fig. 18, taken here as the input
  (`leader_follower.spacing`). swarmband pulls each beta with the line field (30) of a circle
  of R* = 10 m around its predecessor (pull in from outside only), so it trails about 10 m
  behind.
- **Field experiments (Section VI).** The paper announces "three different sets of field
  experiments" and describes two, the ellipse (VI-A) and the line (VI-B); the third is not
  described, and has no scenario here.
- **The centre over the radio (Section VI-A).** "This coordinate is a function of time, which
  all robots periodically receive": `field-ellipse` receives the centre as a broadcast
  (`center.broadcast = true`) at its comms period (0.2 s), latency (0.1 s) and loss (5 %) and
  steers to the newest one it has. At 0.5 m/s that costs little (center_lag within 0.05 m of
  an exactly known centre on seeds 0-2); a radio 10 s apart with 2 s latency leaves the swarm
  more than 2 m further behind (`tests/test_radio.py`).
- **The skinny-ellipse line (Section IV-C, (30), Fig. 9).** The paper prints no parameters;
  `skinny-line` takes 8 unicycles, R* = 20 m, dR_out = 1 m, dR_avoid 4.5 m on a centre moving
  at 1 m/s. The robots settle along the major axis on alternate sides of it, about 0.65 B off
  the path: with gamma 0.02 (B = 0.4 m) a line with a small zigzag, with gamma 0.3 (B = 6 m)
  two offset rows, the paper's "offset line". The zigzag the paper attributes to overshooting
  the path appears in time in one robot only, and small: one robot (on seed 0 the last of
  the line, trailing beyond R* behind the centre) crosses the path about twice a second,
  0.05-0.06 m (0.15 B) to either side, while the other seven hold their side (seeds 0-4). With
  Ackermann cars (`--set swarm.vehicle=ackermann`) one or two robots cross it about once a
  second, up to 0.19-0.29 m off it, and none on seed 4. The row's crossings count a side
  only beyond 0.1 B of the path.
- **Obstacles (Section IV-C, Section VI observation 3).** `[[obstacles]]` are discs avoided
  with S_avoid (25) measured from their edge (the paper's point obstacle is radius 0). With
  the members' kappa = 1 the push at the edge only balances the band attraction and robots
  enter a 6 m disc by about 1 m; Section IV-C's "tuning kappa ... ensures that the collision
  avoidance field dominates", so an obstacle carries its own kappa (3 in `obstacle-pass`).
  Passing such a disc on its band, the swarm's centroid leaves the formation centre by 8 m on
  average (0.5 m before, 0.01 m after): the paper's "large static obstacles will also cause
  deviations from the desired formation", measured.
- **Several surfaces (an extension; Section I: "multiple surfaces could be used to create more
  complicated formations", and Section VII's future work).** The paper's (5) weighs the fields
  of one surface; it uses one surface and prints no experiment with more.
  `[[surfaces]]` gives each surface its own parameters, offset and turn in the formation frame
  and its robots; (5)'s weights are memberships (w = 1 for a robot's own surface, 0 for the
  others). Equal weights would not do: the plain sum of two concentric rings' fields has its
  only stable zero between the two bands, so robots would settle on neither
  (`tests/test_surfaces.py`). With membership weights and N_perp switched off at 20 s, each
  ring of `surfaces-rings` spreads evenly with its own robots, and the two ellipses of
  `surfaces-pair` stay spread while their centre moves and turns (after the 90-degree turn at
  t = 120 s the robots are all back in their bands about 40 s later). Each surface is measured
  on its own (`metrics.json` "surfaces"); the run's spacing_cv is the worst surface's. The
  robots of one surface repel those of another as any neighbour; the compiled path runs the
  pair sums compiled and the per-robot surface terms in NumPy.
- **Holes (Section IV-C: a swarm small for its ring "may not uniformly be distributed").**
  `even-holes` fails a quarter of an even ring of 20 at once (t = 60 s). Over seeds 0-9, the
  paper's field (`formation.spacing = "paper"`) with N_perp switched off at 40 s, as Section
  V-A does once the ring is spread: spacing_cv 0.19 (0.04-0.59) before the failures, 0.50 just
  after, 0.15 (0.03-0.42) at 150 s, the largest gap 1.5 (1.05-2.5) even gaps: it refills the
  hole, in most seeds nearly evenly. With N_perp left on, the band flow bunches the robots at
  the front and the holes stay (spacing_cv 1.08, 0.97-1.16, the largest gap 5 even gaps). The
  even mode closes them in 5-7 s (spacing_cv 0.000). Reproduce:
  `--set formation.spacing=paper --set formation.perp_until=40` on `swarmband run even-holes`.
"""


READINGS_HEAD = """
## The readings of the ambiguous equations

Where the printed text admits more than one consistent reading, each is selectable:
`[formation] reading = {{ avoid = "...", gamma = "..." }}` (or `--set
formation.reading.avoid=...`). `avoid`: S_avoid (25) of the distance, half strength at
dR_avoid (`distance`, swarmband's, E6/E18); with the printed square root of r_avoid, its sign
corrected, half strength at dR_avoid^2 (`sqrt`); centred at 0 so that S_avoid(dR_avoid) = eps as
(27) is solved (`uncentred`). `gamma`: Table I's B / A (`ratio`, swarmband's, E1); (4), (15),
(16)'s x^2 + gamma^2 y^2 (`printed`, B = R* / gamma); (1)'s x^2 + gamma y^2 (`surface`,
B = R* / sqrt(gamma)). Every experiment below runs the paper's printed parameters; each cell
is the number of seeds (0-{seeds_last}) in which the claim holds, with seed 0's numbers.

"""

#: Per experiment: the reading its printed numbers reproduce in the matrix, and the others.
DECISIONS: list[tuple[str, str, str]] = [
    (
        '`paper-ellipse` (Table II)',
        '`sqrt` with gamma `printed` (or `surface`): 7/10 spread evenly',
        '`distance`, `uncentred`: 0/10 (cv 0.6-1.2)',
    ),
    (
        '`paper-circle` (Table II)',
        'none reliably: `sqrt` 2/10 (even, but slow: the last robots in the band after 45 s)',
        '`distance`, `uncentred`: 0/10',
    ),
    (
        '`paper-arc` (Table II)',
        '`sqrt`: 10/10, about 0.44 of the circle covered',
        '`distance` 0.10, `uncentred` 0.01 of it',
    ),
    (
        '`paper-influx` (Table III)',
        '`distance`: 10/10; with gamma `printed` or `surface` also (28) as printed, without'
        ' the centre-velocity term',
        'gamma `ratio` without the term 0/10 (robots left behind the moving centre); `sqrt`'
        ' at most 4/10',
    ),
    (
        '`paper-convoy` (Section V-C)',
        '`distance` with the centre-velocity term: 10/10',
        'without it 0/10 (band 0.35); `sqrt` 0/10; `uncentred` touches',
    ),
    (
        '`field-ellipse` (Table IV)',
        '`distance`: 10/10 (9/10 without the centre-velocity term)',
        '`sqrt` 0/10 (out of the band); `uncentred` closer than 0.8 dR_avoid',
    ),
    (
        '`field-line` (Table IV)',
        '`distance` (or `uncentred`): 10/10 with or without the term',
        '`sqrt` 0/10 (13 m and 29 m apart)',
    ),
]


READINGS_NOTES_TEMPLATE = """
**The readings as a hypothesis about the authors' code.** No single reading makes every printed
table work, and the pattern over 10 seeds per cell is not random: the static formations of
Section V-A (Table II) are reproduced by the printed square root, the moving and changing ones
(Table III, the convoy of Section V-C, the field tests of Table IV) by the reading by distance.
With the printed square root and gamma as printed in (4), dR_avoid^2 is about 0.83 of the
perimeter per robot in Table II's ellipse and in both stages of Table III, which suggests the
simulations and the field tests may have run different code. Per experiment:

{decisions}

The printed square root (`sqrt`) is half strength at dR_avoid^2 (19 m for dR_avoid = 4.4 m): it
spreads the printed ellipse and covers about half the arc's circle, as Section IV-B says, but
breaks the runs whose neighbours are close by, and it makes S_avoid depend on the unit of length
(E6). The `uncentred` form of (27) is half strength at contact: robots bunch and the convoy's
members touch. The gamma readings change which ellipse the printed parameters draw (E1); with
the reading by distance they decide only whether Table III holds without the centre-velocity
term.

**Each `paper-*` and `field-*` scenario runs the reading its numbers reproduce** (the last
column), and (28) as printed: the paper adds no centre-velocity term to any experiment (it
proposes one in Section VI-C as a remedy), so none of them does; the convoy then misses its
claim, which the row above says. **swarmband's default stays `avoid = "distance"`, `gamma =
"ratio"`** for everything else (the most claims held in the matrix, and the only S_avoid
reading whose strength does not depend on the unit of length; `ratio` is the gamma Table I and
the text define), with the centre-velocity term where the centre moves (`tuned-*`, `even-*`,
`skinny-line`, `obstacle-pass`, `surfaces-*`). `swarmband params NAME --json` states each
scenario's reading and what it adds to the paper's equations (`"reading"`, `"departures"`).
Where a printed dR_avoid is too short for an even spread under the default, re-choose it
within the bound (29) (`tuned-ellipse`, `tuned-circle`, `formation.dR_avoid_fill`) or use the
even-spacing mode (docs/spacing.md).
"""

#: How each scenario runs, from that evidence (its TOML file says the same).
RUNS_AS = {
    "paper-ellipse": "`sqrt`, gamma `printed`",
    "paper-circle": "`sqrt`, gamma `printed` (Table II's reading: one code for one table)",
    "paper-arc": "`sqrt`, gamma `printed`",
    "paper-influx": "`distance`, gamma `printed`; (28) alone",
    "paper-convoy": "`distance`; (28) alone (a shortfall: the robots trail the convoy)",
    "field-ellipse": "`distance`; (28) alone",
    "field-line": "`distance`; (28) alone",
}

READINGS_NOTES = READINGS_NOTES_TEMPLATE.format(decisions="\n".join(
    ["| experiment | the reading its printed numbers reproduce (10 seeds) | what the others give "
     "| the scenario runs |", "|---|---|---|---|"]
    + [f"| {a} | {b} | {c} | {RUNS_AS[a.split('`')[1]]} |" for a, b, c in DECISIONS]
))


PERP_HEAD = """
## N_perp switched off as Section V-A says

"The N_perp field is utilized until the robots are equally dispersed, and then, it is turned
off". The paper gives no test; `[formation] perp_until = "dispersed"` reads its words: N_perp
off at the first step where every robot is in the band and the gaps along R* are even to
spacing_cv 0.1 (on an arc, the gaps between its robots). Section V-A's experiments, seeds
0-{seeds_last}, each cell as in the matrix above:

"""

PERP_NOTES = """
Read literally, the rule almost never fires for the ellipse and the circle, under either
reading (in none of the 20 runs of the ellipse, in 1 of the 20 of the circle): with N_perp on,
SGN turns the flow towards the front on both sides, so the robots bunch there and are not
equally dispersed while it is on (the ellipse ends with spacing_cv 1.75 under the default
reading, seed 0). It fires in every run of the arc, whose robots gather evenly apart at the
front. So for the ellipse and the circle the paper must have switched N_perp off by some other
test, or by hand; their scenarios keep a fixed time (`formation.perp_until = 20`, which
`swarmband params` lists among their departures). `paper-arc` takes the rule: once its robots
are equally dispersed at the front, N_perp goes off and, under the printed square root, they
spread over about 0.44 of the circle.
"""


if __name__ == "__main__":
    main()

