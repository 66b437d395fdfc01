"""Nothing lost, nothing overwritten: ``swarmband run``'s run folder under bad ``--out`` values,
full disks, huge runs, signals at any moment, and the light commands' start-up."""

from __future__ import annotations

import errno
import json
import os
import random
import signal
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import tomli_w
from typer.testing import CliRunner

import swarmband.scenarios as S
from swarmband.cli import app
from swarmband.io import INCOMPLETE_FILE, RunFolderError, StagedFolder, read_run
from swarmband.sim import Engine, simulate
from swarmband.sim.resources import check_disk, check_memory, estimate

runner = CliRunner()
SHORT = ["--set", "sim.duration=2", "--no-figures"]


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args))


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


def staging_left(parent: Path) -> list[Path]:
    return [p for p in parent.iterdir() if ".incomplete-" in p.name or ".old-" in p.name]


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if a simulation starts: what is checked 'before the run' must be."""

    def refuse(self: Engine, *a: object, **k: object) -> None:
        raise AssertionError("the simulation started")

    monkeypatch.setattr(Engine, "run", refuse)


# -- --out is checked before the run, and never overwritten silently -----------------------------


def test_existing_run_folder_is_refused_without_force(tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert invoke("run", "paper-circle", "--out", str(out), *SHORT).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--set", "swarm.n_robots=5")
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert str(out) in line and "--force" in line, line
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_force_replaces_the_whole_folder(tmp_path: Path) -> None:
    """An old figure never sits beside new data."""
    out = tmp_path / "r"
    res = invoke("run", "paper-circle", "--out", str(out), "--set", "sim.duration=2")
    assert res.exit_code == 0, res.stderr
    assert any((out / "figures").iterdir())
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--force",
                 "--set", "swarm.n_robots=5")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    assert not any((out / "figures").iterdir()), "the old figures survived --force"
    assert read_run(out).n_robots == 5
    assert staging_left(tmp_path) == []


def test_force_never_deletes_a_folder_that_is_not_a_run_folder(tmp_path: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    res = invoke("run", "paper-circle", "--out", str(mine), *SHORT, "--force")
    assert res.exit_code == 2
    assert "not a swarmband run folder" in one_line(res.stderr)
    assert (mine / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize("case", ["empty", "dot", "file", "under-a-file"])
def test_bad_out_is_refused_before_the_run(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, no_simulation: None
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")  # a file of the user's, in the cwd
    (tmp_path / "README.md").write_text("mine")
    out = {"empty": "", "dot": ".", "file": "README.md", "under-a-file": "README.md/run"}[case]
    res = invoke("run", "paper-circle", "--out", out, *SHORT)
    assert res.exit_code == 2, (res.exit_code, res.stderr, res.exception)
    line = one_line(res.stderr)
    assert line.startswith("swarmband: error: ")
    assert (tmp_path / "metrics.json").read_text() == "{}"
    assert (tmp_path / "README.md").read_text() == "mine"
    assert staging_left(tmp_path) == []


def test_empty_folder_is_used(tmp_path: Path) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    assert invoke("run", "paper-circle", "--out", str(out), *SHORT).exit_code == 0
    assert read_run(out).n_steps > 0


# -- a full disk, a run too large for the machine ------------------------------------------------


def test_full_disk_leaves_nothing_half_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def full(*a: object, **k: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pq, "write_table", full)
    out = tmp_path / "r"
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT)
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "no space left" in line and "sim.record_every" in line, line
    assert not out.exists()
    assert staging_left(tmp_path) == []


def test_a_run_too_large_for_memory_is_refused_before_it_starts(
    tmp_path: Path, no_simulation: None
) -> None:
    res = invoke("run", "paper-circle", "--out", str(tmp_path / "r"), *SHORT,
                 "--set", "sim.duration=1e7")  # fmt: skip
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "builtin:paper-circle" in line and "memory" in line and "sim.record_every" in line
    assert not (tmp_path / "r").exists()


def test_memory_and_disk_estimates() -> None:
    spec = S.build(S.load("paper-circle", ["sim.duration=10", "sim.record_every=3"]).scenario)
    assert spec.recorded_steps == 200 // 3 + 2  # 0, 3, ..., 198 and the final 200
    need = estimate(spec)
    assert need.rows == spec.recorded_steps * 10
    check_memory(spec, available=need.memory * 10)
    with pytest.raises(ValueError, match=r"sim\.record_every"):
        check_memory(spec, available=need.memory // 2)
    check_disk(spec, Path("."), free=need.disk + 1)
    with pytest.raises(ValueError, match="on disk"):
        check_disk(spec, Path("."), free=need.disk - 1)


def test_the_estimate_covers_what_the_trajectory_takes() -> None:
    """The recorder's arrays of a run are within the memory estimate per row."""
    spec = S.build(S.load("paper-circle", ["sim.duration=5"]).scenario)
    traj = simulate(spec)
    held = traj.pos.nbytes + traj.heading.nbytes + traj.speed.nbytes + traj.active.nbytes
    assert held <= estimate(spec).memory
    assert traj.n_steps * traj.n_robots == estimate(spec).rows


