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
from pathlib import Path

import numpy as np

import swarmband
import swarmband.scenarios as S
from swarmband.metrics import all_metrics, final_arc_spacing, member_distances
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
    return {"mean distance from the path at the end (m)": float(np.abs(y).mean()),
            "share of neighbours on opposite sides": float(np.mean(side[1:] != side[:-1])),
            "length of the line (m)": float(np.ptp(x))}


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
     "robots gather on the front of a circle of R* = 100 m, spaced by dR_avoid",
     ["band_fraction_final", "front_fraction", "collisions"], _arc),
    ("paper-influx", "Table III, Fig. 13",
     "5 join at t3: R* 12 -> 24; they fail at t8; the rest notice after a timeout, back to 12",
     ["band_fraction_final", "collisions"], _influx),
    ("paper-convoy", "Section V-C, Figs. 14-15",
     "40 robots surround a 3-vehicle convoy; the ellipse turns circular as the convoy bunches",
     ["band_fraction_final", "collisions", "spacing_cv"], _convoy),
    ("skinny-line", "Section IV-C, (30), Fig. 9 (gamma 0.02)",
     "a small gamma gives a zigzag line, a large one an offset line (run with gamma 0.3)",
     ["band_fraction_final", "collisions"], _skinny),
    ("obstacle-pass", "Section VI, observation 3 (a large static obstacle)",
     "large static obstacles cause deviations of the swarm's centre from the formation's",
     ["band_fraction_final", "collisions", "spacing_cv"], _obstacle),
    ("field-ellipse", "Table IV ellipse, Fig. 17",
     "4 Ackermann UGVs with GPS hold an ellipse around a moving centre, dR_avoid apart",
     ["band_fraction_final", "time_to_band", "collisions", "min_separation", "center_lag"], _std),
    ("field-line", "Table IV line, Figs. 18-19",
     "3 UGVs, leader-follower, end up about 10 m apart in a line",
     ["collisions", "min_separation_all"], _line),
]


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
        rows.append(f"| `{name}` | {source} | {claim} | {measured} |")
        print(f"{name}: {time.time() - t0:.1f} s")
    head = HEADER.format(
        version=swarmband.__version__, seeds=args.seeds, seeds_last=args.seeds - 1
    )
    figures = (
        "\n## The paper's figures\n\nEvery figure of the paper that shows a result, drawn by "
        "`.venv/bin/python scripts/figures.py` (seed 0) into `docs/figures/paper/`:\n\n"
        + index_table(FIGURES, "figures/paper") + "\n"
    )
    text = head + "\n".join(rows) + "\n" + NOTES + figures
    args.out.write_text(text, encoding="utf-8")
    print(f"wrote {args.out}")


HEADER = """# Reproduction of the paper's experiments

Generated by `scripts/reproduction.py` (swarmband {version}, seeds 0-{seeds_last}); do not edit
by hand, run `.venv/bin/python scripts/reproduction.py` to refresh it. Each row is a built-in
scenario (`swarmband run NAME --out DIR`); values are the mean over {seeds} seeds with the range
in brackets. Metric names are those of DESIGN.md (see `swarmband.metrics`).

| scenario | paper | the paper's claim | swarmband measures |
|---|---|---|---|
"""

NOTES = """
## Where the paper's own parameters do not give the claimed behaviour

- **Ellipse and circle spacing (Table II).** `paper-ellipse` and `paper-circle` run the
  printed parameters (what `swarmband params` shows). With the printed dR_avoid (4.4 m for
  the ellipse, 3 m for the circle) every robot reaches the band and none collide, but the
  spread is uneven: the repulsion, half-strength at dR_avoid and
  negligible beyond 2 dR_avoid, does not reach neighbours that are perimeter / N = 11.6 m apart,
  so robots stay where they landed once N_perp is switched off. An even ring needs dR_avoid
  close to the bound (29) itself; `tuned-ellipse` and `tuned-circle` use 90 % of it (10.5 m,
  6.8 m) and the N_perp switch-off of Section V-A at t = 20 s, and the spread becomes even
  (spacing_cv about 0.02). The price: the stronger repulsion slows the last robot to arrive
  when it must squeeze in between robots already in the band; over seeds 0-39, 36 runs have
  every robot in the band by t = 45 s and the other four by t = 56 s
  (`tests/test_scenarios.py::test_table2_ellipse_in_band_by_45_s_on_the_slow_seeds`, an
  expected failure that documents it).
- **Arc (Table II).** With R* = 100 m, N = 10 and dR_avoid = 6 m the robots do gather at the
  front, about dR_avoid apart, but they cover only about a tenth of the perimeter, not half
  (Section IV-B's rule would need dR_avoid near 31 m; `swarmband.formations.propose(10, "arc")`
  gives that). See docs/errata.md, E20.
- **Moving centre.** A formation whose centre moves drags its robots behind it (Section VI,
  observation 1): on the waypoint path of `paper-influx` at 0.5 m/s, without help, 2 of 5 robots
  end outside the band, behind the centre. swarmband adds the centre's velocity to each robot's
  command (`center.feedforward = true`, the default), the remedy the paper proposes in Section
  VI-C ("supplying the formation vector to each team member"); set it to false to see the lag.
- **Influx and failure (Table III).** The switch back to R* = 12 m happens one communication
  timeout after the failure, counted from the last broadcast heard (broadcast period 0.5 s,
  timeout 3 s: about 2.6 s after the failure).
- **Field ellipse (Table IV).** The band flow N_perp is off: four robots on a 44 m circle
  spread by repulsion alone, while with N_perp on they bunch at the front of the moving
  formation and, switched off as the centre starts to move, two of them pass within 0.8
  dR_avoid (seed 5). With it off, over seeds 0-9 the robots are in the band by 34 s and never
  closer than 0.92 dR_avoid afterwards, despite 1 m GPS noise and 5 % packet loss.
- **Convoy (Section V-C).** The paper gives no parameter table for the convoy; the enclosing
  ellipse is the convoy's extent along and across its direction of travel plus a 15 m margin,
  and dR_avoid is re-chosen every step as 90 % of the bound (29) for the current ellipse.
- **Leader-follower line (Table IV).** The paper does not say how a beta robot follows its
  predecessor; swarmband pulls it with the line field (30) of a circle of R* = 10 m around the
  predecessor (pull in from outside only), so each beta trails about 10 m behind.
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
  the path does not appear in time with swarmband's vehicle models: the robots hold their
  side (no path crossings in the last 100 s, cars included).
- **Obstacles (Section IV-C, Section VI observation 3).** `[[obstacles]]` are discs avoided
  with S_avoid (25) measured from their edge (the paper's point obstacle is radius 0). With
  the members' kappa = 1 the push at the edge only balances the band attraction and robots
  enter a 6 m disc by about 1 m; Section IV-C's "tuning kappa ... ensures that the collision
  avoidance field dominates", so an obstacle carries its own kappa (3 in `obstacle-pass`).
  Passing such a disc on its band, the swarm's centroid leaves the formation centre by 8 m on
  average (0.5 m before, 0.01 m after): the paper's "large static obstacles will also cause
  deviations from the desired formation", measured.
- **Holes (Section IV-C: a swarm small for its ring "may not uniformly be distributed").**
  `even-holes` fails a quarter of an even ring of 20 at once: the paper's field leaves the
  holes (spacing_cv about 1.1, the largest gap 5 even gaps); the even mode closes them in
  5-7 s.
"""

if __name__ == "__main__":
    main()
