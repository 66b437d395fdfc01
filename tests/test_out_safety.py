"""One writer per run folder, ``--force`` that deletes only what swarmband wrote, ``export``'s
failures as one line, and the modes of what is written (the umask's)."""

from __future__ import annotations

import errno
import io
import json
import os
import re
import resource
import shutil
import signal
import stat
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pyarrow as pa
import pytest
from typer.testing import CliRunner

import swarmband as sb
import swarmband.io.mcap as mcap_module
import swarmband.io.staging as staging
from swarmband.cli import app
from swarmband.io import MANIFEST_FILE, FolderBusy, RunFolderError, StagedFolder, read_run
from swarmband.sweep.store import write_atomic, write_table

runner = CliRunner()
SHORT = ["--set", "sim.duration=2", "--no-figures"]
DEADLINE = 240.0  # seconds: a bounded wait for a condition, never a measure of speed


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args))


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def leftovers(parent: Path) -> list[str]:
    return sorted(
        p.name for p in parent.iterdir()
        if ".incomplete-" in p.name or ".old-" in p.name or p.name.endswith(".lock")
    )  # fmt: skip


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder with its figures, written by ``swarmband run``."""
    out = tmp_path_factory.mktemp("made") / "r"
    res = invoke("run", "paper-circle", "--out", str(out), "--set", "sim.duration=2")
    assert res.exit_code == 0, res.stderr
    return out


def copy_of(src: Path, parent: Path) -> Path:
    out = parent / "r"
    shutil.copytree(src, out)
    return out


# -- one run at a time into one --out ----------------------------------------------------------


def test_a_second_staged_folder_for_the_same_out_is_refused_at_once(tmp_path: Path) -> None:
    out = tmp_path / "r"
    first = StagedFolder(out)
    with pytest.raises(FolderBusy) as err:
        StagedFolder(out, force=True)
    msg = str(err.value)
    assert f"pid {os.getpid()}" in msg and str(first.path) in msg, msg
    assert [p.name for p in tmp_path.iterdir() if ".incomplete-" in p.name] == [first.path.name]
    (first.path / "metrics.json").write_text("{}")
    first.commit()
    second = StagedFolder(out, force=True)  # the lock went with the commit
    second.discard()
    assert leftovers(tmp_path) == []


def test_a_second_run_into_the_same_out_is_refused_and_the_first_keeps_its_run(
    tmp_path: Path,
) -> None:
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmband", "run", "paper-circle", "--out", str(out),
         "--set", "sim.duration=5000", "--set", "sim.record_every=10", "--no-figures"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + DEADLINE
        while not any(tmp_path.glob("r.incomplete-*")):  # the first run has begun writing
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the first run never staged its folder"
            time.sleep(0.01)
        res = invoke("run", "paper-circle", "--out", str(out), *SHORT)
        assert res.exit_code == 2, (res.exit_code, res.stderr)
        line = one_line(res.stderr)
        assert f"pid {proc.pid}" in line and "another swarmband run" in line, line
        assert proc.poll() is None, "the refused run stopped the first one"
        proc.send_signal(signal.SIGTERM)  # the first run writes what it computed
        _, stderr = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, stderr
    assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"
    assert read_run(out).n_steps > 0
    assert leftovers(tmp_path) == []


def test_a_killed_runs_lock_does_not_block_the_next_run(tmp_path: Path) -> None:
    out = tmp_path / "r"
    holder = (
        "import sys, time\n"
        "from swarmband.io import StagedFolder\n"
        f"s = StagedFolder({str(out)!r})\n"
        "print(s.path, flush=True)\n"
        "time.sleep(600)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip(), "the holder did not stage its folder"
        assert (tmp_path / "r.lock").is_file()
        proc.kill()
        proc.wait(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (tmp_path / "r.lock").is_file()  # left behind by the killed run, no longer held
    stage = StagedFolder(out)
    (stage.path / "metrics.json").write_text("{}")
    assert stage.commit() == out
    assert not (tmp_path / "r.lock").exists()


def _kept_path(message: str) -> Path:
    found = re.search(r"written to (\S+) instead", message)
    assert found, message
    return Path(found.group(1))


def test_a_run_whose_out_was_taken_meanwhile_keeps_its_folder(tmp_path: Path) -> None:
    """The error names the folder the run is in, and that folder is there (the writer
    discards its stage on any error, as the command line does)."""
    out = tmp_path / "r"
    result = sb.simulate("paper-circle", overrides={"sim.duration": 1.0})
    stage = StagedFolder(out)
    out.mkdir()
    (out / "theirs.txt").write_text("another program's")
    with pytest.raises(RunFolderError) as err:
        result.write(out, figures=False, stage=stage)
    kept = _kept_path(str(err.value))
    assert kept.is_dir(), f"{kept} named but gone"
    assert read_run(kept).n_steps == result.trajectory.n_steps
    assert (out / "theirs.txt").read_text() == "another program's"


def test_a_folder_appearing_between_the_check_and_the_rename_keeps_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "r"
    real = staging.check_out

    def check_then_taken(path: Path, *, force: bool = False) -> None:
        real(path, force=force)
        if not path.exists() and any(tmp_path.glob("r.incomplete-*/metrics.json")):
            path.mkdir()
            (path / "theirs.txt").write_text("x")

    monkeypatch.setattr(staging, "check_out", check_then_taken)
    stage = StagedFolder(out)
    (stage.path / "metrics.json").write_text("{}")
    with pytest.raises(RunFolderError) as err:
        stage.commit()
    stage.discard()
    kept = _kept_path(str(err.value))
    assert (kept / "metrics.json").read_text() == "{}"
    assert (out / "theirs.txt").read_text() == "x"


# -- --force deletes only what swarmband wrote ---------------------------------------------------


@pytest.mark.parametrize("manifest", [True, False], ids=["manifest", "older-folder"])
@pytest.mark.parametrize(
    "mine", ["figures/my_thesis_plot.png", "figures/deep/er/notes.txt", "data/extra.csv"]
)
def test_force_refuses_a_folder_with_a_users_file_anywhere(
    mine: str, manifest: bool, run_folder: Path, tmp_path: Path
) -> None:
    out = copy_of(run_folder, tmp_path)
    if not manifest:  # as written before the manifest
        (out / MANIFEST_FILE).unlink()
    (out / mine).parent.mkdir(parents=True, exist_ok=True)
    (out / mine).write_bytes(b"precious")
    before = snapshot(out)
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--force")
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    assert str(out / mine) in one_line(res.stderr)
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


def test_force_refuses_metrics_and_a_figure_that_are_not_a_run(tmp_path: Path) -> None:
    mine = tmp_path / "r"
    (mine / "figures").mkdir(parents=True)
    (mine / "metrics.json").write_text('{"mine": 1}')
    (mine / "figures" / "precious.png").write_bytes(b"precious")
    res = invoke("run", "paper-circle", "--out", str(mine), *SHORT, "--force")
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "not a swarmband run folder" in line and "precious.png" in line, line
    assert (mine / "figures" / "precious.png").read_bytes() == b"precious"


def test_force_refuses_a_file_changed_since_swarmband_wrote_it(
    run_folder: Path, tmp_path: Path
) -> None:
    out = copy_of(run_folder, tmp_path)
    with (out / "scenario.toml").open("a") as fh:
        fh.write("# my notes on this run\n")
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--force")
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert str(out / "scenario.toml") in line and "changed" in line, line
    assert (out / "scenario.toml").read_text().endswith("# my notes on this run\n")


def test_force_replaces_a_folder_after_export_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert invoke("run", "paper-circle", "--out", str(out), *SHORT).exit_code == 0
    res = invoke("export", str(out), "--mcap")
    assert res.exit_code == 0, res.stderr
    res = invoke("plot", str(out), "--no-gif")
    assert res.exit_code == 0, res.stderr
    listed = json.loads((out / MANIFEST_FILE).read_text())["files"]
    assert "run.mcap" in listed and "figures/snapshots.png" in listed, listed
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--force",
                 "--set", "swarm.n_robots=5")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    assert not (out / "run.mcap").exists() and not any((out / "figures").iterdir())
    assert read_run(out).n_robots == 5
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("manifest", [True, False], ids=["manifest", "older-folder"])
def test_force_replaces_a_swarm_folder(manifest: bool, tmp_path: Path) -> None:
    """What ``swarmband swarm`` writes: the run folder plus runtime.json and run.mcap."""
    out = tmp_path / "r"
    result = sb.simulate("paper-circle", overrides={"sim.duration": 1.0})
    stage = StagedFolder(out)
    (stage.path / "runtime.json").write_text('{"processes": 10}\n')
    mcap_module.write_mcap(stage.path / "run.mcap", result.trajectory)
    result.write(out, figures=False, stage=stage)
    if not manifest:
        (out / MANIFEST_FILE).unlink()
    res = invoke("run", "paper-circle", "--out", str(out), *SHORT, "--force")
    assert res.exit_code == 0, res.stderr
    assert not (out / "runtime.json").exists() and not (out / "run.mcap").exists()
    assert leftovers(tmp_path) == []


# -- export: a folder it cannot write, a disk that refuses the bytes ----------------------------


class _FullDisk(io.FileIO):
    """A file on a disk that fills up after a few kilobytes."""

    room = 4096

    def write(self, data: bytes) -> int:  # type: ignore[override]
        if self.tell() + len(data) > self.room:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(data)


@pytest.mark.parametrize("fault", ["full", "read-only"])
def test_export_that_cannot_write_is_one_line(
    fault: str, run_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = copy_of(run_folder, tmp_path)
    before = snapshot(out)

    def opener(path: str | Path, mode: str = "r", *a: object, **k: object) -> io.RawIOBase:
        if fault == "read-only":
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return io.BufferedWriter(_FullDisk(path, "w"))  # type: ignore[return-value]

    monkeypatch.setattr(mcap_module, "open", opener, raising=False)
    res = invoke("export", str(out), "--mcap")
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    line = one_line(res.stderr)
    assert str(out / "run.mcap") in line, line
    want = "no space left" if fault == "full" else "cannot write there (read-only file system)"
    assert want in line, line
    assert snapshot(out) == before, "export left a file behind"


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS], ids=["full", "read-only"])
def test_plot_that_cannot_write_is_one_line(
    code: int, run_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import swarmband.plot

    out = copy_of(run_folder, tmp_path)
    manifest = (out / MANIFEST_FILE).read_bytes()

    def refused(*a: object, **k: object) -> list[Path]:
        raise OSError(code, os.strerror(code), str(out / "figures" / "snapshots.png"))

    monkeypatch.setattr(swarmband.plot, "draw_all", refused)
    res = invoke("plot", str(out))
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    line = one_line(res.stderr)
    assert str(out / "figures") in line, line
    assert ("no space left" if code == errno.ENOSPC else "read-only file system") in line, line
    assert (out / MANIFEST_FILE).read_bytes() == manifest


def test_export_beyond_the_file_size_limit_is_one_line(run_folder: Path, tmp_path: Path) -> None:
    """A real refusal by the kernel (RLIMIT_FSIZE: EFBIG), in a process of its own."""
    out = copy_of(run_folder, tmp_path)
    before = snapshot(out)

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of the signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (8192, 8192))

    proc = subprocess.run(
        [sys.executable, "-m", "swarmband", "export", str(out), "--mcap"],
        capture_output=True, text=True, preexec_fn=limit, timeout=DEADLINE,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    line = one_line(proc.stderr)
    assert "McapError" not in proc.stderr and "file too large" in line, line
    assert snapshot(out) == before


# -- modes: the umask's, like any tool ----------------------------------------------------------


@pytest.fixture
def umask_027() -> Iterator[None]:
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def _modes(*folders: Path) -> dict[str, str]:
    paths = [p for f in folders for p in [f, *f.rglob("*")]]
    return {str(p): oct(stat.S_IMODE(p.stat().st_mode)) for p in paths}


def test_what_is_written_has_the_umasks_modes(umask_027: None, tmp_path: Path) -> None:
    """Run folders, their figures, run.mcap and a sweep's files: 0666 / 0777 & ~umask."""
    out = tmp_path / "r"
    assert invoke("run", "paper-circle", "--out", str(out), *SHORT).exit_code == 0
    assert invoke("export", str(out), "--mcap").exit_code == 0
    assert invoke("plot", str(out), "--no-gif").exit_code == 0
    sweep = tmp_path / "sweep"
    (sweep / "parts").mkdir(parents=True)
    write_atomic(sweep / "parts" / "a.json", b"{}")
    write_table(sweep, pa.table({"seed": [0]}))
    modes = _modes(out, sweep)
    assert str(out / "run.mcap") in modes and str(out / "figures" / "snapshots.png") in modes
    want = {p: oct(0o750 if Path(p).is_dir() else 0o640) for p in modes}
    assert modes == want