# -- the final step is always recorded -----------------------------------------------------------


@pytest.mark.parametrize("every", [1, 7, 100000, 0])
def test_the_final_step_is_always_recorded(every: int) -> None:
    spec = S.build(S.load("paper-circle", ["sim.duration=3", f"sim.record_every={every}"]).scenario)
    traj = simulate(spec)
    assert traj.t[-1] == pytest.approx(3.0)
    assert traj.n_steps == spec.recorded_steps
    assert np.all(np.diff(traj.t) > 0)
    full = simulate(S.build(S.load("paper-circle", ["sim.duration=3"]).scenario))
    assert np.array_equal(traj.pos[-1], full.pos[-1]), "the final state is not the run's end"


def test_record_every_larger_than_the_run_reports_the_whole_duration(tmp_path: Path) -> None:
    out = tmp_path / "r"
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--set",
                 "sim.record_every=100000")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["duration_simulated"] == pytest.approx(2.0)
    assert "2.0 s simulated" in res.stdout


# -- user text is never markup -----------------------------------------------------------------


@pytest.mark.parametrize("name", ["oops [/] bad", "[link=https://example.org]x[/link]", "[bold]b"])
def test_scenario_name_is_not_rich_markup(name: str, tmp_path: Path) -> None:
    data = tomllib.loads(S.builtin_text("paper-circle"))
    data["name"] = name
    scn = tmp_path / "s.toml"
    scn.write_text(tomli_w.dumps(data), encoding="utf-8")
    res = invoke("run", str(scn), "--out", str(tmp_path / "r"), *SHORT)
    assert res.exit_code == 0, (res.stderr, res.exception)
    # printed as written (the table may wrap a long title: compare without white space)
    assert "".join(name.split()) in "".join(res.stdout.split())


# -- plot reports a malformed run folder ------------------------------------------------------


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plot") / "r"
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT)
    assert res.exit_code == 0, res.stderr
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize(
    "damage, named",
    [
        (lambda d: (d / "metrics.json").write_text("{not json"), "metrics.json"),
        (lambda d: (d / "metrics.json").write_text("[1, 2]"), "metrics.json"),
        (lambda d: (d / "scenario.toml").write_text("[swarm\nx = "), "scenario.toml"),
        (lambda d: (d / "scenario.toml").unlink(), "scenario.toml"),
        (lambda d: (d / "trajectory.parquet").write_bytes(b"PAR1 garbage"), "trajectory.parquet"),
        (
            lambda d: pq.write_table(
                pq.read_table(d / "trajectory.parquet").slice(0, 7), d / "trajectory.parquet"
            ),
            "trajectory.parquet",
        ),
        (
            lambda d: pq.write_table(
                pq.read_table(d / "formation.parquet").drop_columns(["R_star"]),
                d / "formation.parquet",
            ),
            "formation.parquet",
        ),
        (lambda d: (d / INCOMPLETE_FILE).write_text("x"), "incomplete"),
    ],
)
def test_plot_reports_a_malformed_run_folder(
    damage: Callable[[Path], object], named: str, small_run: Path, tmp_path: Path
) -> None:
    d = _copy(small_run, tmp_path / "r")
    damage(d)
    res = invoke("plot", str(d), "--no-gif")
    assert res.exit_code == 2, (res.exit_code, res.stderr, res.exception)
    assert named in one_line(res.stderr)


