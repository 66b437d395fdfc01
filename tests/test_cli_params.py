"""`swarmband params`: the derived parameters as JSON and as a table, and the error contract."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import pytest
from pydantic import ValidationError
from typer.testing import CliRunner

import swarmband
from swarmband.cli import COMMANDS, app, create_app
from swarmband.cli import params as params_module
from swarmband.cli.errors import InputError, to_input_error
from swarmband.formations import PRESETS, Formation

DERIVED_KEYS = (
    "R_in", "R_out", "alpha_in", "alpha_out", "alpha_perp", "alpha_avoid", "perimeter",
    "dR_avoid_max",
)
INPUT_KEYS = (
    "shape", "R_star", "gamma", "dR_in", "dR_out", "dR_avoid", "kappa", "epsilon", "center",
    "heading",
)

runner = CliRunner()


def invoke(*args: str, env: dict[str, str] | None = None) -> Any:
    return runner.invoke(app, list(args), env=env)


def params_json(*args: str) -> dict[str, Any]:
    result = invoke("params", *args, "--json")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)  # the whole of stdout is one JSON document ...
    assert isinstance(data, dict)  # ... and it is one object
    return data


def assert_one_line_error(result: Any) -> str:
    """Exit code 2, nothing on stdout, one `swarmband: error:` line on stderr, no traceback."""
    assert result.exit_code == 2, (result.stdout, result.stderr)
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("swarmband: error: ")
    assert "Traceback" not in result.stderr
    return lines[0]


# --- JSON ------------------------------------------------------------------------------------


def test_json_paper_ellipse_values() -> None:
    d = params_json("paper-ellipse")
    assert d["R_in"] == pytest.approx(22.0)
    assert d["R_out"] == pytest.approx(26.0)
    assert d["alpha_in"] == pytest.approx(math.log(999.0) / 2.0, rel=1e-12)
    assert d["alpha_out"] == pytest.approx(math.log(999.0) / 2.0, rel=1e-12)
    assert d["alpha_perp"] == pytest.approx(-math.log(1e-3) / 4.0, rel=1e-12)  # (22)
    assert d["alpha_avoid"] == pytest.approx(math.log(0.999 / 0.001) / 4.4, rel=1e-12)  # (27)
    # (29)'s perimeter (corrected, E9) of the ellipse that runs, and the bound (29) for 10
    # robots: gamma = 0.5 read as printed in (4), B = R* / gamma: 24 m x 48 m.
    a, b = 24.0, 48.0
    perimeter = math.pi * math.sqrt(2 * (a * a + b * b) - (a - b) ** 2 / 2)
    assert d["perimeter"] == pytest.approx(perimeter, rel=1e-12)
    assert d["dR_avoid_max"] == pytest.approx(23.24, abs=0.005)
    assert d["dR_avoid_max"] == pytest.approx(perimeter / 10, rel=1e-12)
    assert d["n_robots"] == 10
    assert d["dispersion_ok"] is True
    assert "after" not in d


def test_json_input_parameters_under_schema_names() -> None:
    d = params_json("paper-ellipse")
    f = PRESETS["paper-ellipse"].formation
    for key in INPUT_KEYS:
        assert key in d
    assert d["shape"] == "ellipse"
    assert d["R_star"] == f.R_star == 24.0
    assert d["gamma"] == 2.0 and f.gamma == 0.5  # Table II's 0.5, read as printed in (4)
    assert (d["dR_in"], d["dR_out"], d["dR_avoid"]) == (2.0, 2.0, 4.4)
    assert (d["kappa"], d["epsilon"]) == (1.0, 0.001)
    assert d["center"] == [0.0, 0.0]
    assert d["heading"] == 0.0
    # The inputs in the JSON rebuild the formation that runs.
    ran = Formation.model_validate({**{k: d[k] for k in INPUT_KEYS}, "avoid": d["avoid"]})
    assert ran == f.replace(gamma=2.0, avoid="sqrt")


@pytest.mark.parametrize("name", list(PRESETS))
def test_json_every_preset_has_the_contract_keys(name: str) -> None:
    d = params_json(name)
    for key in (*DERIVED_KEYS, *INPUT_KEYS, "n_robots"):
        assert key in d, key
    assert d["n_robots"] == PRESETS[name].n_robots
    assert d["R_in"] < d["R_star"] < d["R_out"]
    assert all(math.isfinite(d[k]) for k in DERIVED_KEYS)


def test_n_robots_changes_the_bound() -> None:
    d10 = params_json("paper-ellipse")
    d20 = params_json("paper-ellipse", "--n-robots", "20")
    d1 = params_json("paper-ellipse", "-n", "1")
    assert d20["n_robots"] == 20
    assert d20["dR_avoid_max"] == pytest.approx(d10["dR_avoid_max"] / 2, rel=1e-12)
    assert d1["dR_avoid_max"] == pytest.approx(d10["perimeter"], rel=1e-12)
    # Nothing else depends on N.
    assert d20["alpha_in"] == d10["alpha_in"] and d20["perimeter"] == d10["perimeter"]


def test_influx_has_an_after_stage() -> None:
    d = params_json("paper-influx")
    assert d["R_star"] == 12.0 and d["n_robots"] == 5
    after = d["after"]
    assert after["R_star"] == 24.0 and after["n_robots"] == 10
    assert after["R_in"] == pytest.approx(22.0) and after["R_out"] == pytest.approx(26.0)
    assert after["dR_avoid_max"] == pytest.approx(23.24, abs=0.005)  # 24 m x 48 m (gamma printed)
    for key in (*DERIVED_KEYS, *INPUT_KEYS, "n_robots"):
        assert key in after, key
    # --n-robots sets the first stage's count only.
    d8 = params_json("paper-influx", "--n-robots", "8")
    assert d8["n_robots"] == 8 and d8["after"]["n_robots"] == 10


def test_above_the_bound_warns_on_stderr_and_flags_it() -> None:
    result = invoke("params", "paper-ellipse", "--n-robots", "60", "--json")
    assert result.exit_code == 0
    d = json.loads(result.stdout)
    assert d["dispersion_ok"] is False
    assert d["dR_avoid"] > d["dR_avoid_max"]
    assert "swarmband: warning:" in result.stderr and "(29)" in result.stderr


# --- reading and departures -----------------------------------------------------------------


def test_every_scenario_states_its_reading_and_departures() -> None:
    """The reading of (25) and gamma, and one line per term the scenario adds to the paper's
    equations, each naming the key that sets it."""
    from swarmband.scenarios import builtin_names

    # The readings the paper's printed numbers reproduce (docs/reproduction.md's matrix):
    # Table II's with the printed square root and gamma as in (4), Table III's by distance.
    table2 = {"avoid": "sqrt", "gamma": "printed"}
    decided = {"paper-ellipse": table2, "paper-circle": table2, "paper-arc": table2,
               "paper-influx": {"avoid": "distance", "gamma": "printed"}}  # fmt: skip
    for name in builtin_names():
        d = params_json(name)
        assert d["reading"] == decided.get(name, {"avoid": "distance", "gamma": "ratio"}), name
        if name.startswith(("paper-", "field-")):  # (28) as printed: no centre-velocity term
            assert not any(x.startswith("center.feedforward") for x in d["departures"]), name
        assert isinstance(d["departures"], list) and all(
            isinstance(x, str) and x.split(":")[0] for x in d["departures"]
        ), name
    assert params_json("paper-arc")["departures"] == []  # the paper's equations alone
    keys = {x.split(":")[0].split(" =")[0] for x in params_json("paper-convoy")["departures"]}
    assert keys == {"formation.perp_until", "formation.dR_avoid_fill", "convoy"}
    assert any(x.startswith("center.feedforward") for x in params_json("even-convoy")["departures"])
    assert any(x.startswith('formation.spacing = "even"')
               for x in params_json("even-circle")["departures"])  # fmt: skip
    assert any(x.startswith("surfaces: 2 surfaces") and "(5)" in x
               for x in params_json("surfaces-rings")["departures"])  # fmt: skip


def test_departures_follow_the_scenario_file(tmp_path: Any) -> None:
    """A fixed centre adds no centre-velocity term; a moving one with feedforward on does, and
    a reading set in the file is the one reported."""
    base = (
        '[swarm]\nn_robots = 4\n[formation]\nR_star = 10.0\ndR_avoid = 3.0\n'
        '[formation.reading]\navoid = "uncentred"\ngamma = "printed"\n'
    )
    still = tmp_path / "still.toml"
    still.write_text(base, encoding="utf-8")
    d = params_json(str(still))
    assert d["reading"] == {"avoid": "uncentred", "gamma": "printed"}
    assert d["departures"] == []
    moving = tmp_path / "moving.toml"
    moving.write_text(
        base + '[center]\npath = "waypoints"\nwaypoints = [[0.0, 0.0], [50.0, 0.0]]\n'
        "speed = 0.5\n", encoding="utf-8",
    )  # fmt: skip
    assert [x.split(":")[0] for x in params_json(str(moving))["departures"]] == [
        "center.feedforward"
    ]
    off = tmp_path / "off.toml"
    off.write_text(moving.read_text(encoding="utf-8").replace(
        "speed = 0.5", "speed = 0.5\nfeedforward = false"), encoding="utf-8")  # fmt: skip
    assert params_json(str(off))["departures"] == []


def test_table_states_the_reading_and_departures() -> None:
    result = invoke("params", "paper-circle")
    assert result.exit_code == 0, result.stderr
    assert "reading: avoid = sqrt, gamma = printed (docs/errata.md)" in result.stdout
    assert "formation.perp_until = 20 s" in result.stdout
    assert "nothing" in invoke("params", "paper-arc").stdout


# --- table -----------------------------------------------------------------------------------


def test_table_lists_the_parameters() -> None:
    result = invoke("params", "paper-ellipse")
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    for key in (*DERIVED_KEYS, *INPUT_KEYS, "n_robots"):
        assert key in out, key
    # dR_avoid_max for 10 robots on the ellipse that runs: gamma as printed in (4), 24 m x 48 m
    assert "23.2393" in out and "the printed gamma 0.5 is B / A = 2" in out
    assert "(18)" in out and "(29)" in out  # equation numbers
    assert result.stderr == ""  # 4.4 m is within the bound: no warning


def test_table_warns_above_the_bound() -> None:
    result = invoke("params", "paper-ellipse", "--n-robots", "60")
    assert result.exit_code == 0
    assert "dR_avoid_max" in result.stdout
    warnings = [ln for ln in result.stderr.splitlines() if ln.startswith("swarmband: warning:")]
    assert len(warnings) == 1 and "dR_avoid" in warnings[0]


def test_table_of_influx_shows_both_stages() -> None:
    result = invoke("params", "paper-influx")
    assert result.exit_code == 0
    assert result.stdout.count("dR_avoid_max") == 2
    assert "after" in result.stdout


# --- errors ----------------------------------------------------------------------------------


def test_unknown_name_is_one_line_listing_the_known_names() -> None:
    line = assert_one_line_error(invoke("params", "paper-elipse"))
    assert "paper-elipse" in line
    for name in PRESETS:
        assert name in line
    assert "did you mean 'paper-ellipse'" in line


@pytest.mark.parametrize("value", ["0", "-3", "abc", "2.5"])
def test_bad_n_robots_is_exit_2(value: str) -> None:
    line = assert_one_line_error(invoke("params", "paper-ellipse", "--n-robots", value))
    assert "--n-robots" in line


def test_missing_scenario_file_is_exit_2(tmp_path: Any) -> None:
    missing = str(tmp_path / "nope.toml")
    line = assert_one_line_error(invoke("params", missing))
    assert missing in line


@pytest.mark.parametrize(
    "args", [["params"], ["params", "paper-ellipse", "--bogus"], ["no-such-command"]]
)
def test_usage_errors_are_one_line(args: list[str]) -> None:
    assert_one_line_error(invoke(*args))


def test_internal_error_is_exit_1_without_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(name: str) -> Any:
        raise RuntimeError("boom")

    monkeypatch.setattr(params_module, "resolve_formation", broken)
    result = invoke("params", "paper-ellipse", env={"SWARMBAND_DEBUG": ""})
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "internal error" in lines[0] and "boom" in lines[0]
    assert "Traceback" not in result.stderr
    debug = invoke("params", "paper-ellipse", env={"SWARMBAND_DEBUG": "1"})
    assert debug.exit_code == 1 and "Traceback" in debug.stderr


def test_validation_errors_name_the_key_path() -> None:
    with pytest.raises(ValidationError) as info:
        Formation.model_validate(dict(R_star=-1.0, dR_in=1.0, dR_out=1.0, dR_avoid=1.0))
    err = to_input_error(info.value, "my.toml")
    assert isinstance(err, InputError)
    line = err.line()
    assert line.startswith("swarmband: error: my.toml: R_star: ")
    assert "must be > 0" in line and "\n" not in line
    assert to_input_error(RuntimeError("x")) is None


# --- the app ---------------------------------------------------------------------------------


def test_version_and_help() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"swarmband {swarmband.__version__}"
    help_result = invoke("--help")
    assert help_result.exit_code == 0 and "params" in help_result.stdout


def test_commands_register_themselves() -> None:
    assert params_module.register in COMMANDS
    fresh = create_app()
    names = [c.name or c.callback.__name__ for c in fresh.registered_commands if c.callback]
    assert "params" in names


def test_console_script_module_runs(tmp_path: Any) -> None:
    ok = subprocess.run(
        [sys.executable, "-m", "swarmband", "params", "paper-ellipse", "--json"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120, check=False,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["dR_avoid_max"] == pytest.approx(23.24, abs=0.005)
    bad = subprocess.run(
        [sys.executable, "-m", "swarmband", "params", "no-such-formation"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120, check=False,
    )
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
