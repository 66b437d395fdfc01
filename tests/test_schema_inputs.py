"""Scenario input checks: strict types, ranges a run can handle, and
``--set`` named as the source of the values it brought.

Every bad value is one line naming the source, the key path, the value and what is allowed.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import swarmband.scenarios as S
from swarmband.formations import Formation


def load_error(name: str, overrides: list[str] | None = None) -> S.ScenarioError:
    with pytest.raises(S.ScenarioError) as info:
        S.load(name, overrides or [])
    err = info.value
    assert "\n" not in str(err), str(err)
    return err


def scenario_file(tmp_path: Path, name: str, old: str, new: str) -> str:
    """A built-in scenario's text with one line changed."""
    text = S.builtin_text(name)
    assert old in text, old
    p = tmp_path / "edited.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    return str(p)


# --- strict scalar types ------------------------------------------------------------------------

# (override, key path, the allowed type as the message says it, the value as shown)
WRONG_TYPES = [
    ("swarm.max_speed=true", "swarm.max_speed", "must be a number", "got true"),
    ('swarm.max_speed="2.0"', "swarm.max_speed", "must be a number", "got '2.0'"),
    ("swarm.max_speed=fast", "swarm.max_speed", "must be a number", "got 'fast'"),
    ("swarm.n_robots=10.0", "swarm.n_robots", "must be an integer", "got 10.0"),
    ("swarm.n_robots=true", "swarm.n_robots", "must be an integer", "got true"),
    ('swarm.n_robots="10"', "swarm.n_robots", "must be an integer", "got '10'"),
    ("formation.perp=1", "formation.perp", "must be true or false", "got 1"),
    ('formation.perp="yes"', "formation.perp", "must be true or false", "got 'yes'"),
    ("formation.shape=1", "formation.shape", "must be 'ellipse'", "got 1"),
    ("formation.R_star=false", "formation.R_star", "must be a number", "got false"),
    ("sim.seed=1.5", "sim.seed", "must be an integer", "got 1.5"),
    ("sim.record_every=true", "sim.record_every", "must be an integer", "got true"),
    ("sim.kernel=true", "sim.kernel", "must be 'auto'", "got true"),
    ("center.feedforward=0", "center.feedforward", "must be true or false", "got 0"),
    ("center.position=[0, true]", "center.position.1", "must be a number", "got true"),
    ('center.position=["0", 1]', "center.position.0", "must be a number", "got '0'"),
    ("center.position=5", "center.position", "must be a list", "got 5"),
    ("center.heading=true", "center.heading", "must be a number", "got true"),
    ('swarm.params={L = "2"}', "swarm.params.L", "must be a number", "got '2'"),
    ("swarm.params={L = true}", "swarm.params.L", "must be a number", "got true"),
    ("init.positions=[[0, 0], [1, false]]", "init.positions.1.1", "must be a number", "got false"),
    ("comms.loss=true", "comms.loss", "must be a number", "got true"),
    ('center.file=3', "center.file", "must be a string", "got 3"),
]


@pytest.mark.parametrize(("item", "key", "allowed", "got"), WRONG_TYPES,
                         ids=[w[0] for w in WRONG_TYPES])  # fmt: skip
def test_a_value_of_the_wrong_type_is_refused_naming_the_type(
    item: str, key: str, allowed: str, got: str
) -> None:
    """Nothing is converted: true is not 1.0, "2.0" is not 2.0, 10.0 is not 10, 1 is not true."""
    err = load_error("paper-ellipse", [item])
    assert err.key == key, str(err)
    assert allowed in err.message and got in err.message, str(err)


@pytest.mark.parametrize(
    ("old", "new", "key", "allowed"),
    [
        ("max_speed = 2.0", "max_speed = true", "swarm.max_speed", "must be a number, got true"),
        ("n_robots = 10", "n_robots = 10.0", "swarm.n_robots", "must be an integer, got 10.0"),
        ("perp = true", "perp = 1", "formation.perp", "must be true or false, got 1"),
        ("position = [0.0, 0.0]", "position = [0, true]", "center.position.1", "got true"),
        ('name = "paper-ellipse"', "name = 1", "name", "must be a string, got 1"),
    ],
)
def test_a_scenario_file_with_the_wrong_type_names_the_file(
    tmp_path: Path, old: str, new: str, key: str, allowed: str
) -> None:
    path = scenario_file(tmp_path, "paper-ellipse", old, new)
    err = load_error(path)
    assert err.source == path and err.key == key, str(err)
    assert allowed in err.message, str(err)
    assert str(err).startswith(f"{path}: {key}: ")


