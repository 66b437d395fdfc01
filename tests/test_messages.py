"""The messages of bad input: each names the argument, key or file, and says what is allowed
in the words of the front end the user called (``overrides=`` in the library, ``--set`` on
the command line)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import swarmband as sb
import swarmband.scenarios as S
from cli_output import one_line
from swarmband.cli import app
from swarmband.errors import InvalidInput, UnknownName
from swarmband.formations import Formation, check_dispersion, propose
from swarmband.workflow import prepare

runner = CliRunner()
SHORT = {"sim.duration": 0.5}


def load_error(name: str, items: list[str]) -> S.ScenarioError:
    with pytest.raises(S.ScenarioError) as info:
        S.load(name, items)
    return info.value


# --- the formations: the bound (29), gamma, the presets ------------------------------------


@pytest.mark.parametrize("n", [2.5, 10.0, True, np.bool_(True), "10", 0, -3, np.int64(0)])
def test_the_bound_29_takes_a_robot_count_only(n: object) -> None:
    f = sb.get_preset("paper-ellipse").formation
    with pytest.raises(InvalidInput, match=r"^n_robots") as info:
        f.dR_avoid_max(n)  # type: ignore[arg-type]
    assert ">= 1" in str(info.value)
    with pytest.raises(InvalidInput, match=r"^n_robots"):
        check_dispersion(f, n)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match=r"^n_robots"):
        propose(n)  # type: ignore[arg-type]


def test_the_bound_29_of_one_robot_is_the_perimeter_and_numpy_counts_count() -> None:
    """(29) is perimeter / N for any N >= 1: one robot alone has the whole perimeter."""
    f = sb.get_preset("paper-ellipse").formation
    assert f.dR_avoid_max(1) == f.perimeter
    assert f.dR_avoid_max(np.int64(10)) == f.dR_avoid_max(10) == f.perimeter / 10
    assert type(f.dR_avoid_max(np.int32(4))) is float


@pytest.mark.parametrize("gamma", ["1e9", "1e-9"])
def test_gamma_out_of_range_says_the_range_the_schema_enforces(gamma: str) -> None:
    err = load_error("paper-ellipse", [f"formation.gamma={gamma}"])
    assert err.key == "formation.gamma"
    said = "is not allowed: must be > 0 and <= 1e6 (B / A, at least 1e-6)"
    assert err.message.endswith(said), str(err)
    base = dict(R_star=24.0, dR_in=2.0, dR_out=2.0, dR_avoid=4.4)
    Formation(**base, gamma=1e-6)
    Formation(**base, gamma=1e6)  # the bounds themselves are allowed
    with pytest.raises(ValueError, match=r"must be > 0 and <= 1e6 \(B / A, at least 1e-6\)"):
        Formation(**base, gamma=float(gamma))


def test_get_preset_of_a_builtin_scenario_says_where_the_scenarios_are() -> None:
    with pytest.raises(UnknownName) as info:
        sb.get_preset("tuned-ellipse")
    msg = str(info.value)
    assert "'tuned-ellipse'" in msg and "\n" not in msg
    assert all(name in msg for name in sb.PRESETS)
    for said in ("swarmband list", "swarmband.simulate(NAME)", "`swarmband run NAME`"):
        assert said in msg, msg
    # what it says gives the scenario's formation
    assert "swarmband.scenarios.load(NAME).scenario.formation.formation()" in msg
    assert S.load("tuned-ellipse").scenario.formation.formation().dR_avoid == 10.5


# --- scenario keys: --set and its indices, swarm.params ------------------------------------


@pytest.mark.parametrize(
    ("item", "where"),
    [
        ("swarm.params.max_speed=1.5", "swarm.params: max_speed = 1.5 is not allowed in params: "
         "set swarm.max_speed"),
        ("swarm.params.gain=1.5",
         "swarm.params: gain = 1.5 is not allowed in params: set swarm.gain"),
        ("swarm.groups=[{count = 10, params = {max_speed = 2}}]",
         "swarm.groups.0.params: max_speed = 2.0 is not allowed in params: set the group's "
         "max_speed"),
    ],
)  # fmt: skip
def test_speed_and_gain_in_params_are_refused_naming_their_own_keys(item: str, where: str) -> None:
    """They were passed twice to the fleet (an internal error) or, in a group, overrode the
    group's max_speed unseen."""
    err = load_error("paper-circle", [item])
    assert err.source == f"--set {item} (on builtin:paper-circle)", str(err)
    assert f"{err.key}: {err.message}".startswith(where), str(err)


