"""``swarmband sweep --goal``: which goals hold per grid cell.

Parsing (every kind of bad goal is one line, before anything runs), the holds / met logic on
hand-built tables through the report functions, resuming a folder with other goals, and one
small real sweep through the command line (paper-circle for 5 s, one local worker).
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import swarmband.metrics
from cli_output import one_line
from swarmband.cli import app
from swarmband.sweep import Goal, SweepError, SweepSpec, parse_goal, parse_goals, plan_sweep
from swarmband.sweep import goals as goals_mod
from swarmband.sweep import report as report_mod
from test_sweep import _descendants

runner = CliRunner()
SHORT: dict[str, Any] = {"sim.duration": 2.0, "sim.dt": 0.1}


# -- parsing ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "metric", "op", "value", "expr"),
    [
        ("spacing_cv<=0.05", "spacing_cv", "<=", 0.05, "spacing_cv<=0.05"),
        ("collisions<=0", "collisions", "<=", 0.0, "collisions<=0"),
        (" time_to_band <= 60 ", "time_to_band", "<=", 60.0, "time_to_band<=60"),
        (
            "band_fraction_final>=0.95",
            "band_fraction_final",
            ">=",
            0.95,
            "band_fraction_final>=0.95",
        ),
        ("collisions==0", "collisions", "==", 0.0, "collisions==0"),
        ("min_separation>=1e-3", "min_separation", ">=", 0.001, "min_separation>=1e-3"),
        ("center_lag<=+.5", "center_lag", "<=", 0.5, "center_lag<=+.5"),
        ("front_fraction>=-1", "front_fraction", ">=", -1.0, "front_fraction>=-1"),
    ],
)
def test_a_goal_is_read_as_metric_comparison_and_number(
    text: str, metric: str, op: str, value: float, expr: str
) -> None:
    g = parse_goal(text)
    assert (g.metric, g.op, g.value, g.expr) == (metric, op, value, expr)
    assert parse_goals([text]) == (g,)


def test_goals_may_be_given_as_strings_tuples_a_mapping_or_goals() -> None:
    want = (parse_goal("spacing_cv<=0.05"), parse_goal("collisions<=0"))
    assert parse_goals(["spacing_cv<=0.05", "collisions<=0"]) == want
    as_tuples = parse_goals([("spacing_cv", "<=", 0.05), ("collisions", "<=", 0)])
    assert [g.expr for g in as_tuples] == ["spacing_cv<=0.05", "collisions<=0"]
    as_map = parse_goals({"spacing_cv": ("<=", 0.05), "collisions": ("<=", 0)})
    assert [g.expr for g in as_map] == ["spacing_cv<=0.05", "collisions<=0"]
    assert parse_goals(list(want)) == want
    assert parse_goals("spacing_cv<=0.05") == want[:1]
    assert parse_goals(None) == () and parse_goals([]) == ()


def test_the_metrics_are_read_when_a_goal_is_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    """A metric added to METRIC_NAMES (by another module, later) is a goal's metric at once;
    the list in the message is the current one."""
    with pytest.raises(SweepError, match="'brand_new' is not a metric"):
        parse_goal("brand_new<=1")
    monkeypatch.setattr(swarmband.metrics, "METRIC_NAMES", (*swarmband.metrics.METRIC_NAMES,
                                                             "brand_new"))  # fmt: skip
    assert parse_goal("brand_new<=1").metric == "brand_new"
    with pytest.raises(SweepError) as e:
        parse_goal("other<=1")
    assert str(e.value).endswith(", ".join(swarmband.metrics.METRIC_NAMES))


@pytest.mark.parametrize(
    ("goals", "says"),
    [
        (["spacing_cv<0.05"], "--goal 'spacing_cv<0.05': expected METRIC<=NUMBER, METRIC>=NUMBER"),
        (["spacing_cv=0.05"], "--goal 'spacing_cv=0.05': expected METRIC<=NUMBER"),
        (["spacing_cv"], "--goal 'spacing_cv': expected METRIC<=NUMBER"),
        (["<=0.05"], "--goal '<=0.05': expected"),
        (["spacing_cv<=0.05 extra"], "--goal 'spacing_cv<=0.05 extra': expected"),
        (["nope<=1"], "--goal 'nope<=1': 'nope' is not a metric; METRIC is one of"),
        (["spacing_cv<=abc"], "--goal 'spacing_cv<=abc': 'abc' is not a number"),
        (["spacing_cv<="], "--goal 'spacing_cv<=': '' is not a number"),
        (["spacing_cv<=nan"], "'nan' is not a number"),
        (["spacing_cv<=inf"], "'inf' is not a number"),
        (["spacing_cv<=1e999"], "'1e999' is not a finite number"),
        (["spacing_cv<=0.1<=2"], "'0.1<=2' is not a number"),
        (["spacing_cv<=1", "spacing_cv<=1.0"], "--goal 'spacing_cv<=1.0': given twice"),
        ([("spacing_cv", "<", 1)], "'<' is not allowed: the comparison is <=, >= or =="),
        ([("nope", "<=", 1)], "'nope' is not a metric"),
        ([("spacing_cv", "<=", float("nan"))], "nan is not a finite number"),
        ([("spacing_cv", "<=", "0.05")], "'0.05' is not a number"),
        ([("spacing_cv", "<=", True)], "True is not a number"),
        ({"spacing_cv": 0.05}, "--goal 'spacing_cv': give {metric: (op, number)}"),
        ([5], "goals: 5 is not allowed"),
        (5, "goals: 5 is not allowed"),
    ],
)
def test_a_bad_goal_is_one_line_naming_it_and_what_is_allowed(goals: Any, says: str) -> None:
    with pytest.raises(SweepError) as e:
        parse_goals(goals)
    msg = str(e.value)
    assert "\n" not in msg and says in msg, msg
    if "is not a metric" in says or says.endswith(": expected"):
        assert msg.endswith(", ".join(swarmband.metrics.METRIC_NAMES)), msg


def test_a_bad_goal_is_refused_before_the_sweep_is_checked_or_anything_written(
    tmp_path: Path,
) -> None:
    out = tmp_path / "sweep"
    with pytest.raises(SweepError, match="'nope' is not a metric"):
        plan_sweep("no-such-scenario", out, goals=["nope<=1"])  # not even the scenario's turn
    assert not out.exists()


# -- holds / met, from a hand-built table ------------------------------------------------------


def _spec(goals: list[str]) -> SweepSpec:
    return SweepSpec("paper-circle", {"swarm.n_robots": [4, 6, 8]}, [0, 1, 2], {}, "",
                     parse_goals(goals))  # fmt: skip


def _table(spec: SweepSpec, rows: list[tuple[int, int, str, dict[str, float]]]) -> pd.DataFrame:
    """``runs.parquet``-like rows: (cell index, seed, status, {metric: value})."""
    cells = spec.cells()
    out = []
    for i, seed, status, values in rows:
        row: dict[str, Any] = {"swarm.n_robots": cells[i].values["swarm.n_robots"], "seed": seed}
        for m in swarmband.metrics.METRIC_NAMES:
            row[m] = values.get(m, 0.0) if status == "ok" else math.nan
        row.update(status=status, error=None if status == "ok" else "boom", cell=cells[i].name,
                   elapsed_s=0.1)  # fmt: skip
        out.append(row)
    return pd.DataFrame(out)


GOALS = ["spacing_cv<=0.05", "time_to_band<=60", "collisions==0"]


def _hand_built() -> tuple[SweepSpec, pd.DataFrame, dict[str, Any]]:
    spec = _spec(GOALS)
    nan = math.nan
    df = _table(spec, [
        # c0: complete; spacing_cv on the bound holds; one never-settled run fails time_to_band
        (0, 0, "ok", {"spacing_cv": 0.01, "time_to_band": 10.0}),
        (0, 1, "ok", {"spacing_cv": 0.05, "time_to_band": nan}),
        (0, 2, "ok", {"spacing_cv": 0.04, "time_to_band": 59.0}),
        # c1: one failed run: incomplete, the successful runs still counted
        (1, 0, "ok", {"spacing_cv": 0.2, "time_to_band": 5.0}),
        (1, 1, "error", {}),
        (1, 2, "ok", {"spacing_cv": 0.03, "time_to_band": 5.0, "collisions": 2}),
        # c2: seed 2 missing: incomplete
        (2, 0, "ok", {"spacing_cv": 0.01, "time_to_band": 1.0}),
        (2, 1, "ok", {"spacing_cv": 0.01, "time_to_band": 1.0}),
    ])  # fmt: skip
    summary = goals_mod.add_goals(report_mod.summarise(spec, df, complete=False), spec, df)
    return spec, df, summary


def test_a_goal_holds_when_every_successful_run_meets_it_and_nan_meets_none() -> None:
    _, _, summary = _hand_built()
    assert summary["goals"] == GOALS
    keys = list(summary)
    assert keys.index("goals") == keys.index("overrides") + 1
    c0, c1, c2 = summary["cells"]
    assert c0["goals"] == {
        "spacing_cv<=0.05": {"holds": True, "met": 3, "runs": 3},
        "time_to_band<=60": {"holds": False, "met": 2, "runs": 3},
        "collisions==0": {"holds": True, "met": 3, "runs": 3},
    }
    assert c0["all_hold"] is False
    assert c1["goals"] == {
        "spacing_cv<=0.05": {"holds": None, "met": 1, "runs": 2},
        "time_to_band<=60": {"holds": None, "met": 2, "runs": 2},
        "collisions==0": {"holds": None, "met": 1, "runs": 2},
    }
    assert c1["all_hold"] is None and c1["failures"] == 1
    assert c2["missing"] == 1 and c2["all_hold"] is None
    assert {g["holds"] for g in c2["goals"].values()} == {None}
    assert [g["met"] for g in c2["goals"].values()] == [2, 2, 2]


def test_all_hold_in_a_complete_cell_and_no_goals_decide_nothing() -> None:
    spec = _spec(["spacing_cv<=0.05"])
    df = _table(spec, [(i, s, "ok", {"spacing_cv": 0.01}) for i in range(3) for s in range(3)])
    summary = goals_mod.add_goals(report_mod.summarise(spec, df, complete=True), spec, df)
    assert [c["all_hold"] for c in summary["cells"]] == [True, True, True]
    assert goals_mod.goal_text(summary["cells"][0]["goals"]["spacing_cv<=0.05"]) == "yes (3/3)"
    assert "Goals missed: none (every goal holds in every cell)." in goals_mod.goals_markdown(
        summary
    )
    bare = _spec([])
    plain = goals_mod.add_goals(report_mod.summarise(bare, df, complete=True), bare, df)
    assert plain["goals"] == [] and {c["all_hold"] for c in plain["cells"]} == {None}
    assert all(c["goals"] == {} for c in plain["cells"])
    assert goals_mod.summary_markdown(plain) == report_mod.summary_markdown(plain)


def test_meets_compares_as_written_and_nan_never_meets() -> None:
    v = np.array([0.0, 0.05, 0.051, math.nan, -1.0])
    assert list(goals_mod.meets(parse_goal("spacing_cv<=0.05"), v)) == [1, 1, 0, 0, 1]
    assert list(goals_mod.meets(parse_goal("spacing_cv>=0.05"), v)) == [0, 1, 1, 0, 0]
    assert list(goals_mod.meets(parse_goal("spacing_cv==0"), v)) == [1, 0, 0, 0, 0]
    g = parse_goal("time_to_band<=60")
    assert g.meets(60.0) and not g.meets(60.5) and not g.meets(math.nan)


def test_summary_md_has_a_column_per_goal_and_a_line_of_the_missed_ones(tmp_path: Path) -> None:
    _, _, summary = _hand_built()
    summary["cells"][1]["errors"] = ["boom"]
    goals_mod.write_summary(tmp_path, summary)
    md = (tmp_path / "summary.md").read_text()
    assert json.loads((tmp_path / "summary.json").read_text())["cells"][1]["goals"][
        "spacing_cv<=0.05"
    ] == {"holds": None, "met": 1, "runs": 2}
    lines = md.splitlines()
    head = lines.index("| cell | spacing_cv<=0.05 | time_to_band<=60 | collisions==0 | all hold |")
    assert lines[head + 1] == "|---|---|---|---|---|"
    assert lines[head + 2] == "| swarm.n_robots=4 | yes (3/3) | no (2/3) | yes (3/3) | no |"
    assert lines[head + 3] == (
        "| swarm.n_robots=6 | incomplete | incomplete | incomplete | incomplete |"
    )
    assert lines[head + 4].startswith("| swarm.n_robots=8 | incomplete |")
    assert "Goals missed: swarm.n_robots=4: time_to_band<=60 (2/3)." in lines
    assert "Incomplete (failed or missing runs): swarm.n_robots=6; swarm.n_robots=8." in lines
    # The goals come after the cells' table, before the errors.
    assert md.index("## Goals") < md.index("## Errors") and "- c1-n_robots=6: boom" in md
    assert md.index("| cell | runs |") < md.index("## Goals")


# -- sweep.toml: other goals resume the folder --------------------------------------------------


def test_other_goals_resume_the_folder_and_replace_the_recorded_ones(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    first = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT,
                       goals=["spacing_cv<=0.05"])  # fmt: skip
    assert not first.resuming and not first.goals_changed
    first.run(stop=lambda: True)  # stopped before the cluster starts: writes, runs nothing
    assert tomllib.loads((out / "sweep.toml").read_text())["goals"] == ["spacing_cv<=0.05"]

    same = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT,
                      goals=["spacing_cv<=0.05"])  # fmt: skip
    assert same.resuming and not same.goals_changed

    other = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT,
                       goals=[("collisions", "<=", 0), "time_to_band<=60"])  # fmt: skip
    assert other.resuming and other.goals_changed
    df = other.run(stop=lambda: True)
    recorded = tomllib.loads((out / "sweep.toml").read_text())
    assert recorded["goals"] == ["collisions<=0", "time_to_band<=60"]
    assert recorded["seeds"] == [0, 1] and recorded["overrides"] == SHORT
    summary = json.loads((out / "summary.json").read_text())
    assert summary["goals"] == ["collisions<=0", "time_to_band<=60"]
    (cell,) = summary["cells"]
    assert cell["all_hold"] is None and cell["missing"] == 2
    assert cell["goals"]["collisions<=0"] == {"holds": None, "met": 0, "runs": 0}
    assert df.attrs["goals"] == summary["goals"] and df.attrs["all_hold"] == {"c0": None}

    # Resumed without goals, the recorded ones stay; an explicit [] clears them.
    kept = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT)
    assert kept.resuming and not kept.goals_changed
    assert [g.expr for g in kept.spec.goals] == ["collisions<=0", "time_to_band<=60"]
    cleared = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT, goals=[])
    assert cleared.goals_changed and cleared.spec.goals == ()

    # Goals loosen no other check: other seeds are still another sweep.
    with pytest.raises(SweepError, match="holds another sweep: seeds 0-2"):
        plan_sweep("paper-circle", out, seeds="0-2", overrides=SHORT, goals=["collisions<=0"])
    assert tomllib.loads((out / "sweep.toml").read_text())["goals"] == recorded["goals"]


def test_a_recorded_goal_that_cannot_be_read_does_not_block_the_folder() -> None:
    text = _spec(["spacing_cv<=0.05"]).to_toml()
    assert SweepSpec.from_toml(text).goals == parse_goals(["spacing_cv<=0.05"])
    broken = text.replace('"spacing_cv<=0.05"', '"spacing_cv<<0.05", "renamed_metric>=1"')
    assert [g.expr for g in SweepSpec.from_toml(broken).goals] == ["renamed_metric>=1"]
    assert SweepSpec.from_toml(broken).differences(_spec([])) == []


# -- a real sweep through the command line ------------------------------------------------------


def _expected(rows: list[dict[str, Any]], goal: Goal, n: int) -> dict[str, Any]:
    mine = [r for r in rows if r["swarm.n_robots"] == n and r["status"] == "ok"]
    met = sum(1 for r in mine if goal.meets(math.nan if r[goal.metric] is None
                                            else float(r[goal.metric])))  # fmt: skip
    return {"holds": met == len(mine), "met": met, "runs": len(mine)}


def test_the_command_says_which_goals_hold_per_cell(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    base = ["sweep", "paper-circle", "--out", str(out), "--grid", "swarm.n_robots=4,6",
            "--seeds", "0-1", "--set", "sim.duration=5", "--no-figures"]  # fmt: skip
    goals = ["spacing_cv<=0.55", "collisions<=0", "time_to_band<=60"]
    before = _descendants()
    res = runner.invoke(app, [*base, "--workers", "1", *[a for g in goals for a in ("--goal", g)]])
    assert res.exit_code in (0, 3), res.output  # 3: a goal is missed in some cell
    assert "4 of 4 runs" in res.stdout and "goals (spacing_cv<=0.55, " in res.stdout

    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["goals"] == goals
    md = (out / "summary.md").read_text().splitlines()
    head = md.index("| cell | " + " | ".join(goals) + " | all hold |")
    for i, (cell, n) in enumerate(zip(summary["cells"], (4, 6), strict=True)):
        want = {g: _expected(rows, parse_goal(g), n) for g in goals}
        assert cell["goals"] == want, (n, cell["goals"])
        assert cell["all_hold"] is all(w["holds"] for w in want.values())
        texts = [("yes" if w["holds"] else "no") + f" ({w['met']}/2)" for w in want.values()]
        assert md[head + 2 + i] == (
            f"| swarm.n_robots={n} | " + " | ".join(texts)
            + f" | {'yes' if cell['all_hold'] else 'no'} |"
        )  # fmt: skip
    # A run that never settled in 5 s (time_to_band NaN) does not meet time_to_band<=60.
    for cell, n in zip(summary["cells"], (4, 6), strict=True):
        never = [r for r in rows if r["swarm.n_robots"] == n and math.isnan(r["time_to_band"])]
        assert cell["goals"]["time_to_band<=60"]["met"] <= 2 - len(never)
    missed = [c for c in summary["cells"] if c["all_hold"] is False]
    assert res.exit_code == (3 if missed else 0), res.output
    assert any(line.startswith("Goals missed: ") for line in md)
    assert bool(missed) == any(line.startswith("Goals missed: swarm.n_robots=") for line in md)

    # Other goals: nothing runs again, the summary and sweep.toml take the new goals.
    again = runner.invoke(app, [*base, "--goal", "collisions<=0"])
    assert again.exit_code in (0, 3), again.output
    assert "0 ran now, 4 from an earlier call" in again.stdout
    assert tomllib.loads((out / "sweep.toml").read_text())["goals"] == ["collisions<=0"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["goals"] == ["collisions<=0"]
    for cell, n in zip(summary["cells"], (4, 6), strict=True):
        assert cell["goals"] == {"collisions<=0": _expected(rows, parse_goal("collisions<=0"), n)}
    held = all(c["all_hold"] for c in summary["cells"])
    assert again.exit_code == (0 if held else 3), again.output
    assert "| cell | collisions<=0 | all hold |" in (out / "summary.md").read_text()

    # A bad goal: exit 2, one line, the folder as it was; a new folder is not made.
    recorded = (out / "sweep.toml").read_text()
    bad = runner.invoke(app, [*base, "--goal", "spacing_cv<0.05"])
    assert bad.exit_code == 2, bad.output
    line = one_line(bad.stderr)
    assert "--goal 'spacing_cv<0.05': expected METRIC<=NUMBER" in line
    assert (out / "sweep.toml").read_text() == recorded
    fresh = tmp_path / "fresh"
    bad = runner.invoke(app, ["sweep", "paper-circle", "--out", str(fresh), "--goal", "nope>=1"])
    assert bad.exit_code == 2 and "'nope' is not a metric" in one_line(bad.stderr)
    assert not fresh.exists()

    deadline = time.monotonic() + 30  # the local cluster's worker has ended with it
    while _descendants() - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _descendants() - before
