"""Draw docs/spacing.md's figures: the paper's controller and the even mode on the same seeds.

Run from the repository root:  MPLBACKEND=Agg .venv/bin/python scripts/spacing_figures.py

- ``docs/figures/spacing-compare.png``: the end of each experiment (the untuned circle, the
  influx, the convoy on its straight, the arc), ``spacing = "paper"`` above, ``"even"`` below,
  same scenario and seed;
- ``docs/figures/spacing-cv.png``: spacing_cv over time for the same pairs of runs;
- ``docs/figures/spacing-goal-table.png`` (when ``benchmarks/spacing.py`` has left its
  sweeps in ``sweeps/spacing``): the distribution of each ring's spacing_cv over its seeds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import swarmband as sb
from swarmband.metrics import spacing_cv
from swarmband.plot._common import apply_view, new_figure, save, step_box
from swarmband.plot._scene import Scene

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"

#: (title, the paper's run, the even run, overrides for both): each pair differs only in
#: ``formation.spacing`` (and the arc's ``arc_fraction``).
CASES = [
    ("untuned circle, 25 unicycles", ("even-circle", {"formation.spacing": "paper"}),
     "even-circle", {"sim.duration": 150.0}),
    ("influx (Table III): 5 join at 60 s, fail at 160 s", ("paper-influx", {}), "even-influx",
     {"sim.dt": 0.1}),
    ("convoy, 40 robots, on the straight", ("paper-convoy", {}), "even-convoy",
     {"sim.duration": 200.0}),
    ("arc (Section IV-B)", ("paper-arc", {}), "even-arc", {"sim.duration": 150.0}),
]  # fmt: skip


def runs() -> list[tuple[str, sb.RunResult, sb.RunResult]]:
    out = []
    for label, (paper, extra), name, over in CASES:
        even = sb.simulate(name, over)
        ref = sb.simulate(paper, {**over, **extra})
        out.append((label, ref, even))
        print(f"{label}: paper spacing_cv {ref.metrics['spacing_cv']:.3f}, even "
              f"{even.metrics['spacing_cv']:.3f}", flush=True)  # fmt: skip
    return out


def compare(pairs: list[tuple[str, sb.RunResult, sb.RunResult]]) -> Path:
    fig = new_figure((4.2 * len(pairs), 8.6))
    for col, (label, ref, even) in enumerate(pairs):
        for row, (mode, res) in enumerate((("paper", ref), ("even", even))):
            tr = res.trajectory
            k = tr.n_steps - 1
            ax = fig.add_subplot(2, len(pairs), row * len(pairs) + col + 1)
            Scene(ax, tr).update(k)
            apply_view(ax, step_box(tr, k).padded(), 1.0)
            m = res.metrics
            extra = (f"arc_gap_ratio {m['arc_gap_ratio']:.2f}, cover {m['arc_coverage']:.2f}"
                     if "arc" in label else f"spacing_cv {m['spacing_cv']:.3f}")  # fmt: skip
            ax.set_title(f"{label}\nspacing = \"{mode}\": {extra}", fontsize="small")
            ax.grid(True, lw=0.4, alpha=0.4)
    fig.suptitle("the paper's field (28) (top) and the even-spacing controller (bottom), "
                 "same scenario and seed, at the end")  # fmt: skip
    return save(fig, FIGURES / "spacing-compare.png")


def cv_over_time(pairs: list[tuple[str, sb.RunResult, sb.RunResult]]) -> Path:
    fig = new_figure((10.0, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for (label, ref, even), color in zip(pairs[:3], ("C0", "C1", "C2"), strict=False):
        for res, ls, mode in ((ref, "--", "paper"), (even, "-", "even")):
            tr = res.trajectory
            ks = np.arange(tr.n_steps)
            cv = [spacing_cv(tr, int(k)) for k in ks]
            ax.plot(tr.t, cv, ls=ls, color=color, lw=1.2, label=f"{label} ({mode})")
    ax.axhline(0.05, color="grey", lw=0.8, ls=":", label="goal 0.05")
    ax.set_yscale("log")
    ax.set_ylim(1e-4, 3.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("spacing_cv")
    ax.grid(True, which="both", lw=0.3, alpha=0.4)
    ax.legend(fontsize="x-small", ncols=2)
    ax.set_title("spacing_cv over time: the paper's field (dashed) and the even mode (solid)")
    return save(fig, FIGURES / "spacing-cv.png")


def goal_table(sweeps: Path) -> Path | None:
    import pandas as pd

    def order(part: Path) -> tuple[int, float, str]:  # ring-n25-g0.3-unicycle: by N, gamma
        n, g, vehicle = part.name.removeprefix("ring-").split("-")
        return int(n[1:]), float(g[1:]), vehicle

    rows = []
    for part in sorted(sweeps.glob("ring-*"), key=order):
        f = part / "runs.parquet"
        if f.exists():
            df = pd.read_parquet(f)
            rows.append((part.name.removeprefix("ring-"), df["spacing_cv"].to_numpy()))
    if not rows:
        return None
    fig = new_figure((12.0, 0.22 * len(rows) + 1.5))
    ax = fig.add_subplot(1, 1, 1)
    for i, (_, cv) in enumerate(rows):
        v = np.where(np.isfinite(cv), cv, 10.0)
        ax.plot(np.maximum(v, 1e-5), np.full(v.size, i), "|", ms=7, alpha=0.6, color="C0")
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=6)
    ax.set_xscale("log")
    ax.axvline(0.05, color="C3", lw=0.8, ls=":", label="goal 0.05")
    ax.axvline(0.08, color="C1", lw=0.8, ls=":", label="goal 0.08 (N = 200)")
    ax.set_xlabel("spacing_cv at the end (one mark per seed; 1e-5 and below drawn at 1e-5)")
    ax.legend(fontsize="small")
    ax.set_title("the goal table's rings: spacing_cv over the seeds of each cell")
    return save(fig, FIGURES / "spacing-goal-table.png")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweeps", type=Path, default=ROOT / "sweeps" / "spacing")
    ap.add_argument("--only-table", action="store_true")
    a = ap.parse_args()
    FIGURES.mkdir(parents=True, exist_ok=True)
    if not a.only_table:
        pairs = runs()
        print(compare(pairs))
        print(cv_over_time(pairs))
    t = goal_table(a.sweeps)
    if t is not None:
        print(t)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