def test_read_run_names_the_file_of_a_parquet_mismatch(small_run: Path, tmp_path: Path) -> None:
    d = _copy(small_run, tmp_path / "r")
    table = pq.read_table(d / "trajectory.parquet")
    pq.write_table(pa.concat_tables([table, table.slice(0, 3)]), d / "trajectory.parquet")
    with pytest.raises(RunFolderError, match=r"trajectory\.parquet"):
        read_run(d)


# -- the staging folder ---------------------------------------------------------------------------


def test_staged_folder_is_marked_until_committed(tmp_path: Path) -> None:
    stage = StagedFolder(tmp_path / "r")
    assert (stage.path / INCOMPLETE_FILE).is_file() and not (tmp_path / "r").exists()
    (stage.path / "metrics.json").write_text("{}")
    assert stage.commit() == tmp_path / "r"
    assert not (tmp_path / "r" / INCOMPLETE_FILE).exists()
    assert staging_left(tmp_path) == []


def test_staged_folder_keeps_the_run_when_out_appears_meanwhile(tmp_path: Path) -> None:
    stage = StagedFolder(tmp_path / "r")
    (stage.path / "metrics.json").write_text("{}")
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "other").write_text("x")
    with pytest.raises(RunFolderError, match="written to"):
        stage.commit()
    assert (stage.path / "metrics.json").is_file(), "the finished run was lost"


# -- light commands start light -------------------------------------------------------------------

HEAVY = ("numba", "matplotlib", "pyarrow", "scipy.spatial", "scipy.special", "pyproj")


