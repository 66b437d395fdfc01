"""``swarmband.simulate``: the main workflow in one call, and the result that owns its export."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from matplotlib.figure import Figure

import swarmband as sb
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.io import RunFolderError, read_run
from swarmband.metrics import METRIC_NAMES, all_metrics
from swarmband.workflow import PLOT_KINDS, prepare

SHORT = {"sim.duration": 4.0}


@pytest.fixture(scope="module")
def result() -> sb.RunResult:
    return sb.simulate("paper-circle", overrides=SHORT, seed=3)


def test_simulate_is_load_build_and_run(result: sb.RunResult) -> None:
    loaded = S.load("paper-circle", ["sim.duration=4.0"])
    ref = sim.simulate(S.build(loaded.scenario, loaded.source, loaded.base_dir, seed=3))
    assert np.array_equal(result.trajectory.pos, ref.pos)
    assert result.spec.seed == 3 and result.trajectory.t[-1] == pytest.approx(4.0)
    assert not result.interrupted


def test_overrides_as_a_mapping_or_as_strings_agree() -> None:
    a = sb.simulate("paper-circle", {"sim.duration": 2.0, "swarm.n_robots": 6})
    b = sb.simulate("paper-circle", ["sim.duration=2.0", "swarm.n_robots=6"])
    assert a.trajectory.n_robots == 6
    assert np.array_equal(a.trajectory.pos, b.trajectory.pos)


def test_metrics_are_the_runs(result: sb.RunResult) -> None:
    assert set(result.metrics) == set(METRIC_NAMES)
    again = all_metrics(result.trajectory)
    for k, v in again.items():
        assert result.metrics[k] == v or (np.isnan(v) and np.isnan(result.metrics[k])), k


def test_to_pandas_is_the_trajectory_table(result: sb.RunResult, tmp_path: Path) -> None:
    df = result.to_pandas()
    tr = result.trajectory
    assert list(df.columns) == ["t", "robot", "x", "y", "heading", "speed", "active"]
    assert len(df) == tr.n_steps * tr.n_robots
    assert np.array_equal(df["x"].to_numpy().reshape(tr.n_steps, tr.n_robots), tr.pos[..., 0])
    out = result.write(tmp_path / "r", figures=False)
    table = pq.read_table(out / "trajectory.parquet").to_pandas()
    assert table.equals(df), "to_pandas() differs from the run folder's trajectory.parquet"


@pytest.mark.parametrize("kind", PLOT_KINDS)
def test_plot_gives_each_figure(kind: str, result: sb.RunResult) -> None:
    fig = result.plot(kind)
    assert isinstance(fig, Figure) and fig.axes


def test_plot_refuses_an_unknown_kind(result: sb.RunResult) -> None:
    with pytest.raises(ValueError, match="kind = 'pie'"):
        result.plot("pie")


def test_write_makes_a_run_folder_and_never_overwrites(
    result: sb.RunResult, tmp_path: Path
) -> None:
    out = result.write(tmp_path / "r")
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "complete" and doc["seed"] == 3
    assert any((out / "figures").iterdir())
    assert np.array_equal(read_run(out).pos, result.trajectory.pos)
    with pytest.raises(RunFolderError, match="--force"):
        result.write(out)
    other = sb.simulate("paper-circle", {"sim.duration": 2.0, "swarm.n_robots": 4})
    other.write(out, force=True, figures=False)
    assert read_run(out).n_robots == 4 and not any((out / "figures").iterdir())


def test_scenario_toml_reruns_the_same(result: sb.RunResult, tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(result.scenario_toml(), encoding="utf-8")
    again = sb.simulate(str(path))
    assert np.array_equal(again.trajectory.pos, result.trajectory.pos)


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"swarm.n_robots": "many"}, "n_robots"),
        ({"swarm.nope": 1}, "nope"),
        ({"sim.duration": object()}, "sim.duration"),
        ("sim.duration=2", "mapping"),
    ],
)
def test_bad_overrides_are_value_errors_naming_the_key(overrides: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        sb.simulate("paper-circle", overrides)  # type: ignore[arg-type]


def test_prepare_tells_the_warnings_without_running() -> None:
    plan = prepare("paper-circle", {"init.spread": 0.0})
    assert [w.key for w in plan.warnings] == ["init.spread"]
    assert plan.spec.swarm.n == 10


# -- who is at fault: only the library's own input-error type is the user's -------------------


def _run_with_engine_raising(exc: Exception, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    from typer.testing import CliRunner

    from swarmband.cli import app

    def boom(self: sim.Engine, *a: object, **k: object) -> None:
        raise exc

    monkeypatch.setattr(sim.Engine, "run", boom)
    return CliRunner().invoke(app, ["run", "paper-circle", "--out", str(tmp_path / "r")])


@pytest.mark.parametrize("exc", [ValueError("math domain error"), KeyError("x")])
def test_a_stray_value_error_is_an_internal_error(
    exc: Exception, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    res = _run_with_engine_raising(exc, tmp_path, monkeypatch)
    assert res.exit_code == 1, res.stderr
    assert res.stderr.startswith("swarmband: internal error: "), res.stderr
    assert not (tmp_path / "r").exists() and not list(tmp_path.iterdir())


def test_invalid_input_is_the_users_mistake(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from swarmband.errors import InvalidInput

    res = _run_with_engine_raising(InvalidInput("x must be > 0, got -1"), tmp_path, monkeypatch)
    assert res.exit_code == 2
    assert res.stderr.strip() == "swarmband: error: x must be > 0, got -1"


def test_library_errors_are_invalid_input() -> None:
    from swarmband.errors import InvalidInput

    f = sb.get_preset("paper-circle").formation
    with pytest.raises(InvalidInput):
        sb.swarm_velocity(np.ones((4, 3)), f)
    with pytest.raises(InvalidInput):
        sb.simulate("no-such-scenario")
    with pytest.raises(KeyError):  # an unknown preset is both
        sb.get_preset("no-such-preset")
    with pytest.raises(InvalidInput):
        sb.get_preset("no-such-preset")
