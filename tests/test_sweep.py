"""``swarmband sweep`` and ``swarmband.sweep.run_sweep``: many runs on Dask.

Real runs, tiny ones (paper-circle for 2 s at dt = 0.1), on one local cluster of two worker
processes shared by the module (loopback only, no dashboard), plus one command in a fresh
interpreter with its own cluster, interrupted as a terminal's Ctrl-C would. Every wait is
for a condition, bounded; every test checks that no worker process outlives its cluster.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import tomllib
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import psutil
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import swarmband
from cli_output import one_line
from interrupt import interrupt_when
from swarmband.cli import app
from swarmband.metrics import METRIC_NAMES
from swarmband.scenarios import builtin_text
from swarmband.sweep import SweepProgress, plan_sweep, run_sweep
from swarmband.sweep.cluster import open_client
from swarmband.sweep.tasks import run_one

SHORT: dict[str, Any] = {"sim.duration": 2.0, "sim.dt": 0.1}
SHORT_SET = ["--set", "sim.duration=2", "--set", "sim.dt=0.1"]
runner = CliRunner()


def _descendants() -> set[int]:
    """This process's child processes, less multiprocessing's resource tracker (one per
    interpreter, which ends with it)."""
    out = set()
    for p in psutil.Process().children(recursive=True):
        try:
            if "resource_tracker" not in " ".join(p.cmdline()):
                out.add(p.pid)
        except psutil.Error:
            pass
    return out


def _assert_gone(pids: set[int], timeout: float = 30.0) -> None:
    """Every process of ``pids`` ends within ``timeout`` seconds (else they are ended and
    the test fails)."""
    deadline = time.monotonic() + timeout
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        alive = {p for p in alive if psutil.pid_exists(p) and _running(p)}
        time.sleep(0.1)
    for p in alive:
        try:
            psutil.Process(p).kill()
        except psutil.Error:
            pass
    assert not alive, f"processes left behind: {sorted(alive)}"


@contextmanager
def local_cluster(workers: int) -> Iterator[str]:
    """A local Dask cluster of ``workers`` workers, as its scheduler's address; every process
    it started has ended when the block is left."""
    before = _descendants()
    with open_client(workers=workers) as client:
        client.wait_for_workers(workers, timeout=120)
        started = _descendants() - before
        yield str(client.scheduler.address)
    _assert_gone(started)


def _running(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """The address of a local cluster of two workers, for the module's sweeps."""
    before = _descendants()
    with open_client(workers=2) as client:
        client.wait_for_workers(2, timeout=120)
        info = client.scheduler_info()
        addresses = [client.scheduler.address, *info["workers"]]
        assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
        started = _descendants() - before
        assert len(started) >= 2, "two worker processes"
        # Nothing listens beyond the loopback interface: not the scheduler (in this
        # process), not a worker; and no dashboard.
        for pid in (os.getpid(), *started):
            for c in psutil.Process(pid).net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    assert c.laddr.ip == "127.0.0.1", (pid, c)
        port = info["services"].get("dashboard")  # Dask's name for its HTTP server
        if port is not None:  # it serves the health check only: no dashboard pages
            base = f"http://127.0.0.1:{port}"
            with urllib.request.urlopen(f"{base}/health", timeout=10) as r:
                assert r.read() == b"ok"
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(f"{base}/status", timeout=10)
        yield str(client.scheduler.address)
    _assert_gone(started)


def _same(a: float | None, b: float) -> bool:
    if a is None or (isinstance(a, float) and math.isnan(a)):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def _folder_only(out: Path, spec_seeds: list[int]) -> None:
    """Make ``out`` a sweep folder of paper-circle (SHORT) with nothing run yet."""
    plan = plan_sweep("paper-circle", out, seeds=spec_seeds, overrides=SHORT)
    df = plan.run(stop=lambda: True)  # stopped before the cluster starts: writes, runs nothing
    assert len(df) == 0 and df.attrs["interrupted"]


# -- runs.parquet against direct runs ----------------------------------------------------------