def test_integers_are_numbers_and_keep_their_value() -> None:
    """An integer where a number is wanted is that number (TOML 2 for 2.0), in lists too."""
    sc = S.load("paper-ellipse", ["swarm.max_speed=2", "center.position=[1, -2]",
                                  "formation.R_star=30", "swarm.params={k_heading = 3}",
                                  "swarm.vehicle=unicycle"]).scenario  # fmt: skip
    assert sc.swarm.max_speed == 2.0 and isinstance(sc.swarm.max_speed, float)
    assert sc.center.position == (1.0, -2.0)
    assert all(isinstance(c, float) for c in sc.center.position)
    assert sc.formation.R_star == 30.0 and isinstance(sc.formation.R_star, float)
    assert sc.swarm.params == {"k_heading": 3.0}


def test_a_bare_word_is_a_string() -> None:
    assert S.load("paper-circle", ["formation.shape=circle"]).scenario.formation.shape == "circle"
    sc = S.load("paper-ellipse", ["swarm.vehicle=unicycle"]).scenario
    assert sc.swarm.vehicle == "unicycle"


SET_EVENT = '[[events]]\ntime = 5.0\nkind = "set"\nvalues = {{ {} }}\n'


@pytest.mark.parametrize(
    ("values", "key", "allowed"),
    [
        ("R_star = true", "events.0.values.R_star", "must be a number, got true"),
        ('R_star = "20"', "events.0.values.R_star", "must be a number, got '20'"),
        ("shape = 1.0", "events.0.values.shape", "must be a string, got 1.0"),
    ],
)
def test_set_event_values_are_strict(tmp_path: Path, values: str, key: str, allowed: str) -> None:
    path = tmp_path / "events.toml"
    path.write_text(S.builtin_text("paper-circle") + "\n" + SET_EVENT.format(values))
    err = load_error(str(path))
    assert err.key == key and allowed in err.message, str(err)


def test_set_event_values_take_a_shape_string_and_numbers(tmp_path: Path) -> None:
    path = tmp_path / "events.toml"
    path.write_text(S.builtin_text("paper-ellipse") + "\n"
                    + SET_EVENT.format('shape = "circle", gamma = 1, R_star = 20'))  # fmt: skip
    (event,) = S.load(str(path)).scenario.events
    assert event.values == {"shape": "circle", "gamma": 1.0, "R_star": 20.0}
    assert isinstance(event.values["gamma"], float)


def test_the_formation_refuses_booleans_and_strings() -> None:
    base = dict(R_star=24.0, dR_in=2.0, dR_out=2.0, dR_avoid=4.4)
    for change in (dict(R_star=True), dict(kappa="1"), dict(heading=False),
                   dict(center=(True, 0.0)), dict(center="0, 0")):  # fmt: skip
        with pytest.raises(ValueError, match=r"must be .*number"):
            Formation(**{**base, **change})
    assert Formation(**{**base, "R_star": 24}).R_star == 24.0  # an integer is a number


# --- ranges: what a run can do ------------------------------------------------------------------