@pytest.mark.parametrize("argv", [["--version"], ["list"], ["params", "paper-ellipse", "--json"]])
def test_light_commands_do_not_import_the_heavy_libraries(argv: list[str]) -> None:
    code = (  # main() ends the process with os._exit: look at sys.modules just before
        "import os, sys\n"
        f"sys.argv = ['swarmband', *{argv!r}]\n"
        "real_exit = os._exit\n"
        "def report(code):\n"
        f"    print('HEAVY', sorted(m for m in {HEAVY!r} if m in sys.modules), flush=True)\n"
        "    real_exit(code)\n"
        "os._exit = report\n"
        "from swarmband.cli import main\n"
        "main()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "HEAVY []", proc.stdout


# -- signals at any moment: SIGINT, SIGTERM, SIGKILL ------------------------------------------

EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _caught(pid: int, sig: int) -> bool:
    """Whether the process has a handler of its own for ``sig`` (from /proc)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


def _staging(parent: Path) -> Path | None:
    found = [p for p in parent.glob("r.incomplete-*")]
    return found[0] if found else None


def _phase_reached(phase: str, proc: subprocess.Popen[str], parent: Path) -> bool:
    """Conditions, not durations: the moment each phase has begun."""
    if phase == "startup":
        return _caught(proc.pid, signal.SIGTERM)
    st = _staging(parent)
    if st is None:
        return False
    if phase == "mid-run":
        return True
    if phase == "writing":
        return any(st.glob("trajectory.parquet*"))
    if phase == "figures":
        return (st / "figures").is_dir() and any((st / "figures").iterdir())
    raise AssertionError(phase)


# paper-circle, 10 robots; mid-run needs a run far longer than the wait for its phase.
PHASE_ARGS = {
    "startup": ["--set", "sim.duration=2", "--no-figures"],
    "mid-run": ["--set", "sim.duration=5000", "--set", "sim.record_every=10", "--no-figures"],
    # 120 robots: the metrics and files take long enough for a signal to land while writing
    "writing": ["--set", "sim.duration=20", "--set", "swarm.n_robots=120", "--no-figures"],
    "figures": ["--set", "sim.duration=20"],
}


def _exited(pid: int) -> bool:
    """Whether the child has exited (without reaping it)."""
    return os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None


def _start_and_signal(
    tmp_path: Path, phase: str, sig: int, seed: int
) -> tuple[subprocess.Popen[str], str, float, bool]:
    """Run, wait for ``phase``, send ``sig`` a little later; returns (process, stderr, steps
    of the full run, whether the signal was sent before the run had written its folder)."""
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmband", "run", "paper-circle", "--out", str(out),
         *PHASE_ARGS[phase]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 240.0  # bounded: a hung run fails the test
        while not _phase_reached(phase, proc, tmp_path):
            assert proc.poll() is None, f"the run ended before {phase}: {proc.communicate()}"
            assert time.monotonic() < deadline, f"{phase} never came"
            time.sleep(0.005)
        time.sleep(random.Random(seed).uniform(0.0, 0.05))  # somewhere within the phase
        sent = not _exited(proc.pid)
        # The run folder in place means every file is written: no signal then, the work is
        # done (on a fast machine the writing can end within the wait above).
        late = out.exists()
        sent = sent and not late
        if sent:
            proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    full = round(float(PHASE_ARGS[phase][1].split("=")[1]) / 0.05)
    return proc, stderr, full, sent


def _check_folder_or_nothing(out: Path, full_steps: int) -> dict[str, object] | None:
    """What is left at ``out``: nothing, or a readable folder whose status is honest."""
    if not out.exists():
        return None
    assert not (out / INCOMPLETE_FILE).exists()
    doc = json.loads((out / "metrics.json").read_text())
    traj = read_run(out)
    assert pq.read_table(out / "trajectory.parquet").num_rows == traj.n_steps * traj.n_robots
    last = traj.t[-1] / 0.05 if traj.n_steps else -1
    if doc["status"] == "complete":
        assert round(last) == full_steps, "a folder marked complete lacks steps"
    else:
        assert doc["status"] == "interrupted" and round(last) <= full_steps
    return doc


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("phase", ["startup", "mid-run", "writing", "figures"])
def test_a_signal_at_any_moment_leaves_one_line_and_an_honest_folder(
    phase: str, sig: int, tmp_path: Path
) -> None:
    proc, stderr, full, sent = _start_and_signal(tmp_path, phase, sig, seed=len(phase) + sig)
    if not sent:  # the run ended (or wrote its folder) first: it must have ended whole
        assert proc.returncode == 0, stderr
        doc = _check_folder_or_nothing(tmp_path / "r", full)
        assert doc is not None and doc["status"] == "complete"
        return
    assert proc.returncode == EXIT[sig], (proc.returncode, stderr)
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines and lines[-1].startswith("swarmband: interrupted"), stderr
    assert staging_left(tmp_path) == [], "a staging folder was left behind"
    doc = _check_folder_or_nothing(tmp_path / "r", full)
    if phase == "startup":
        assert doc is None or doc["status"] == "complete"
    if phase == "mid-run":
        assert doc is not None and doc["status"] == "interrupted"
        assert 0 < read_run(tmp_path / "r").n_steps
        assert doc["duration_simulated"] < 5000.0
    if phase in ("writing", "figures") and doc is not None:
        # the simulation had finished: the data is whole whatever the status
        assert round(read_run(tmp_path / "r").t[-1] / 0.05) == full
    if phase == "figures" and doc is not None and doc["status"] == "interrupted":
        assert not any((tmp_path / "r" / "figures").iterdir()), "partial figures were kept"


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("phase", ["startup", "mid-run", "writing"])
def test_sigkill_leaves_the_previous_state_or_a_marked_folder(phase: str, tmp_path: Path) -> None:
    proc, _, full, sent = _start_and_signal(tmp_path, phase, signal.SIGKILL, seed=len(phase))
    assert proc.returncode == (-signal.SIGKILL if sent else 0)
    out = tmp_path / "r"
    _check_folder_or_nothing(out, full)
    for left in staging_left(tmp_path):
        assert (left / INCOMPLETE_FILE).is_file(), "an unmarked half-written folder"
        with pytest.raises(RunFolderError, match="incomplete"):
            read_run(left)
    if phase == "mid-run":
        assert not out.exists(), "a killed run must not leave a folder that looks valid"


def test_sigterm_handler_is_not_installed_by_importing_the_library() -> None:
    """Only the command line takes charge of signals; the library leaves them alone."""
    code = "import signal, swarmband.cli, swarmband.sim; print(signal.getsignal(signal.SIGTERM))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip() == str(signal.SIG_DFL), proc.stdout + proc.stderr


# -- a slow first compiled step says it is compiling -----------------------------------------


def test_a_slow_first_compiled_step_says_it_is_compiling(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first step is made slow by waiting for the notice (a condition, not a duration)."""
    import threading

    from swarmband.cli import run as run_cmd
    from swarmband.workflow import Prepared

    said = threading.Event()
    real_say, real_run = run_cmd._CompileNotice._say, Prepared.run

    def say() -> None:
        real_say()
        said.set()

    def slow_first_step(self: Prepared, progress=None, stop=None):  # type: ignore[no-untyped-def]
        assert said.wait(60.0), "no notice while the first step took long"
        return real_run(self, progress, stop=stop)

    monkeypatch.setattr(run_cmd._CompileNotice, "_say", staticmethod(say))
    monkeypatch.setattr(run_cmd, "COMPILE_NOTICE_AFTER", 0.01)
    monkeypatch.setattr(Prepared, "run", slow_first_step)
    res = invoke("run", "paper-circle", "--out", str(tmp_path / "r"), *SHORT,
                 "--set", "sim.kernel=numba", "--set", "formation.reading.avoid=distance")
    assert res.exit_code == 0, res.stderr
    assert "compiling the Numba kernels" in res.stderr


def test_no_compile_notice_for_the_numpy_path() -> None:
    from swarmband.cli.run import _CompileNotice
    from swarmband.workflow import prepare

    notice = _CompileNotice(prepare("paper-circle", {"sim.kernel": "numpy"}))
    assert notice._timer is None


def test_a_first_ctrl_c_while_compiling_is_acknowledged_at_once(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The first signal stops the run at its next step, which the compile holds back: the
    notice says so while it compiles, and how to stop now; after the first step, nothing."""
    import signal as sig

    from swarmband.cli import run as run_cmd
    from swarmband.cli import signals
    from swarmband.workflow import prepare

    monkeypatch.setattr(run_cmd, "COMPILE_NOTICE_AFTER", 0.01)
    monkeypatch.setattr(run_cmd, "_WATCH_EVERY", 0.01)
    monkeypatch.setitem(signals._state, "received", None)
    plan = prepare("paper-circle", {"sim.kernel": "numba"})
    notice = run_cmd._CompileNotice(plan)
    watcher = notice._timer
    assert watcher is not None
    signals._state["received"] = sig.SIGINT  # what the handler notes on a first Ctrl-C
    watcher.join(30.0)
    assert not watcher.is_alive()
    err = capsys.readouterr().err
    assert "compiling the Numba kernels" in err
    assert "press Ctrl-C again to stop now" in err and err.count("\n") == 2
    assert "still compiling" not in err  # (after 60 s only: see below)
    notice.done()
    # The first step done before any signal: the notice ends without a word about stopping.
    monkeypatch.setitem(signals._state, "received", None)
    monkeypatch.setattr(run_cmd, "COMPILE_NOTICE_AFTER", 30.0)
    quiet = run_cmd._CompileNotice(plan)
    watcher = quiet._timer
    assert watcher is not None
    quiet.done()
    signals._state["received"] = sig.SIGINT
    watcher.join(30.0)
    assert not watcher.is_alive() and capsys.readouterr().err == ""


def test_a_long_compile_says_how_to_compile_ahead_of_time(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Once, after STILL_COMPILING_AFTER seconds of compiling (here made short)."""
    import time

    from swarmband.cli import run as run_cmd
    from swarmband.cli import signals
    from swarmband.workflow import prepare

    monkeypatch.setattr(run_cmd, "COMPILE_NOTICE_AFTER", 0.01)
    monkeypatch.setattr(run_cmd, "STILL_COMPILING_AFTER", 0.05)
    monkeypatch.setattr(run_cmd, "_WATCH_EVERY", 0.01)
    monkeypatch.setitem(signals._state, "received", None)
    notice = run_cmd._CompileNotice(prepare("paper-circle", {"sim.kernel": "numba"}))
    deadline = time.monotonic() + 30.0
    err = ""
    while "still compiling" not in err and time.monotonic() < deadline:
        time.sleep(0.05)
        err += capsys.readouterr().err
    time.sleep(0.2)  # long enough for a second hint, if there were one
    notice.done()
    err += capsys.readouterr().err
    assert err.count("still compiling") == 1 and "python -m swarmband.sim.warm" in err
