"""``swarmband tune`` and ``swarmband.tune.run_tune``: Optuna studies over seeded runs on Dask.

Real studies of tiny runs (tuned-circle for 10 s at dt = 0.1) on one local cluster of two
workers shared by the module (loopback only), and one command in a fresh interpreter with
its own cluster, interrupted as a terminal's Ctrl-C would. The trials' values are checked
against direct runs of the same scenario, the winner against every other trial, best.toml
by running it; every wait is bounded, and no worker process outlives its cluster.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from cli_output import one_line
from interrupt import interrupt_when
from swarmband.cli import app
from swarmband.sweep.spec import parse_goal
from swarmband.tune import Param, TuneError, judge, parse_param, plan_tune, run_tune
from swarmband.tune.space import Objective, TuneSpec
from swarmband.tune.study import UNDEFINED, key_kind, typed_as_key, violation
from swarmband.workflow import prepare
from test_sweep import _assert_gone, _descendants, local_cluster

SHORT: dict[str, Any] = {"sim.duration": 10.0, "sim.dt": 0.1}
SHORT_SET = ["--set", "sim.duration=10", "--set", "sim.dt=0.1"]
PARAMS = {"formation.dR_avoid": (2.0, 9.0), "formation.perp": [True, False]}
runner = CliRunner()


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """The address of a local cluster of two workers, for the module's studies."""
    with local_cluster(2) as address:
        yield address


def _direct(values: dict[str, Any], seeds: list[int]) -> list[dict[str, float]]:
    """The metrics of tuned-circle (SHORT) with ``values``, run here, one per seed."""
    return [prepare("tuned-circle", {**SHORT, **values}, s).run().metrics for s in seeds]


# -- parameters, objective, judging ------------------------------------------------------------


def test_a_param_is_a_range_a_log_range_or_choices() -> None:
    p = parse_param("formation.dR_avoid=2:12")
    assert (p.kind, p.low, p.high, p.log) == ("int", 2, 12, False)  # as written ...
    assert typed_as_key(p) == Param("formation.dR_avoid", "float", 2.0, 12.0)  # ... of its key
    assert typed_as_key(parse_param("swarm.n_robots=5:9")).kind == "int"
    assert parse_param("formation.kappa=0.1:10:log").log
    c = parse_param("swarm.vehicle=holonomic,unicycle")
    assert c.kind == "categorical" and c.choices == ("holonomic", "unicycle")
    assert parse_param("formation.perp=true,false").choices == (True, False)
    assert key_kind("surfaces.0.dR_avoid") == "float" and key_kind("swarm.vehicle") is None


@pytest.mark.parametrize(
    ("item", "says"),
    [
        ("formation.dR_avoid", "expected KEY=LOW:HIGH"),
        ("formation.dR_avoid=5:1", "a reversed range (5 > 1)"),
        ("formation.dR_avoid=5:5", "an empty range"),
        ("formation.dR_avoid=0:5:log", "a log range must be above 0"),
        ("formation.dR_avoid=1:5:lin", "'lin' is not allowed after the range"),
        ("formation.dR_avoid=a:5", "'a' is not a finite number"),
        ("formation.dR_avoid=1:inf", "'inf' is not a finite number"),
        ("formation.dR_avoid=3", "one value is nothing to tune"),
        ("formation.dR_avoid=3,3", "a value is given twice"),
        ("formation.dR_avoid=3,[1,2]", "cannot be a choice"),
        ("formation.dR_avoid=1::5", "expected KEY=LOW:HIGH"),
    ],
)
def test_a_malformed_param_is_one_line_naming_it(item: str, says: str) -> None:
    with pytest.raises(TuneError) as e:
        parse_param(item)
    text = str(e.value)
    assert text.startswith(f"--param {item}") and says in text and "\n" not in text, text


def test_a_fractional_range_on_an_integer_key_is_refused() -> None:
    with pytest.raises(TuneError, match=r"swarm\.n_robots is an integer: give integer bounds"):
        typed_as_key(parse_param("swarm.n_robots=4.5:9"))


