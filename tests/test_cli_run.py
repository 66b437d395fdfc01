"""``swarmband list`` and ``swarmband run``: the run folder and the error contract
(exit codes 0/1/2), end to end (a fresh interpreter) and in process (typer's CliRunner)."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import swarmband
import swarmband.metrics as M
import swarmband.scenarios as S
from cli_output import one_line
from swarmband.cli import app
from swarmband.io import read_run

runner = CliRunner()

RUN_FILES = {"scenario.toml", "trajectory.parquet", "formation.parquet", "metrics.json", "figures",
             ".swarmband-manifest.json"}  # fmt: skip
TRAJECTORY_COLUMNS = ["t", "robot", "x", "y", "heading", "speed", "active"]
FORMATION_COLUMNS = [
    "t", "xc", "yc", "phi", "R_star", "gamma", "dR_in", "dR_out", "dR_avoid", "n_active",
]  # fmt: skip
# the stable metric names of metrics.json
METRIC_NAMES = {
    "band_fraction_final", "time_to_band", "min_separation", "min_separation_all",
    "collisions", "spacing_cv", "front_fraction", "center_lag",
}  # fmt: skip
SHORT = ["--set", "sim.duration=10"]


def swarmband_cmd(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "swarmband", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def invoke(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args))


def xy(folder: Path) -> np.ndarray:
    t = pq.read_table(folder / "trajectory.parquet", columns=["x", "y"])
    return np.stack([t.column("x").to_numpy(), t.column("y").to_numpy()], axis=-1)


# -- swarmband list ----------------------------------------------------------------------------


def test_list_names_every_builtin_with_a_description() -> None:
    res = invoke("list")
    assert res.exit_code == 0, res.stderr
    lines = [line for line in res.stdout.splitlines() if line.strip()]
    names = S.builtin_names()
    assert len(lines) == len(names), "one line per built-in scenario"
    listed = dict(line.split(None, 1) for line in lines)
    assert set(listed) == set(names)
    for name, text in listed.items():
        assert text.strip() == S.load(name).scenario.description
        assert len(text.strip()) > 10, f"{name} has no real description"
    for required in (
        "paper-ellipse", "paper-circle", "paper-arc", "paper-influx", "paper-convoy",
        "field-ellipse", "field-line",
    ):  # fmt: skip
        assert required in names


# -- swarmband run: the run folder ------------------------------------------------------------


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``swarmband run paper-ellipse --set sim.duration=10 --no-figures`` in a fresh process."""
    out = tmp_path_factory.mktemp("cli") / "run"
    proc = swarmband_cmd("run", "paper-ellipse", "--out", str(out), *SHORT, "--no-figures")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return out


def test_run_writes_exactly_the_run_folder(run_dir: Path) -> None:
    assert {p.name for p in run_dir.iterdir()} == RUN_FILES
    assert (run_dir / "figures").is_dir()
    assert not any((run_dir / "figures").iterdir()), "--no-figures drew figures"


def test_run_trajectory_parquet(run_dir: Path) -> None:
    table = pq.read_table(run_dir / "trajectory.parquet")
    assert table.column_names == TRAJECTORY_COLUMNS
    T, n = 10 * 20 // 2 + 1, 10  # 10 s at dt 0.05, every 2nd step, 10 robots
    assert table.num_rows == T * n
    t = table.column("t").to_numpy()
    assert np.unique(t).size == T and t.min() == 0.0 and math.isclose(t.max(), 10.0)
    robot = table.column("robot").to_numpy()
    assert np.array_equal(robot.reshape(T, n), np.tile(np.arange(n), (T, 1)))
    assert table.schema.field("active").type == "bool"
    assert table.column("active").to_numpy(zero_copy_only=False).all()
    for c in ("x", "y", "heading", "speed"):
        assert np.all(np.isfinite(table.column(c).to_numpy())), c