@pytest.mark.parametrize(
    ("name", "item", "message"),
    [
        ("obstacle-pass", "obstacles.-1.radius=2",
         "obstacles has 1 entry: name it by its index, 0 (counted from 0, as the errors count "
         "them), not -1"),
        ("obstacle-pass", "obstacles.+1.radius=2", "obstacles has 1 entry: name it by its index"),
        ("paper-influx", "events.-1.time=3",
         "events has 2 entries: name one by its index, 0-1 (counted from 0, as the errors count "
         "them), not -1"),
        ("paper-influx", "formation.stages.-1.gamma=0.5",
         "formation.stages has 1 entry: name it by its index, 0"),
        ("paper-circle", "obstacles.-1.radius=2", "the scenario has no [[obstacles]] entries"),
        ("paper-circle", "formation.stages.-1.gamma=0.5",
         "the scenario has no [[formation.stages]] entries"),
        ("surfaces-rings", "surfaces.-1.R_star=3", "surfaces has 2 entries: name one by its index"),
        ("obstacle-pass", "obstacles.0.position.0=2",
         "obstacles.0.position is a value, not a section: set obstacles.0.position=VALUE"),
        ("obstacle-pass", "obstacles.0.radius.x=2", "obstacles.0.radius is a value, not a section"),
    ],
)  # fmt: skip
def test_a_bad_index_says_which_indices_there_are(name: str, item: str, message: str) -> None:
    err = load_error(name, [item])
    assert str(err).startswith(f"--set: {item.split('=')[0]}: "), str(err)
    assert message in str(err), str(err)
    assert "no such section" not in str(err) and "array of tables: set" not in str(err)


def test_a_negative_index_on_the_command_line_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "o"
    res = runner.invoke(app, ["run", "obstacle-pass", "--out", str(out), "--set",
                              "obstacles.-1.radius=2"])  # fmt: skip
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert line == (
        "swarmband: error: --set: obstacles.-1.radius: obstacles has 1 entry: name it by its "
        "index, 0 (counted from 0, as the errors count them), not -1"
    ), line
    assert not out.exists()


# --- input nested too deep -----------------------------------------------------------------


def _nested(n: int) -> str:
    return "[" * n + "]" * n


@pytest.mark.parametrize("text", [f"x = {_nested(900)}", "x = " + "{a = " * 900 + "1" + "}" * 900])
def test_a_toml_file_nested_too_deep_is_bad_input_naming_the_file(
    text: str, tmp_path: Path
) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(S.ScenarioError) as info:
        S.load(str(path))
    assert info.value.source == str(path) and info.value.key == "", str(info.value)
    assert "nested too deep" in str(info.value) or "malformed TOML" in str(info.value)
    res = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert one_line(res.stderr).startswith(f"swarmband: error: {path}: ")


def test_a_set_value_nested_too_deep_is_bad_input(tmp_path: Path) -> None:
    item = f"init.positions={_nested(900)}"
    err = load_error("paper-circle", [item])
    assert str(err).startswith("--set: init.positions: the value has arrays or inline tables "
                               "nested too deep"), str(err)  # fmt: skip
    res = runner.invoke(app, ["run", "paper-circle", "--out", str(tmp_path / "o"), "--set", item])
    assert res.exit_code == 2
    assert one_line(res.stderr).startswith("swarmband: error: --set: init.positions: ")