TOO_LARGE = [
    # (scenario, override, key path, text of the limit)
    ("paper-ellipse", "formation.R_star=1e300", "formation.R_star", "<= 1e9"),
    ("paper-ellipse", "formation.R_star=2e9", "formation.R_star", "<= 1e9"),
    ("paper-ellipse", "formation.dR_out=1e10", "formation.dR_out", "<= 1e9"),
    ("paper-ellipse", "formation.dR_avoid=1e200", "formation.dR_avoid", "<= 1e9"),
    ("paper-ellipse", "formation.kappa=1e300", "formation.kappa", "<= 1e6"),
    ("paper-ellipse", "formation.gamma=1e300", "formation.gamma", "1e6"),
    ("paper-ellipse", "center.position=[1e300, 0]", "center.position.0", "1e9"),
    ("paper-ellipse", "center.position=[0, -2e9]", "center.position.1", "1e9"),
    ("paper-ellipse", "center.heading=inf", "center.heading", "finite"),
    ("paper-influx", "center.waypoints=[[0, 0], [1e300, 0]]", "center.waypoints.1.0", "1e9"),
    ("paper-influx", "center.speed=1e300", "center.speed", "1e6"),
    ("paper-ellipse", "init.spread=1e300", "init.spread", "1e9"),
    ("paper-ellipse", "init.positions=" + str([[0.0, 0.0]] * 9 + [[0.0, 1e10]]),
     "init.positions.9.1", "1e9"),
    ("paper-ellipse", "swarm.sensing_radius=1e300", "swarm.sensing_radius", "1e9"),
    ("paper-ellipse", "swarm.vehicle_radius=1e300", "swarm.vehicle_radius", "1e9"),
    ("paper-ellipse", "swarm.max_speed=1e300", "swarm.max_speed", "1e6"),
    ("paper-ellipse", "swarm.gain=1e300", "swarm.gain", "1e6"),
    ("paper-ellipse", "swarm.n_robots=10000000", "swarm.n_robots", "1,000,000"),
    ("paper-ellipse", "swarm.n_robots=1000001", "swarm.n_robots", "largest swarm"),
    ("paper-ellipse", "sim.duration=1e300", "sim.duration", "1e10"),
    ("paper-ellipse", "sim.duration=1e9", "sim.duration", "at most 1e9"),  # 2e10 steps
    ("paper-ellipse", "comms.gps_sigma=1e300", "comms.gps_sigma", "1e9"),
    ("paper-ellipse", "comms.latency=1e300", "comms.latency", "1e10"),
    ("paper-convoy", "convoy.margin=1e300", "convoy.margin", "1e9"),
    ("paper-convoy", "convoy.vehicle_radius=1e300", "convoy.vehicle_radius", "1e9"),
    ("paper-convoy", "convoy.turn_zone=1e300", "convoy.turn_zone", "1e9"),
    ("paper-convoy", "convoy.speed=1e300", "convoy.speed", "1e6"),
    ("paper-convoy", "convoy.turn_speed=1e300", "convoy.turn_speed", "1e6"),
    ("paper-convoy", "convoy.time_gap=1e300", "convoy.time_gap", "1e10"),
    ("paper-convoy", "convoy.n_vehicles=100000", "convoy.n_vehicles", "1000"),
    ("paper-convoy", "convoy.road=[[0, 0], [1e300, 0]]", "convoy.road.1.0", "1e9"),
    ("paper-convoy", "convoy.road=[[-1e9, -1e9], [1e9, 1e9]]", "convoy.road", "1e9"),
    ("paper-convoy", "convoy.margin=1", "convoy.margin", "dR_in"),
    ("paper-convoy", "formation.dR_avoid_fill=1.5", None, None),  # fine: within range
    ("field-line", "leader_follower.spacing=1e300", "leader_follower.spacing", "1e9"),
]


@pytest.mark.parametrize(("name", "item", "key", "limit"), TOO_LARGE,
                         ids=[f"{n}:{i[:40]}" for n, i, *_ in TOO_LARGE])  # fmt: skip
def test_values_beyond_what_a_run_can_do_are_range_errors(
    name: str, item: str, key: str | None, limit: str | None
) -> None:
    """1e300 m once passed validation and then overflowed (an internal error): every length,
    speed, time and count has an upper bound, said in the message."""
    if key is None:
        S.load(name, [item])
        return
    err = load_error(name, [item])
    assert err.key == key, str(err)
    assert limit in err.message, str(err)
    assert err.source.startswith("--set"), str(err)


def test_sensing_radius_may_be_infinite() -> None:
    assert math.isinf(S.load("paper-ellipse", ["swarm.sensing_radius=inf"])
                      .scenario.swarm.sensing_radius)  # fmt: skip