def test_run_formation_parquet(run_dir: Path) -> None:
    table = pq.read_table(run_dir / "formation.parquet")
    assert table.column_names == FORMATION_COLUMNS
    assert table.num_rows == 101
    assert np.all(table.column("R_star").to_numpy() == 24.0)
    # gamma as printed in (4) (paper-ellipse's reading): B = R* / gamma, so B / A = 2
    assert np.all(table.column("gamma").to_numpy() == 2.0)
    assert np.all(table.column("dR_avoid").to_numpy() == 4.4)  # Table II, as printed
    assert np.all(table.column("n_active").to_numpy() == 10)


def test_run_metrics_json(run_dir: Path) -> None:
    doc = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    assert METRIC_NAMES <= set(doc)
    assert doc["version"] == swarmband.__version__
    assert doc["seed"] == 0
    assert doc["status"] == "complete"
    # the metrics are those of the written trajectory (NaN is written as null)
    again = M.all_metrics(read_run(run_dir))
    for k in METRIC_NAMES:
        v = again[k]
        if isinstance(v, float) and math.isnan(v):
            assert doc[k] is None, k
        else:
            assert math.isclose(doc[k], v, rel_tol=1e-12, abs_tol=1e-12), k


def test_run_scenario_toml_is_fully_resolved(run_dir: Path) -> None:
    data = tomllib.loads((run_dir / "scenario.toml").read_text(encoding="utf-8"))
    assert data["sim"]["duration"] == 10.0, "the --set override is not recorded"
    assert data["sim"]["seed"] == 0
    for section in ("swarm", "formation", "center", "init", "sim"):
        model = S.Scenario.model_fields[section].annotation
        for key, field in model.model_fields.items():  # type: ignore[union-attr]
            if field.default is not None and not field.is_required():
                assert key in data[section], f"{section}.{key} (a default) not written"
            if field.is_required():
                assert key in data[section], f"{section}.{key} not written"