def test_a_table_nested_too_deep_for_repr_is_one_line(tmp_path: Path) -> None:
    """A value deeper than repr can go is shown by its first levels."""
    path = tmp_path / "deep.toml"
    path.write_text(S.builtin_text("paper-circle") + "\n[swarm.params" + ".a" * 3000 + "]\nb = 1\n")
    err = load_error(str(path), [])
    assert err.key == "swarm.params.a" and err.message.startswith("must be a number, got {'a': ")
    res = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert one_line(res.stderr).startswith(f"swarmband: error: {path}: swarm.params.a: ")


# --- the library's arguments: seed, overrides ----------------------------------------------


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True, np.bool_(True), np.float64(2.0)])
def test_a_seed_that_is_no_integer_from_0_is_refused_naming_seed(seed: object) -> None:
    with pytest.raises(InvalidInput, match=r"^seed must be an integer >= 0") as info:
        prepare("paper-circle", SHORT, seed=seed)  # type: ignore[arg-type]
    assert str(info.value).endswith(f"got {seed!r}"), str(info.value)


def test_a_numpy_integer_seed_is_its_python_value() -> None:
    assert prepare("paper-circle", SHORT, seed=np.int64(3)).spec.seed == 3  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="seed must be an integer >= 0"):
        prepare("paper-circle", SHORT, seed=np.int64(-1))  # type: ignore[arg-type]


def test_numpy_values_in_overrides_are_the_python_values_they_hold() -> None:
    plan = prepare(
        "paper-circle",
        {
            "swarm.n_robots": np.int64(12),
            "formation.kappa": np.float64(0.5),
            "formation.perp": np.bool_(False),
            "center.position": np.array([1.0, 2.0]),
            "swarm.params": {"wheelbase": np.float32(0.5)},
            "swarm.vehicle": np.str_("ackermann"),
        },
    )
    sc = plan.loaded.scenario
    assert sc.swarm.n_robots == 12 and type(sc.swarm.n_robots) is int
    assert sc.formation.kappa == 0.5 and sc.formation.perp is False
    assert sc.center.position == (1.0, 2.0) and sc.swarm.params == {"wheelbase": 0.5}
    assert plan.spec.swarm.init_pos.shape == (12, 2) and sc.swarm.vehicle == "ackermann"


def test_library_errors_name_the_overrides_argument_and_the_cli_set(tmp_path: Path) -> None:
    with pytest.raises(S.ScenarioError) as info:
        prepare("paper-circle", {"swarm.n_robot": 3})
    assert str(info.value).startswith("overrides: swarm.n_robot: no such key"), str(info.value)
    with pytest.raises(S.ScenarioError) as info:
        sb.simulate("paper-circle", overrides={"swarm.n_robots": -3, "sim.duration": 1})
    assert info.value.source == "overrides swarm.n_robots=-3 (on builtin:paper-circle)"
    with pytest.raises(S.ScenarioError) as info:  # checked by the build: a file it names
        prepare("paper-circle", {"center.path": "gpx", "center.file": "missing.gpx"})
    assert info.value.source.startswith("overrides center.file=") and "--set" not in str(
        info.value
    ), str(info.value)
    with pytest.raises(S.ScenarioError) as info:
        prepare("paper-circle", ["swarm.n_robots"])
    assert str(info.value).startswith("overrides: swarm.n_robots: expected section.key=value")
    # the command line's --set, through the same functions
    res = runner.invoke(
        app, ["run", "paper-circle", "--out", str(tmp_path / "o"), "--set", "swarm.n_robots=-3"]
    )
    assert res.exit_code == 2
    line = one_line(res.stderr)
    assert "--set swarm.n_robots=-3 (on builtin:paper-circle): swarm.n_robots:" in line, line
    assert "overrides" not in line and not (tmp_path / "o").exists()


def test_an_override_nested_too_deep_or_holding_itself_is_bad_input() -> None:
    deep: list[object] = []
    for _ in range(5000):
        deep = [deep]
    itself: list[object] = []
    itself.append(itself)
    for value in (deep, itself, {"a": itself}):
        with pytest.raises(InvalidInput, match=r"^overrides: init.positions: .*nested too deep"):
            prepare("paper-circle", {"init.positions": value})
