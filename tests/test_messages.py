"""The messages of bad input: each names the argument, key or file, and says what is allowed
in the words of the front end the user called (``overrides=`` in the library, ``--set`` on
the command line)."""

from __future__ import annotations

import numpy as np
import pytest

import swarmband as sb
import swarmband.scenarios as S
from swarmband.errors import InvalidInput, UnknownName
from swarmband.formations import Formation, check_dispersion, propose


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