def test_the_largest_values_are_accepted_and_build() -> None:
    """The upper bounds themselves are valid, and build a run."""
    items = ["formation.R_star=1e9", "formation.dR_in=5e8", "formation.dR_out=1e9",
             "formation.dR_avoid=1e9", "formation.gamma=1e6", "formation.kappa=1e6",
             "center.position=[1e9, -1e9]", "init.spread=1e9", "swarm.sensing_radius=1e9",
             "swarm.max_speed=1e6", "swarm.gain=1e6", "swarm.n_robots=10",
             "comms.gps_sigma=1e9", "sim.duration=10", "sim.dt=10"]  # fmt: skip
    loaded = S.load("paper-ellipse", items)
    f = loaded.scenario.formation.formation()
    derived = f.derived(1_000_000)
    assert all(math.isfinite(v) for v in derived.values()), derived
    S.build(loaded.scenario, loaded.source, loaded.base_dir)
    # 1e9 steps exactly is allowed; one more step is not
    S.load("paper-ellipse", ["sim.duration=5e7"])
    load_error("paper-ellipse", ["sim.duration=5.0000001e7"])


def test_a_million_robots_is_the_largest_swarm() -> None:
    assert S.load("paper-ellipse", ["swarm.n_robots=1000000", "init.spread=3000"]) \
        .scenario.swarm.n_robots == 1_000_000  # fmt: skip
    err = load_error("paper-ellipse", ["swarm.n_robots=1000001"])
    assert "1,000,000" in err.message and "largest swarm" in err.message


def test_dR_avoid_fill_must_keep_dR_avoid_in_range_at_run_time() -> None:
    """dR_avoid_fill re-chooses dR_avoid = fill * perimeter / n during the run: a perimeter
    that makes it leave its range is refused at load, not half-way through the run."""
    err = load_error("paper-ellipse", ["formation.dR_avoid_fill=1.5", "formation.R_star=1e9",
                                       "formation.gamma=1e6", "formation.dR_in=2"])  # fmt: skip
    assert err.key == "formation.dR_avoid_fill" and "dR_avoid" in err.message, str(err)
    assert "<= 1e9" in err.message
    assert "formation.R_star=1e9" in err.source and "formation.dR_in=2" not in err.source


# --- --set is named when its value is at fault -------------------------------------------------


def test_a_bad_set_value_names_set_not_the_scenario() -> None:
    err = load_error("paper-ellipse", ["sim.duration=3", "formation.R_star=-1"])
    assert err.source == "--set formation.R_star=-1 (on builtin:paper-ellipse)", str(err)
    assert err.key == "formation.R_star"
    assert "R_star = -1" in err.message and "> 0" in err.message
    assert str(err).startswith(
        "--set formation.R_star=-1 (on builtin:paper-ellipse): formation.R_star: R_star = -1"
    )
    # the override in force is the last one of its key
    err = load_error("paper-ellipse", ["formation.R_star=-1", "formation.R_star=-2"])
    assert err.source == "--set formation.R_star=-2 (on builtin:paper-ellipse)", str(err)
    # inside a list
    err = load_error("paper-ellipse", ["center.position=[0, true]"])
    assert err.source.startswith("--set center.position=[0, true] (on ") and err.key.endswith(".1")


def test_a_cross_field_error_from_set_names_set_and_the_scenario() -> None:
    err = load_error("paper-ellipse", ["sim.duration=3", "formation.dR_in=30"])
    assert err.source == "--set formation.dR_in=30 (on builtin:paper-ellipse)", str(err)
    assert err.key == "formation.dR_in" and "must be < R_star" in err.message
    # R_star brings the error about dR_in
    err = load_error("paper-ellipse", ["formation.R_star=1.5"])
    assert err.source == "--set formation.R_star=1.5 (on builtin:paper-ellipse)", str(err)
    assert err.key == "formation.dR_in"