def test_a_grid_on_a_local_cluster_gives_the_metrics_of_direct_runs(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    seen: list[SweepProgress] = []
    df = run_sweep(
        "paper-circle", out, grid={"swarm.n_robots": [5, 6]}, seeds=[0, 1], overrides=SHORT,
        scheduler=scheduler, progress=lambda s: seen.append(SweepProgress(**vars(s))),
    )  # fmt: skip
    table = pq.read_table(out / "runs.parquet")
    assert table.num_rows == 4
    cols = table.column_names
    assert cols[:2] == ["swarm.n_robots", "seed"], cols
    assert {*METRIC_NAMES, "status", "error"} <= set(cols)
    rows = table.to_pylist()
    assert [(r["swarm.n_robots"], r["seed"]) for r in rows] == [(5, 0), (5, 1), (6, 0), (6, 1)]
    for r in rows:
        assert r["status"] == "ok" and r["error"] is None, r
        direct = swarmband.simulate(
            "paper-circle", overrides={**SHORT, "swarm.n_robots": r["swarm.n_robots"]},
            seed=r["seed"],
        ).metrics  # fmt: skip
        for m in METRIC_NAMES:
            assert _same(r[m], direct[m]), (m, r[m], direct[m])
    # Each row is its own run: the seeds and robot counts give different swarms.
    assert len({r["min_separation_all"] for r in rows}) == 4
    assert df.attrs["submitted"] == 4 and df.attrs["complete"] and not df.attrs["interrupted"]
    assert list(df["seed"]) == [0, 1, 0, 1]
    assert seen[-1].done == 4 and seen[-1].failed == 0 and seen[-1].total == 4
    assert sorted({s.done for s in seen}) == [0, 1, 2, 3, 4], "progress after each run"

    recorded = tomllib.loads((out / "sweep.toml").read_text())
    assert recorded["scenario"] == "paper-circle"
    assert recorded["grid"] == {"swarm.n_robots": [5, 6]}
    assert recorded["seeds"] == [0, 1]
    assert recorded["overrides"] == SHORT

    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["runs"] == 4 and summary["failed"] == 0
    assert [c["values"] for c in summary["cells"]] == [{"swarm.n_robots": 5}, {"swarm.n_robots": 6}]
    for cell, n in zip(summary["cells"], (5, 6), strict=True):
        cv = [r["spacing_cv"] for r in rows if r["swarm.n_robots"] == n]
        s = cell["metrics"]["spacing_cv"]
        assert cell["runs"] == 2 and cell["failures"] == 0
        assert s["mean"] == pytest.approx(sum(cv) / 2) and s["worst"] == max(cv)
        assert cell["worst_seed"] == [0, 1][cv.index(max(cv))]
        band = [r["band_fraction_final"] for r in rows if r["swarm.n_robots"] == n]
        assert cell["metrics"]["band_fraction_final"]["worst"] == min(band)
    md = (out / "summary.md").read_text()
    assert "swarm.n_robots=5" in md and "swarm.n_robots=6" in md and "spacing_cv" in md

    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert figs == ["distributions.png", "worst-c0-n_robots=5.png", "worst-c1-n_robots=6.png"]
    for p in (out / "figures").iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


# -- failures -----------------------------------------------------------------------------------


def test_a_run_that_fails_on_its_worker_returns_its_error(tmp_path: Path) -> None:
    scenario = tmp_path / "mine.toml"
    scenario.write_text(builtin_text("paper-circle"))
    plan = plan_sweep(str(scenario), tmp_path / "sweep", seeds=[3], overrides=SHORT)
    (resolved,) = plan.scenarios.values()  # what a worker is given: the scenario resolved
    ok = run_one(resolved, 3, source=str(scenario))
    assert ok["status"] == "ok" and ok["error"] is None
    assert ok["metrics"] == pytest.approx(
        swarmband.simulate(str(scenario), overrides=SHORT, seed=3).metrics, nan_ok=True
    )
    scenario.unlink()  # gone after the sweep checked it: the run never reads it
    again = run_one(resolved, 3, source=str(scenario))["metrics"]
    assert again == pytest.approx(ok["metrics"], nan_ok=True)
    bad = run_one(resolved.replace("n_robots = 10", "n_robots = 0"), 3, source=str(scenario))
    assert bad["status"] == "error" and bad["metrics"] == {}
    assert bad["error"].startswith(f"{scenario}: swarm.n_robots: ") and "\n" not in bad["error"]


def test_a_failed_run_is_recorded_with_its_error_and_the_others_go_on(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    _folder_only(out, [0, 1, 2])
    # Someone's own files where seed 1's run folder goes: that run's write fails on its
    # worker (a run folder never replaces other files); seeds 0 and 2 are unaffected.
    theirs = out / "runs" / "c0-seed1"
    theirs.mkdir(parents=True)
    (theirs / "notes.txt").write_text("mine")
    df = run_sweep(
        "paper-circle", out, seeds=[0, 1, 2], overrides=SHORT, scheduler=scheduler,
        keep_runs=True, figures=False,
    )  # fmt: skip
    rows = {r["seed"]: r for r in pq.read_table(out / "runs.parquet").to_pylist()}
    assert [rows[s]["status"] for s in (0, 1, 2)] == ["ok", "error", "ok"]
    err = rows[1]["error"]
    assert "not a swarmband run folder" in err and "\n" not in err, err
    assert rows[1]["collisions"] is None and math.isnan(rows[1]["spacing_cv"])
    for s in (0, 2):
        assert rows[s]["error"] is None and rows[s]["spacing_cv"] >= 0
        kept = json.loads((out / "runs" / f"c0-seed{s}" / "metrics.json").read_text())
        assert kept["seed"] == s
    assert (theirs / "notes.txt").read_text() == "mine"
    assert df.attrs["complete"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == 1 and summary["cells"][0]["failures"] == 1
    assert summary["cells"][0]["runs"] == 3 and summary["cells"][0]["errors"] == [err]
    again = run_sweep("paper-circle", out, seeds=[0, 1, 2], overrides=SHORT, figures=False)
    assert again.attrs["submitted"] == 0, "a recorded failure is a result, not a missing run"


# -- interrupt and resume -----------------------------------------------------------------------


def test_an_interrupted_sweep_resumes_with_only_the_missing_runs(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    parts = out / "parts"
    kw: dict[str, Any] = {
        "grid": {"swarm.n_robots": [5, 6]}, "seeds": "0-1", "overrides": SHORT,
        "scheduler": scheduler, "figures": False,
    }  # fmt: skip
    first = run_sweep("paper-circle", out, stop=lambda: any(parts.glob("*.json")), **kw)
    assert first.attrs["interrupted"] and not first.attrs["complete"]
    assert first.attrs["submitted"] == 4 and len(first) == 1
    (kept,) = parts.glob("*.json")
    before = (kept.stat().st_mtime_ns, kept.stat().st_ino, kept.read_bytes())
    assert json.loads((out / "summary.json").read_text())["missing"] == 3

    seen: list[tuple[int, int]] = []
    second = run_sweep("paper-circle", out, progress=lambda s: seen.append((s.done, s.reused)),
                       **kw)  # fmt: skip
    assert second.attrs["submitted"] == 3 and second.attrs["reused"] == 1
    assert second.attrs["complete"] and not second.attrs["interrupted"]
    assert (kept.stat().st_mtime_ns, kept.stat().st_ino, kept.read_bytes()) == before
    assert seen[0] == (1, 1) and seen[-1] == (4, 1)
    pairs = list(zip(second["swarm.n_robots"], second["seed"], strict=True))
    assert pairs == [(5, 0), (5, 1), (6, 0), (6, 1)]
    assert set(second["status"]) == {"ok"}
    assert len(list(parts.glob("*.json"))) == 4


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--grid", "formation.nope=1,2"], "--grid formation.nope=1: formation.nope: no such key"),
        (["--grid", "swarm.n_robots=5,0"], "--grid swarm.n_robots=0: swarm.n_robots:"),
        (["--grid", "formation.dR_in=1,30"], "--grid formation.dR_in=30: formation.dR_in:"),
        (["--grid", "swarm.n_robots"], "expected KEY=V1,V2"),
        (["--seeds", "3-1"], "--seeds: '3-1' is an empty range"),
        (["--seeds", "a"], "--seeds"),
        (["--grid", "sim.seed=1,2"], "sim.seed: may not be set in a sweep"),
        (["--scheduler", "nonsense"], "--scheduler nonsense: cannot connect"),
    ],
)
def test_a_bad_grid_or_seed_list_is_one_line_and_nothing_is_created(
    tmp_path: Path, args: list[str], says: str
) -> None:
    out = tmp_path / "sweep"
    res = runner.invoke(app, ["sweep", "paper-circle", "--out", str(out), *args, *SHORT_SET])
    assert res.exit_code == 2, res.output
    assert says in one_line(res.stderr)
    assert not out.exists()


def test_a_grid_reaches_an_entry_of_an_array_of_tables(tmp_path: Path) -> None:
    """``--grid surfaces.1.R_star=24,30``: the second surface's R*, checked before anything
    runs; an index the scenario lacks is one line, exit 2, and nothing is created."""
    plan = plan_sweep("surfaces-rings", tmp_path / "ok", grid={"surfaces.1.R_star": [24, 30]},
                      seeds=[0], overrides=SHORT)  # fmt: skip
    assert plan.spec.grid == {"surfaces.1.R_star": [24, 30]}
    assert not (tmp_path / "ok").exists()
    out = tmp_path / "bad"
    res = runner.invoke(app, ["sweep", "surfaces-rings", "--out", str(out), "--grid",
                              "surfaces.2.R_star=24,30", *SHORT_SET])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "surfaces has 2 entries: name one by its index, 0-1" in one_line(res.stderr)
    assert not out.exists()


def test_a_folder_of_another_sweep_or_of_other_files_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    _folder_only(out, [0, 1])
    recorded = (out / "sweep.toml").read_text()
    base = ["sweep", "paper-circle", "--out", str(out), *SHORT_SET]
    for extra, says in (
        (["--seeds", "0-2"], "seeds 0-2 (it holds 0-1)"),
        (["--seeds", "0-1", "--grid", "swarm.n_robots=5,6"], "grid swarm.n_robots=5,6"),
        (["--seeds", "0-1", "--set", "swarm.n_robots=7"], "--set"),
    ):
        res = runner.invoke(app, [*base, *extra])
        assert res.exit_code == 2, res.output
        line = one_line(res.stderr)
        assert "holds another sweep" in line and says in line, line
    res = runner.invoke(app, ["sweep", "paper-ellipse", "--out", str(out), "--seeds", "0-1",
                              *SHORT_SET])  # fmt: skip
    assert res.exit_code == 2 and "scenario 'paper-ellipse'" in one_line(res.stderr)
    assert (out / "sweep.toml").read_text() == recorded
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    res = runner.invoke(app, ["sweep", "paper-circle", "--out", str(other)])
    assert res.exit_code == 2 and "is not a sweep folder" in one_line(res.stderr)
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


# -- the command line ---------------------------------------------------------------------------


def test_the_command_runs_a_sweep_and_a_second_call_runs_nothing(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    args = ["sweep", "paper-circle", "--out", str(out), "--grid", "swarm.n_robots=5,6",
            "--seeds", "0,3", *SHORT_SET, "--scheduler", scheduler, "--no-figures"]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "4 of 4 runs" in res.stdout and "4 ran now" in res.stdout
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted((r["swarm.n_robots"], r["seed"]) for r in table) == [
        (5, 0), (5, 3), (6, 0), (6, 3)
    ]  # fmt: skip
    again = runner.invoke(app, args)
    assert again.exit_code == 0, again.output
    assert "0 ran now, 4 from an earlier call" in again.stdout
    both = runner.invoke(app, [*args, "--workers", "2"])
    assert both.exit_code == 2 and "--workers" in one_line(both.stderr)


def test_ctrl_c_ends_the_command_keeps_the_finished_runs_and_leaves_no_process(
    tmp_path: Path,
) -> None:
    """A terminal's Ctrl-C signals the whole process group: the sweep, not its workers,
    decides what it does."""
    out = tmp_path / "sweep"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "swarmband", "sweep", "paper-circle", "--out", str(out),
           "--grid", "swarm.n_robots=5,6", "--seeds", "0-3", "--set", "sim.duration=30",
           "--workers", "2"]  # fmt: skip
    code, stderr, seen = interrupt_when(cmd, lambda: any((out / "parts").glob("*.json")), env)
    assert code == 130, stderr
    line = one_line(stderr, "swarmband: interrupted: ")
    n_in = len(list((out / "parts").glob("*.json")))
    assert f"{n_in} of 8 runs are in" in line and 1 <= n_in < 8, (n_in, stderr)
    assert pq.read_table(out / "runs.parquet").num_rows == n_in
    assert not json.loads((out / "summary.json").read_text())["complete"]
    assert len(seen) >= 2, "the workers were seen running"
    _assert_gone(seen, timeout=60.0)  # the command has ended; its workers must follow
