"""``swarmband sweep`` where things go wrong around it: the scenario file edited while its
sweep runs, failed runs retried, the exit codes of failed runs and missed goals, seeds given
twice, a ``--scheduler`` that is not a Dask scheduler, and a folder (of ``sweep`` and
``field``) that is read-only or on a full disk.

Real runs, tiny ones (paper-circle for 2 s at dt = 0.1), on one local cluster of one worker
process shared by the module (loopback only). A read-only folder and a full disk are
simulated where the files are written (the tests run as root, whom permissions do not stop);
the fake scheduler is a plain socket on the loopback interface. Every wait is bounded.
"""

from __future__ import annotations

import errno
import json
import math
import os
import socket
import tempfile
import threading
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import swarmband
from cli_output import one_line
from swarmband.cli import app
from swarmband.scenarios import builtin_text
from swarmband.sweep import SweepError, parse_seeds, plan_sweep, run_sweep
from swarmband.sweep import cluster as cluster_mod
from swarmband.sweep import runner as runner_mod
from swarmband.sweep import store as store_mod
from test_sweep import _descendants, local_cluster

SHORT: dict[str, Any] = {"sim.duration": 2.0, "sim.dt": 0.1}
SHORT_SET = ["--set", "sim.duration=2", "--set", "sim.dt=0.1"]
runner = CliRunner()


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """The address of a local cluster of one worker, for the module's sweeps."""
    with local_cluster(1) as address:
        yield address


def _same(a: Any, b: Any) -> bool:
    if isinstance(b, float) and math.isnan(b):
        return a is None or (isinstance(a, float) and math.isnan(a))
    return bool(a == b)


def _metrics_of(overrides: dict[str, Any], seed: int) -> dict[str, Any]:
    return dict(swarmband.simulate("paper-circle", overrides=overrides, seed=seed).metrics)


# -- the scenario is resolved once ---------------------------------------------------------------


def test_editing_the_scenario_file_while_its_sweep_runs_changes_none_of_its_runs(
    scheduler: str, tmp_path: Path
) -> None:
    """Each run is given the cell's scenario as the sweep resolved it: the file, edited
    after the check and again after the first run, is never read by a run."""
    scenario = tmp_path / "mine.toml"
    first = builtin_text("paper-circle")
    assert "n_robots = 10\n" in first
    scenario.write_text(first)
    out = tmp_path / "sweep"
    plan = plan_sweep(str(scenario), out, grid={"formation.kappa": [0.5, 1.0]}, seeds=[0, 1, 2],
                      overrides=SHORT)  # fmt: skip
    scenario.write_text(first.replace("n_robots = 10\n", "n_robots = 7\n"))  # edited

    def edit_again(state: Any) -> None:
        if state.done == 1:
            scenario.write_text(first.replace("n_robots = 10\n", "n_robots = 12\n"))

    df = plan.run(scheduler=scheduler, figures=False, progress=edit_again)
    assert df.attrs["complete"] and len(df) == 6 and set(df["status"]) == {"ok"}
    for row in pq.read_table(out / "runs.parquet").to_pylist():
        want = _metrics_of({**SHORT, "formation.kappa": row["formation.kappa"]}, row["seed"])
        for m, v in want.items():
            assert _same(row[m], v), (row["formation.kappa"], row["seed"], m, row[m], v)
    recorded = tomllib.loads((out / "sweep.toml").read_text())
    assert recorded["resolved_sha256"] == plan.spec.resolved != ""

    # The file now resolves otherwise: the folder is refused, as any other sweep is; a
    # comment added to the first version changes no run, and resumes it.
    with pytest.raises(SweepError, match="has changed since"):
        plan_sweep(str(scenario), out, grid={"formation.kappa": [0.5, 1.0]}, seeds=[0, 1, 2],
                   overrides=SHORT)  # fmt: skip
    scenario.write_text("# the paper's Table III circle\n" + first)
    again = plan_sweep(str(scenario), out, grid={"formation.kappa": [1.0, 0.5]}, seeds=[0, 1, 2],
                       overrides=SHORT)  # fmt: skip
    assert again.resuming and again.spec.resolved == plan.spec.resolved