def test_an_error_of_the_file_still_names_the_file(tmp_path: Path) -> None:
    """A --set elsewhere does not take the blame for the file's own mistake, not even for a
    check of the whole scenario."""
    path = scenario_file(tmp_path, "paper-ellipse", "dR_in = 2.0", "dR_in = 30.0")
    err = load_error(path, ["sim.duration=3"])
    assert err.source == path and err.key == "formation.dR_in", str(err)
    extra = '[[events]]\ntime = 1.0\nkind = "fail"\nrobots = [12]\n'
    p = tmp_path / "events.toml"
    p.write_text(S.builtin_text("paper-ellipse") + "\n" + extra, encoding="utf-8")
    err = load_error(str(p), ["sim.duration=3", "formation.R_star=30"])
    assert err.source == str(p) and err.key == "events", str(err)
    # ... but an override that makes the robot index wrong is blamed
    path2 = tmp_path / "events2.toml"
    path2.write_text(S.builtin_text("paper-ellipse") + "\n" + extra.replace("12", "9"))
    err = load_error(str(path2), ["sim.duration=3", "swarm.n_robots=5"])
    assert err.source == f"--set swarm.n_robots=5 (on {path2})", str(err)


def test_build_errors_on_overridden_keys_can_blame_set(tmp_path: Path) -> None:
    """Loaded.blame: the run's own checks (a missing GPX file) name --set too."""
    loaded = S.load("paper-circle", ['center.path="gpx"', "center.file=missing.gpx"])
    assert loaded.overrides == ('center.path="gpx"', "center.file=missing.gpx")
    with pytest.raises(S.ScenarioError) as info:
        S.build(loaded.scenario, loaded.source, tmp_path)
    assert info.value.key == "center.file"
    err = loaded.blame(info.value)
    assert err.source == "--set center.file=missing.gpx (on builtin:paper-circle)", str(err)
    assert err.key == "center.file"
    assert S.load("paper-circle").blame(info.value) is info.value  # no overrides: unchanged


def test_a_bad_stage_value_names_its_stage(tmp_path: Path) -> None:
    path = scenario_file(tmp_path, "paper-influx", "R_star = 24.0", "R_star = 1e300")
    err = load_error(path)
    assert err.source == path and err.key == "formation.stages.0", str(err)
    assert "R_star = 1e+300 is not allowed" in err.message and "<= 1e9" in err.message


# --- --set on an entry of an array of tables ------------------------------------------------


def test_set_reaches_an_entry_of_an_array_of_tables() -> None:
    """``surfaces.1.R_star=30``: the second [[surfaces]] entry, counted from 0 as the errors
    count it; the other entry and the file's own keys of that entry stay."""
    loaded = S.load("surfaces-rings", ["surfaces.1.R_star=30", "surfaces.0.offset=[1.0, 2.0]"])
    inner, outer = loaded.scenario.surfaces
    plain = S.load("surfaces-rings").scenario.surfaces
    assert outer.R_star == 30.0 and inner.R_star == plain[0].R_star
    assert inner.offset == (1.0, 2.0) and outer.offset == plain[1].offset
    assert outer.robots == plain[1].robots


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("surfaces.2.R_star=30", "surfaces has 2 entries: name one by its index, 0-1"),
        ("surfaces.x.R_star=30", "surfaces is an array of tables: name an entry by its index, 0-1"),
        ("surfaces.1=3", "surfaces is an array of tables: set a key of one entry"),
        ("surfaces.1.bogus=3", "no such key; allowed: R_star"),
        ("obstacles.0.radius=2", "the scenario has no [[obstacles]] entries to set"),
    ],
)
def test_a_bad_index_into_an_array_of_tables_is_one_line(item: str, message: str) -> None:
    err = load_error("surfaces-rings", [item])
    assert message in str(err), str(err)
    assert str(err).startswith("--set: " + item.split("=")[0]), str(err)


def test_a_bad_value_in_an_entry_blames_its_set() -> None:
    err = load_error("surfaces-rings", ["sim.duration=3", "surfaces.1.dR_in=99"])
    assert err.source == "--set surfaces.1.dR_in=99 (on builtin:surfaces-rings)", str(err)
    assert err.key.startswith("surfaces.1") and "must be < R_star" in err.message