def test_run_scenario_toml_reruns_to_the_same_trajectory(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    res = invoke("run", str(run_dir / "scenario.toml"), "--out", str(out), "--no-figures")
    assert res.exit_code == 0, res.stderr
    assert np.array_equal(xy(out), xy(run_dir))
    assert (out / "scenario.toml").read_text() == (run_dir / "scenario.toml").read_text()


def test_run_seed_changes_the_trajectory(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "seed1"
    res = invoke("run", "paper-ellipse", "--out", str(out), *SHORT, "--seed", "1", "--no-figures")
    assert res.exit_code == 0, res.stderr
    assert not np.array_equal(xy(out), xy(run_dir))
    assert json.loads((out / "metrics.json").read_text())["seed"] == 1
    assert tomllib.loads((out / "scenario.toml").read_text())["sim"]["seed"] == 1
    again = tmp_path / "seed1-again"
    res = invoke("run", str(out / "scenario.toml"), "--out", str(again), "--no-figures")
    assert res.exit_code == 0, res.stderr
    assert np.array_equal(xy(again), xy(out))


def test_run_quiet_prints_only_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "q"
    res = invoke("run", "paper-circle", "--out", str(out), "--set", "sim.duration=2", "--quiet",
                 "--no-figures")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    assert res.stdout.strip() == str(out)


def test_run_with_figures_writes_png_and_gif(tmp_path: Path) -> None:
    try:
        from swarmband.plot import draw_all  # noqa: F401
    except ImportError:
        pytest.skip("swarmband.plot.draw_all does not exist yet (the plot layer is being written)")
    out = tmp_path / "fig"
    res = invoke("run", "paper-ellipse", "--out", str(out), "--set", "sim.duration=5")
    assert res.exit_code == 0, res.stderr
    figs = list((out / "figures").iterdir())
    assert any(p.suffix == ".png" and p.stat().st_size > 0 for p in figs), figs
    printed = [ln.split("figure: ", 1)[1] for ln in res.stdout.splitlines() if "figure: " in ln]
    assert printed and all(Path(p).is_file() for p in printed), printed  # paths that exist
    assert any(p.suffix == ".gif" and p.stat().st_size > 0 for p in figs), figs


# -- bad input: exit 2, one line naming the file, the key path and what is allowed ------------


def _edit(old: str, new: str):  # type: ignore[no-untyped-def]
    def make(text: str) -> str:
        assert old in text
        return text.replace(old, new, 1)

    return make


FILE_CASES = {
    # id: (edit of paper-ellipse.toml, substrings the line must hold)
    "unknown-key": (
        _edit("n_robots = 10", 'n_robots = 10\ncolour = "red"'),
        ["swarm.colour", "unknown key", "allowed", "n_robots", "max_speed"],
    ),
    "wrong-type": (
        _edit("max_speed = 2.0", 'max_speed = "fast"'),
        ["swarm.max_speed", "'fast'", "number"],
    ),
    "epsilon-out-of-range": (
        _edit("epsilon = 0.001", "epsilon = 2"),
        ["formation.epsilon", "2", "(0, 0.5)"],
    ),
    "negative-R_star": (
        _edit("R_star = 24.0", "R_star = -1"),
        ["formation.R_star", "-1", "> 0"],
    ),
    "nan": (_edit("gamma = 0.5", "gamma = nan"), ["formation.gamma", "nan", "number"]),
    "dR_in-too-big": (_edit("dR_in = 2.0", "dR_in = 30.0"), ["formation.dR_in", "< R_star"]),
    "bad-vehicle": (
        _edit('vehicle = "holonomic"', 'vehicle = "tank"'),
        ["swarm.vehicle", "'tank'", "holonomic", "ackermann"],
    ),
    "malformed-toml": (_edit("[swarm]", "[swarm"), ["malformed TOML", "line"]),
}


@pytest.mark.parametrize("case", list(FILE_CASES))
def test_bad_scenario_file_exits_2_with_one_line(case: str, tmp_path: Path) -> None:
    edit, expected = FILE_CASES[case]
    scn = tmp_path / "bad.toml"
    scn.write_text(edit(S.builtin_text("paper-ellipse")), encoding="utf-8")
    res = invoke("run", str(scn), "--out", str(tmp_path / "out"), "--no-figures")
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    line = one_line(res.stderr)
    assert str(scn) in line, line
    for s in expected:
        assert s in line, (s, line)
    assert not (tmp_path / "out").exists()


def test_misspelt_key_is_named_as_unknown(tmp_path: Path) -> None:
    """swarm.n_robot for n_robots: named as the unknown key (not as n_robots missing)."""
    scn = tmp_path / "typo.toml"
    scn.write_text(
        S.builtin_text("paper-ellipse").replace("n_robots = 10", "n_robot = 10", 1),
        encoding="utf-8",
    )
    res = invoke("run", str(scn), "--out", str(tmp_path / "out"), "--no-figures")
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "swarm.n_robot:" in line and "unknown key" in line and "allowed" in line, line


ARG_CASES = {
    # id: (arguments after 'run', substrings the line must hold)
    "unknown-scenario": (
        ["no-such-scenario"],
        ["no-such-scenario", "unknown scenario", "paper-ellipse", ".toml"],
    ),
    "missing-file": (["missing.toml"], ["missing.toml", "no such scenario file"]),
    "set-unknown-key": (
        ["paper-ellipse", "--set", "swarm.nope=1"],
        ["--set", "swarm.nope", "no such key", "allowed", "n_robots"],
    ),
    "set-no-equals": (
        ["paper-ellipse", "--set", "swarm.n_robots"],
        ["--set", "swarm.n_robots", "section.key=value"],
    ),
    "set-no-section": (
        ["paper-ellipse", "--set", "R_star=3"],
        ["--set", "R_star", "section.key=value"],
    ),
    "set-out-of-range": (
        ["paper-ellipse", "--set", "formation.R_star=-1"],
        ["--set", "paper-ellipse", "formation.R_star", "> 0"],
    ),
    "set-nan": (
        ["paper-ellipse", "--set", "formation.gamma=nan"],
        ["paper-ellipse", "formation.gamma", "nan"],
    ),
    "set-dt-zero": (["paper-ellipse", "--set", "sim.dt=0"], ["sim.dt", "greater than 0"]),
    "unknown-option": (["paper-ellipse", "--bogus"], ["--bogus"]),
    "negative-seed": (["paper-ellipse", "--seed", "-1"], ["--seed"]),
}


@pytest.mark.parametrize("case", list(ARG_CASES))
def test_bad_arguments_exit_2_with_one_line(case: str, tmp_path: Path) -> None:
    args, expected = ARG_CASES[case]
    out = tmp_path / "out"
    res = invoke("run", *args, "--out", str(out), "--no-figures")
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    line = one_line(res.stderr)
    for s in expected:
        assert s in line, (s, line)
    assert not out.exists()


def test_set_unknown_section_lists_the_sections(tmp_path: Path) -> None:
    res = invoke("run", "paper-ellipse", "--set", "nosection.x=1", "--out", str(tmp_path / "o"))
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "nosection" in line and "allowed" in line and "formation" in line, line


def test_bad_input_end_to_end_no_traceback(tmp_path: Path) -> None:
    """Through a fresh interpreter: an out-of-range value in a file."""
    scn = tmp_path / "bad.toml"
    scn.write_text(
        S.builtin_text("paper-ellipse").replace("epsilon = 0.001", "epsilon = 2", 1),
        encoding="utf-8",
    )
    proc = swarmband_cmd("run", str(scn), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    line = one_line(proc.stderr)
    assert str(scn) in line and "formation.epsilon" in line and "(0, 0.5)" in line
    assert proc.stdout == ""


def test_warnings_are_one_line_each(tmp_path: Path) -> None:
    """A warning is one line naming the file and key, like the errors (rich used to wrap it
    at 80 columns when stderr was not a terminal)."""
    proc = swarmband_cmd(
        "run", "paper-ellipse", "--out", str(tmp_path / "o"), "--set", "sim.duration=0.5",
        "--set", "formation.dR_avoid=30", "--no-figures", "--quiet",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines, "dR_avoid above the bound (29) no longer warns"
    for line in lines:
        assert line.startswith("swarmband: warning: builtin:paper-ellipse"), lines
        assert "formation.dR_avoid" in line and "bound (29)" in line, lines


# -- Ctrl-C ----------------------------------------------------------------------------------


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process is POSIX only")
def test_ctrl_c_keeps_a_readable_interrupted_run_folder(tmp_path: Path) -> None:
    out = tmp_path / "convoy"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmband", "run", "paper-convoy", "--out", str(out),
         "--no-figures"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        # Wait for a condition, not for seconds: the run folder is being staged beside its
        # place once the simulation starts (start-up, however slow, is over by then).
        deadline = time.monotonic() + 240.0
        while not list(tmp_path.glob("convoy.incomplete-*")):
            assert proc.poll() is None, "the run ended before it could be interrupted"
            assert time.monotonic() < deadline, "the simulation never started"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert "Traceback" not in stderr
    assert "interrupted" in stderr
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] == "interrupted"
    assert doc["seed"] == 0 and doc["version"] == swarmband.__version__
    full_steps = round(560.0 / 0.1) // 10 + 1  # paper-convoy: 560 s, dt 0.1, every 10th step
    table = pq.read_table(out / "trajectory.parquet")
    assert table.column_names == TRAJECTORY_COLUMNS
    steps = np.unique(table.column("t").to_numpy()).size
    assert 0 < steps < full_steps
    assert table.num_rows == steps * 40
    assert pq.read_table(out / "formation.parquet").num_rows == steps
    assert doc["duration_simulated"] < 560.0
    assert read_run(out).n_steps == steps