def _spec(goals: list[str], seeds: list[int]) -> TuneSpec:
    return TuneSpec("tuned-circle", "", (Param("formation.kappa", "float", 0.5, 2.0),),
                    Objective("spacing_cv", "minimize"), tuple(parse_goal(g) for g in goals),
                    seeds)  # fmt: skip


def _record(**m: float) -> dict[str, Any]:
    return {"status": "ok", "error": None, "metrics": m, "elapsed_s": 0.1}


def test_a_trial_is_the_mean_over_its_seeds_and_wins_only_where_every_seed_meets_every_goal(
) -> None:  # fmt: skip
    spec = _spec(["band_fraction_final>=0.9", "collisions<=0"], [0, 1, 2])
    recs = [_record(spacing_cv=0.1, band_fraction_final=1.0, collisions=0.0),
            _record(spacing_cv=0.4, band_fraction_final=0.9, collisions=0.0),
            _record(spacing_cv=0.7, band_fraction_final=0.95, collisions=0.0)]  # fmt: skip
    o = judge(spec, recs)
    assert o.error is None and o.value == pytest.approx(0.4, abs=1e-15) and o.feasible
    assert o.constraints == [0.0, 0.0]  # the 0.9 seed meets >= 0.9 exactly
    recs[2] = _record(spacing_cv=0.7, band_fraction_final=0.85, collisions=0.0)
    o = judge(spec, recs)
    assert not o.feasible and o.constraints[0] == pytest.approx(0.05) and o.value is not None
    recs[1] = _record(spacing_cv=math.nan, band_fraction_final=1.0, collisions=0.0)
    o = judge(spec, recs)
    assert o.value is None and o.error == "spacing_cv is undefined (NaN) in seed 1"
    recs[0] = {"status": "error", "error": "boom", "metrics": {}, "elapsed_s": 0.0}
    assert judge(spec, recs).error == "seed 0: boom"


@given(
    st.sampled_from(["<=", ">=", "=="]),
    st.floats(-5, 5),
    st.lists(st.one_of(st.floats(-5, 5), st.just(math.nan)), min_size=1, max_size=6),
)
def test_a_goal_constraint_is_at_most_0_exactly_where_every_seed_meets_the_goal(
    op: str, target: float, xs: list[float]
) -> None:
    goal = parse_goal(f"spacing_cv{op}{target!r}")
    c = violation(op, goal.value, np.asarray(xs))
    assert (c <= 0.0) == all(goal.meets(x) for x in xs), (c, xs)
    assert math.isfinite(c) and (c == UNDEFINED) == any(math.isnan(x) for x in xs)


# -- studies on the cluster --------------------------------------------------------------------