def test_a_file_edited_while_the_sweep_is_checked_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Its cells would mix the two versions: one line, nothing written."""
    scenario = tmp_path / "mine.toml"
    scenario.write_text(builtin_text("paper-circle"))
    resolve = runner_mod.resolve

    def resolve_then_edit(spec: Any) -> Any:
        got = resolve(spec)
        scenario.write_text(builtin_text("paper-circle") + "\n# edited\n")
        return got

    monkeypatch.setattr(runner_mod, "resolve", resolve_then_edit)
    out = tmp_path / "sweep"
    res = runner.invoke(app, ["sweep", str(scenario), "--out", str(out), *SHORT_SET])
    assert res.exit_code == 2, res.output
    assert "changed while the sweep was being checked" in one_line(res.stderr)
    assert not out.exists()


def test_a_folder_begun_before_the_resolved_digest_resumes_and_records_it(
    tmp_path: Path,
) -> None:
    out = tmp_path / "sweep"
    plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT).run(stop=lambda: True)
    f = out / "sweep.toml"
    old = "\n".join(ln for ln in f.read_text().splitlines() if "resolved_sha256" not in ln)
    f.write_text(old + "\n")
    plan = plan_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT)
    assert plan.resuming
    plan.run(stop=lambda: True)
    assert tomllib.loads(f.read_text())["resolved_sha256"] == plan.spec.resolved != ""


# -- failed runs: --retry-failed and the exit codes --------------------------------------------


def _failing_folder(out: Path) -> Path:
    """A sweep folder of seeds 0-2 with nothing run yet, and someone's own file where seed 1's
    run folder goes: that run fails on its worker (a run folder never replaces other files)."""
    plan_sweep("paper-circle", out, seeds=[0, 1, 2], overrides=SHORT).run(stop=lambda: True)
    theirs = out / "runs" / "c0-seed1"
    theirs.mkdir(parents=True)
    (theirs / "notes.txt").write_text("mine")
    return theirs


def test_retry_failed_runs_again_only_the_failed_runs(scheduler: str, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    theirs = _failing_folder(out)
    kw: dict[str, Any] = {"seeds": [0, 1, 2], "overrides": SHORT, "scheduler": scheduler,
                          "keep_runs": True, "figures": False}  # fmt: skip
    first = run_sweep("paper-circle", out, **kw)
    assert list(first["status"]) == ["ok", "error", "ok"]
    ok_parts = {p.name: p.stat().st_mtime_ns for p in (out / "parts").glob("*seed[02].json")}
    (theirs / "notes.txt").unlink()  # the cause is gone

    assert run_sweep("paper-circle", out, **kw).attrs["submitted"] == 0  # as before
    stopped = run_sweep("paper-circle", out, retry_failed=True, stop=lambda: True, **kw)
    assert list(stopped["status"]) == ["ok", "error", "ok"], "kept until it is run again"

    again = run_sweep("paper-circle", out, retry_failed=True, **kw)
    assert again.attrs["submitted"] == 1 and again.attrs["retried"] == 1
    assert again.attrs["reused"] == 2 and again.attrs["complete"]
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok", "ok"]
    assert rows[1]["error"] is None and rows[1]["spacing_cv"] == pytest.approx(
        _metrics_of(SHORT, 1)["spacing_cv"]
    )
    assert {p.name: p.stat().st_mtime_ns for p in (out / "parts").glob("*seed[02].json")} == (
        ok_parts
    ), "the successful runs were not run again"
    assert json.loads((out / "summary.json").read_text())["failed"] == 0


def test_the_command_exits_4_for_failed_runs_3_for_missed_goals_0_when_all_hold(
    scheduler: str, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    theirs = _failing_folder(out)
    base = ["sweep", "paper-circle", "--out", str(out), "--seeds", "0-2", *SHORT_SET,
            "--scheduler", scheduler, "--no-figures", "--keep-runs"]  # fmt: skip
    res = runner.invoke(app, [*base, "--goal", "collisions>=0"])
    assert res.exit_code == 4, res.output
    line = one_line(res.stderr, "swarmband: 1 runs failed")
    assert "--retry-failed" in line and "(exit 4)" in line
    assert "3 of 3 runs" in res.stdout

    (theirs / "notes.txt").unlink()
    res = runner.invoke(app, [*base, "--retry-failed", "--goal", "collisions>=0"])
    assert res.exit_code == 0, res.output  # every run in, every goal holds
    assert res.stderr == "" and "1 ran now, 2 from an earlier call, 0 failed" in res.stdout

    res = runner.invoke(app, [*base, "--goal", "spacing_cv<=0"])  # 2 s: never that even
    assert res.exit_code == 3, res.output
    assert "goals missed in 1 of 1 cells" in one_line(res.stderr, "swarmband: goals missed")
    assert "0 ran now" in res.stdout
    help_text = runner.invoke(app, ["sweep", "--help"]).stdout
    assert "Exit codes:" in help_text and "--retry-failed" in help_text


# -- seeds -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("seeds", "says"),
    [
        ("0,0,0", "--seeds: seed 0 is given twice in '0,0,0'; give each seed once"),
        ("0-5,3", "--seeds: seed 3 is given twice in '0-5,3'"),
        ([1, 2, 1], "--seeds: seed 1 is given twice; give each seed once"),
    ],
)
def test_a_seed_given_twice_is_refused(seeds: Any, says: str) -> None:
    with pytest.raises(SweepError) as info:
        parse_seeds(seeds)
    assert says in str(info.value)


def test_the_command_refuses_a_seed_given_twice_before_anything_runs(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    res = runner.invoke(app, ["sweep", "paper-circle", "--out", str(out), "--seeds", "0,0,0"])
    assert res.exit_code == 2, res.output
    assert "seed 0 is given twice" in one_line(res.stderr)
    assert not out.exists()


# -- a --scheduler that is not one --------------------------------------------------------------


class _FakeServer:
    """A TCP listener on the loopback interface that is not a Dask scheduler: it greets
    each connection as an SSH server does (``banner``), or says nothing (``silent``)."""

    def __init__(self, greeting: bytes) -> None:
        self.greeting = greeting
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.accepted: list[socket.socket] = []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._done.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:  # the accept timed out (a look at _done), or the socket closed
                continue
            self.accepted.append(conn)
            if self.greeting:
                conn.sendall(self.greeting)

    def close(self) -> None:
        self._done.set()
        self._thread.join(timeout=10)
        for c in self.accepted:
            c.close()
        self.sock.close()


@pytest.fixture
def fake_server(request: pytest.FixtureRequest) -> Iterator[_FakeServer]:
    server = _FakeServer(request.param)
    try:
        yield server
    finally:
        server.close()


def _bounded(call: Callable[[], Any], seconds: float) -> Any:
    """``call()`` in a thread, which must end within ``seconds``."""
    got: list[Any] = []
    t = threading.Thread(target=lambda: got.append(call()), daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"still waiting after {seconds} s"
    return got[0]


@pytest.mark.parametrize(
    ("fake_server", "says"),
    [
        (b"SSH-2.0-OpenSSH_9.6p1\r\n", "not a Dask scheduler: it answered in another protocol"),
        (b"", "no Dask scheduler answered within 2 s"),
    ],
    indirect=["fake_server"],
    ids=["banner", "silent"],
)
def test_a_scheduler_address_that_is_not_a_dask_scheduler_is_one_line_in_bounded_time(
    fake_server: _FakeServer, says: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cluster_mod, "CONNECT_TIMEOUT", 1.0)
    monkeypatch.setattr(cluster_mod, "_PROBE_MARGIN", 1.0, raising=False)
    out = tmp_path / "sweep"
    args = ["sweep", "paper-circle", "--out", str(out), "--seeds", "0", *SHORT_SET,
            "--scheduler", fake_server.address]  # fmt: skip
    res = _bounded(lambda: runner.invoke(app, args), 60.0)
    assert res.exit_code == 2, res.output
    line = one_line(res.stderr)
    assert line.startswith(f"swarmband: error: --scheduler {fake_server.address}: "), line
    assert says in line and "EiB" not in line
    assert fake_server.accepted, "it was connected to"
    assert not out.exists()


# -- a folder that cannot be written, a full disk ----------------------------------------------


def _refusing(monkeypatch: pytest.MonkeyPatch, where: Path, err: int) -> None:
    """``tempfile`` refuses to make a file in ``where`` (with errno ``err``), as a
    read-only mount or a full disk does, even for root."""
    real = tempfile.TemporaryFile

    def temporary_file(*args: Any, **kwargs: Any) -> Any:
        if kwargs.get("dir") is not None and Path(kwargs["dir"]) == where:
            raise OSError(err, os.strerror(err))
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "TemporaryFile", temporary_file)


def test_a_read_only_folder_is_refused_before_the_cluster_starts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    _refusing(monkeypatch, ro, errno.EROFS)
    before = _descendants()
    for out in (ro / "sweep", ro / "deeper" / "sweep"):
        res = runner.invoke(app, ["sweep", "paper-circle", "--out", str(out), "--seeds", "0",
                                  *SHORT_SET, "--workers", "1"])  # fmt: skip
        assert res.exit_code == 2, res.output
        line = one_line(res.stderr)
        assert line == f"swarmband: error: --out {out}: cannot write there (read-only file system)"
    assert list(ro.iterdir()) == [] and _descendants() == before, "nothing made, no cluster"


def test_a_full_disk_mid_sweep_is_one_line_and_the_finished_runs_resume(
    scheduler: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "sweep"
    real = store_mod.write_part
    calls = []

    def write_part(*args: Any) -> None:
        calls.append(args)
        if len(calls) > 1:  # the first run's record is kept, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        real(*args)

    monkeypatch.setattr(store_mod, "write_part", write_part)
    args = ["sweep", "paper-circle", "--out", str(out), "--seeds", "0-3", *SHORT_SET,
            "--scheduler", scheduler, "--no-figures"]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    line = one_line(res.stderr)
    assert f"--out {out}: cannot write the sweep's results: no space left on the disk" in line
    assert f"the 1 of 4 runs finished are kept in {out / 'parts'}" in line
    assert len(list((out / "parts").glob("*.json"))) == 1

    monkeypatch.setattr(store_mod, "write_part", real)  # room again: the same command resumes
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "4 of 4 runs" in res.stdout and "3 ran now, 1 from an earlier call" in res.stdout


def test_a_full_disk_while_the_figures_are_drawn_leaves_no_half_figure(
    scheduler: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib.figure import Figure

    def savefig(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        half = b"\x89PNG half"  # part of it written, then the disk is full
        fname.write(half) if hasattr(fname, "write") else Path(fname).write_bytes(half)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", savefig)  # this process's: the distributions
    out = tmp_path / "sweep"
    with pytest.raises(SweepError, match="no space left on the disk; the 2 of 2 runs finished"):
        run_sweep("paper-circle", out, seeds=[0, 1], overrides=SHORT, scheduler=scheduler)
    assert not (out / "figures" / "distributions.png").exists()
    assert pq.read_table(out / "runs.parquet").num_rows == 2


def test_field_into_a_read_only_folder_is_refused_before_drawing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    _refusing(monkeypatch, ro, errno.EROFS)
    drawn = []
    import swarmband.plot

    monkeypatch.setattr(swarmband.plot, "field_figure", lambda *a, **k: drawn.append(a))
    for out in (ro / "arc.png", ro / "figs" / "arc.png"):
        res = runner.invoke(app, ["field", "paper-arc", "--out", str(out)])
        assert res.exit_code == 2, res.output
        assert one_line(res.stderr) == (
            f"swarmband: error: {out}: cannot write there (read-only file system)"
        )
    assert not drawn and list(ro.iterdir()) == []


def test_field_on_a_full_disk_is_one_line_and_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib.figure import Figure

    def savefig(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        Path(fname).write_bytes(b"\x89PNG half")  # part of it written, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", savefig)
    out = tmp_path / "arc.png"
    res = runner.invoke(app, ["field", "paper-arc", "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert one_line(res.stderr) == (
        f"swarmband: error: {out}: no space left on the disk while writing the image (nothing "
        "was kept); free some space"
    )
    assert list(tmp_path.iterdir()) == []