def test_a_study_keeps_the_best_trial_that_meets_the_goals_and_best_toml_runs_it(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    seeds = [0, 1]
    r = run_tune("tuned-circle", out, PARAMS, minimize="spacing_cv",
                 goals=["band_fraction_final>=0.6"], trials=6, seeds=seeds, overrides=SHORT,
                 scheduler=scheduler, figures=False)  # fmt: skip
    df = pd.read_parquet(out / "trials.parquet")
    assert list(df["trial"]) == list(range(6)) and set(df["state"]) == {"complete"}
    pd.testing.assert_frame_equal(df, r.trials, check_dtype=False)
    for _, row in df.iterrows():  # each trial's value and goals from direct runs
        values = {"formation.dR_avoid": row["formation.dR_avoid"],
                  "formation.perp": bool(row["formation.perp"])}  # fmt: skip
        runs = _direct(values, seeds)
        assert row["value"] == np.mean([m["spacing_cv"] for m in runs])
        assert row["feasible"] == all(m["band_fraction_final"] >= 0.6 for m in runs)
    ok = df[df["feasible"]]
    assert len(ok) >= 1, "some trial meets the goal"
    win = ok.loc[ok["value"].idxmin()]
    assert r.best_trial == win["trial"] and r.best_value == win["value"]
    assert r.best == {"formation.dR_avoid": win["formation.dR_avoid"],
                      "formation.perp": bool(win["formation.perp"])}  # fmt: skip
    best = out / "best.toml"  # the whole scenario: runs as it is, to the same metrics
    again = [prepare(str(best), seed=s).run().metrics["spacing_cv"] for s in seeds]
    assert np.mean(again) == r.best_value
    assert f"## Best: trial {r.best_trial}" in (out / "summary.md").read_text()
    assert (out / "tune.toml").is_file() and (out / "study.journal").is_file()


def test_the_same_call_resumes_an_interrupted_study_to_the_trials_of_an_uninterrupted_one(
    scheduler: str, tmp_path: Path
) -> None:
    kw: dict[str, Any] = {"minimize": "spacing_cv", "seeds": [0], "overrides": SHORT,
                          "scheduler": scheduler, "figures": False, "seed": 7}
    whole = run_tune("tuned-circle", tmp_path / "whole", PARAMS, trials=5, **kw).trials
    calls = {"armed": False, "after": 0}

    def progress(s: Any) -> None:
        calls["armed"] |= s["done"] >= 2

    def stop() -> bool:  # the second look after the first batch: inside the second batch
        calls["after"] += calls["armed"]
        return calls["after"] >= 2

    cut = tmp_path / "cut"
    first = run_tune("tuned-circle", cut, PARAMS, trials=5, progress=progress, stop=stop, **kw)
    assert first.interrupted and first.ran == 2
    assert list(first.trials["state"]) == ["complete"] * 2 + ["interrupted"] * 2
    again = run_tune("tuned-circle", cut, PARAMS, trials=5, **kw)
    assert again.ran == 3 and not again.interrupted
    done = again.trials[again.trials["state"] == "complete"].reset_index(drop=True)
    keys = ["formation.dR_avoid", "formation.perp", "value"]
    pd.testing.assert_frame_equal(done[keys], whole[keys])
    assert run_tune("tuned-circle", cut, PARAMS, trials=5, **kw).ran == 0  # nothing to run
    more = run_tune("tuned-circle", cut, PARAMS, trials=6, **kw)
    assert more.ran == 1 and int((more.trials["state"] == "complete").sum()) == 6


def test_cmaes_and_random_sampling_run_too(scheduler: str, tmp_path: Path) -> None:
    two = {"formation.dR_avoid": (2.0, 9.0), "formation.kappa": (0.5, 2.0, "log")}
    for sampler in ("cmaes", "random"):
        r = run_tune("tuned-circle", tmp_path / sampler, two, maximize="band_fraction_final",
                     trials=3, seeds=[0], overrides=SHORT, scheduler=scheduler, sampler=sampler,
                     figures=False)  # fmt: skip
        assert len(r.trials) == 3 and r.best is not None
        kappa = r.trials["formation.kappa"]
        assert ((kappa >= 0.5) & (kappa <= 2.0)).all()
        assert r.best_value == r.trials["value"].max()


def test_another_study_in_the_folder_is_refused(scheduler: str, tmp_path: Path) -> None:
    out = tmp_path / "study"
    run_tune("tuned-circle", out, PARAMS, minimize="spacing_cv", trials=1, seeds=[0],
             overrides=SHORT, scheduler=scheduler, figures=False)  # fmt: skip
    same: dict[str, Any] = {"minimize": "spacing_cv", "seeds": [0], "overrides": SHORT}
    others: list[tuple[str, dict[str, Any]]] = [
        ("its parameters are", {**same, "params": {"formation.dR_avoid": (2.0, 8.0)}}),
        ("its objective is --minimize spacing_cv", {**same, "minimize": None,
                                                    "maximize": "spacing_cv"}),
        ("its goals are no --goal", {**same, "goals": ["collisions<=0"]}),
        ("its seeds are 0", {**same, "seeds": [0, 1]}),
        ("its --set is", {**same, "overrides": {**SHORT, "formation.kappa": 2.0}}),
        ("its scenario is tuned-circle", {**same, "overrides": {"sim.duration": 4.0}}),
        ("its sampler is --sampler tpe --seed 0", {**same, "sampler": "random"}),
    ]  # fmt: skip
    for says, kw in others:
        params = kw.pop("params", PARAMS)
        with pytest.raises(TuneError, match="holds another study") as e:
            plan_tune("tuned-circle", out, params, **kw)
        assert says in str(e.value), (says, str(e.value))
    assert plan_tune("tuned-circle", out, PARAMS, trials=9, **same).resuming


def test_a_goal_no_trial_meets_leaves_no_winner_and_exits_3(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    res = runner.invoke(app, ["tune", "tuned-circle", "--out", str(out), "--param",
                              "formation.dR_avoid=2:9", "--minimize", "spacing_cv", "--goal",
                              "collisions<=-1", "--trials", "2", "--seeds", "0", *SHORT_SET,
                              "--scheduler", scheduler, "--no-figures"])  # fmt: skip
    assert res.exit_code == 3, res.output
    assert "no trial met every goal" in res.stderr and "2 of 2 trials" in res.stdout
    assert not (out / "best.toml").exists()
    df = pd.read_parquet(out / "trials.parquet")
    assert len(df) == 2 and not df["feasible"].any()
    assert "**No best values**: no trial met every goal." in (out / "summary.md").read_text()


def test_trials_that_all_fail_say_why_and_exit_4(scheduler: str, tmp_path: Path) -> None:
    out = tmp_path / "study"  # 0.3 s: no robot reaches the band, time_to_band is undefined
    res = runner.invoke(app, ["tune", "tuned-circle", "--out", str(out), "--param",
                              "formation.dR_avoid=2:9", "--minimize", "time_to_band",
                              "--trials", "2", "--seeds", "0-1", "--set", "sim.duration=0.3",
                              "--scheduler", scheduler])  # fmt: skip
    assert res.exit_code == 4, res.output
    assert "every trial failed" in res.stderr
    df = pd.read_parquet(out / "trials.parquet")
    assert set(df["state"]) == {"failed"}
    assert set(df["error"]) == {"time_to_band is undefined (NaN) in seed 0, 1"}
    assert "figures: not drawn: 0 complete trials" in res.stdout


def test_a_trial_left_running_by_a_killed_call_runs_again(scheduler: str, tmp_path: Path) -> None:
    out = tmp_path / "study"
    plan = plan_tune("tuned-circle", out, PARAMS, minimize="spacing_cv", trials=2, seeds=[0],
                     overrides=SHORT)  # fmt: skip
    out.mkdir()
    study = plan._open()  # as a call would, then "killed" with its first trial out
    left = study.ask({p.key: p.distribution() for p in plan.spec.params})
    r = plan_tune("tuned-circle", out, PARAMS, minimize="spacing_cv", trials=2, seeds=[0],
                  overrides=SHORT).run(scheduler=scheduler, figures=False)  # fmt: skip
    df = r.trials
    assert df.loc[df["trial"] == left.number, "state"].item() == "interrupted"
    done = df[df["state"] == "complete"]
    assert len(done) == 2 and r.ran == 2
    again = done.iloc[0]
    assert again["formation.dR_avoid"] == left.params["formation.dR_avoid"]
    assert again["formation.perp"] == left.params["formation.perp"]


# -- the command line --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--param", "formation.nope=1:2", "--minimize", "spacing_cv"],
         "--param formation.nope=1:2: formation.nope: no such key"),
        (["--param", "formation.dR_avoid=-1:5", "--minimize", "spacing_cv"],
         "--param formation.dR_avoid=-1.0:5.0: formation.dR_avoid: dR_avoid = -1.0 is not "),
        (["--param", "swarm.vehicle=holonomic,3", "--minimize", "spacing_cv"],
         "--param swarm.vehicle=holonomic,3: swarm.vehicle: must be 'holonomic', "),
        (["--param", "formation.dR_avoid=1:5", "--minimize", "nope"],
         "--minimize 'nope': not a metric; METRIC is one of band_fraction_final"),
        (["--param", "formation.dR_avoid=1:5"], "--minimize / --maximize: neither given"),
        (["--param", "formation.dR_avoid=1:5", "--minimize", "spacing_cv", "--maximize",
          "spacing_cv"], "--minimize / --maximize: both given"),
        (["--param", "formation.dR_avoid=1:5", "--minimize", "spacing_cv", "--goal", "nope<=1"],
         "--goal 'nope<=1': 'nope' is not a metric"),
        (["--param", "formation.dR_avoid=9:1", "--minimize", "spacing_cv"],
         "--param formation.dR_avoid=9:1: a reversed range"),
        (["--param", "formation.dR_avoid=1:5", "--minimize", "spacing_cv", "--set",
          "formation.dR_avoid=3"], "--param formation.dR_avoid: also given with --set"),
        (["--param", "sim.seed=1:5", "--minimize", "spacing_cv"],
         "sim.seed: may not be set in a study: the seed comes from --seeds"),
        (["--param", "formation.dR_avoid=1:5", "--minimize", "spacing_cv", "--sampler", "grid"],
         "--sampler 'grid': not allowed: one of tpe, cmaes, random"),
        (["--minimize", "spacing_cv"], "--param: no parameter to tune"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_is_made(
    tmp_path: Path, args: list[str], says: str
) -> None:
    out = tmp_path / "study"
    before = _descendants()
    res = runner.invoke(app, ["tune", "tuned-circle", "--out", str(out), *args])
    assert res.exit_code == 2, res.output
    assert says in one_line(res.stderr), res.stderr
    assert not out.exists() and _descendants() == before, "nothing made, no cluster"


def _complete_trials(journal: Path) -> int:
    """How many trials of the study in ``journal`` are complete (read while it is written)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if not journal.is_file():
        return 0
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name="swarmband-tune",
                              storage=JournalStorage(JournalFileBackend(str(journal))))  # fmt: skip
    return sum(t.state.name == "COMPLETE" for t in study.get_trials(deepcopy=False))


def test_ctrl_c_keeps_the_finished_trials_and_the_same_command_runs_the_rest(
    tmp_path: Path,
) -> None:
    out = tmp_path / "study"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "swarmband", "tune", "tuned-circle", "--out", str(out),
           "--param", "formation.dR_avoid=2:9", "--minimize", "spacing_cv", "--trials", "6",
           "--seeds", "0-1", "--set", "sim.duration=20", "--workers", "2",
           "--no-figures"]  # fmt: skip
    journal = out / "study.journal"
    code, stderr, seen = interrupt_when(cmd, lambda: _complete_trials(journal) >= 1, env)
    assert code == 130, stderr
    df = pd.read_parquet(out / "trials.parquet")
    n_in = int((df["state"] == "complete").sum())
    assert f"interrupted: {n_in} of 6 trials are in" in stderr and 1 <= n_in < 6, stderr
    assert len(seen) >= 2, "the workers were seen running"
    _assert_gone(seen, timeout=60.0)
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    df = pd.read_parquet(out / "trials.parquet")
    assert int((df["state"] == "complete").sum()) == 6
    cut = df[df["state"] == "interrupted"]
    for value in cut["formation.dR_avoid"]:  # an interrupted trial ran again, first
        assert value in set(df.loc[df["state"] == "complete", "formation.dR_avoid"])


def test_the_worked_examples_values_spread_the_ellipse_its_scenario_leaves_bunched() -> None:
    """docs/tuning.md's worked example, on four of its held-out seeds: the values the study
    found (rounded as the page gives them) against the scenario as it ships."""
    example = str(Path(__file__).parents[1] / "examples" / "tune-ellipse.toml")
    found = {"formation.dR_avoid": 6.43, "formation.perp_until": 7.29}
    for seed in range(100, 104):
        before = prepare(example, seed=seed).run().metrics
        after = prepare(example, found, seed).run().metrics
        assert before["spacing_cv"] > 1.3, (seed, before["spacing_cv"])
        assert after["spacing_cv"] < 0.2 and after["band_fraction_final"] >= 0.9, (seed, after)
