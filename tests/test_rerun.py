"""A run folder's scenario.toml is self-contained and repeats the run bit for bit
(the README's run folder).

For every built-in scenario and the GPX examples: load, write the resolved scenario to another
folder, load that, and compare the scenarios, the RunSpecs (starting positions, headings, the
centre's path) and a short simulation of each, bit for bit. The GPX examples read the tracks
shipped in examples/gpx.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.scenarios.registry import FILE_KEYS, resolved_toml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
GPX_EXAMPLES = ("gpx-walk.toml", "gpx-convoy.toml")
SHORT = ["sim.duration=3"]
# Other examples, made small enough to run here (the million-robot ring with 200 robots).
SMALL_EXAMPLES = {"million.toml": ["swarm.n_robots=200", "sim.duration=2"]}


def example(name: str) -> str:
    """The example file; its GPS track, if it names one, ships beside it."""
    p = EXAMPLES / name
    assert p.is_file(), f"no example {p}"
    for section, key in FILE_KEYS:
        gpx = tomllib.loads(p.read_text(encoding="utf-8")).get(section, {}).get(key)
        if gpx is not None:
            assert (p.parent / gpx).is_file(), f"the GPS track {p.parent / gpx} is missing"
    return str(p)


def absolute_files(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """A scenario dump with its file names made absolute against ``base``."""
    for section, key in FILE_KEYS:
        if data.get(section) and data[section].get(key) is not None:
            data[section][key] = str((base / data[section][key]).resolve())
    return data


def rerun(name: str, overrides: list[str], tmp_path: Path) -> None:
    loaded = S.load(name, overrides)
    sc = loaded.scenario
    seed = sc.sim.seed + 3
    text = resolved_toml(sc, seed=seed, base_dir=loaded.base_dir)
    elsewhere = tmp_path / "run" / "folder"
    elsewhere.mkdir(parents=True)
    path = elsewhere / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    again = S.load(str(path))
    sc2 = again.scenario
    assert again.base_dir != loaded.base_dir

    # the same scenario, every default filled in; only the files are absolute now
    expected = absolute_files(sc.model_dump(), loaded.base_dir)
    expected["sim"]["seed"] = seed
    assert sc2.model_dump() == expected
    assert sc2 == S.Scenario.model_validate(S.Scenario(**expected).model_dump())
    assert resolved_toml(sc2, base_dir=again.base_dir) == text  # a fixed point

    # the same run: start, centre path, then every recorded step
    a = S.build(sc, loaded.source, loaded.base_dir, seed=seed)
    b = S.build(sc2, again.source, again.base_dir)
    assert b.seed == a.seed == seed
    for x, y in ((a.swarm.init_pos, b.swarm.init_pos),
                 (a.swarm.init_heading, b.swarm.init_heading),
                 (a.swarm.membership.join_time, b.swarm.membership.join_time),
                 (a.swarm.membership.fail_time, b.swarm.membership.fail_time),
                 (a.center.t, b.center.t), (a.center.xy, b.center.xy)):  # fmt: skip
        assert np.array_equal(x, y)
    assert a.center.fixed_heading == b.center.fixed_heading
    assert {**a.meta, "source": ""} == {**b.meta, "source": ""}  # the UTM frame, say
    assert (a.convoy is None) == (b.convoy is None)
    if a.convoy is not None and b.convoy is not None:
        assert np.array_equal(a.convoy.road, b.convoy.road)
    ta, tb = sim.simulate(a), sim.simulate(b)
    assert ta.pos.shape[0] >= 1 and np.isfinite(ta.pos).all()
    for k in ("t", "pos", "heading", "speed", "active", "obstacles"):
        assert np.array_equal(getattr(ta, k), getattr(tb, k)), k
    for k in sim.FORMATION_COLUMNS:
        assert np.array_equal(ta.formation[k], tb.formation[k]), k


@pytest.mark.parametrize("name", S.builtin_names())
def test_a_builtin_scenario_reruns_bit_for_bit(name: str, tmp_path: Path) -> None:
    rerun(name, SHORT, tmp_path)


@pytest.mark.parametrize("name", GPX_EXAMPLES)
def test_a_gpx_example_reruns_from_another_folder(name: str, tmp_path: Path) -> None:
    """The GPX file is named relative to the example; the run folder's copy names it in full."""
    rerun(example(name), SHORT, tmp_path)


@pytest.mark.parametrize("name", list(SMALL_EXAMPLES))
def test_the_other_examples_rerun_bit_for_bit(name: str, tmp_path: Path) -> None:
    rerun(example(name), SMALL_EXAMPLES[name], tmp_path)


def test_file_names_become_absolute_only_with_a_base_dir(tmp_path: Path) -> None:
    """resolved_toml(sc, seed) as before writes the names as written."""
    sc = S.load("paper-circle", ['center.path="gpx"', "center.file=tracks/walk.gpx"]).scenario
    plain = tomllib.loads(resolved_toml(sc, seed=4))
    assert plain["center"]["file"] == "tracks/walk.gpx" and plain["sim"]["seed"] == 4
    full = tomllib.loads(resolved_toml(sc, base_dir=tmp_path))
    assert full["center"]["file"] == str((tmp_path / "tracks" / "walk.gpx").resolve())
    assert Path(full["center"]["file"]).is_absolute()
    absolute = str(tmp_path / "abs.gpx")
    sc_abs = S.load("paper-circle", ['center.path="gpx"', f'center.file="{absolute}"']).scenario
    assert tomllib.loads(resolved_toml(sc_abs, base_dir=Path("/elsewhere")))["center"]["file"] \
        == absolute  # fmt: skip


def test_convoy_gpx_becomes_absolute(tmp_path: Path) -> None:
    text = S.builtin_text("paper-convoy")
    start, end = text.index("road = "), text.index("\n", text.index("road = "))
    p = tmp_path / "scn" / "convoy.toml"
    p.parent.mkdir()
    p.write_text(text[:start] + 'gpx = "../data/drive.gpx"' + text[end:], encoding="utf-8")
    loaded = S.load(str(p))
    data = tomllib.loads(resolved_toml(loaded.scenario, base_dir=loaded.base_dir))
    assert data["convoy"]["gpx"] == str((tmp_path / "data" / "drive.gpx").resolve())
    assert "road" not in data["convoy"]  # None: left out, read back as None


@settings(max_examples=60, deadline=None)
@given(
    R_star=st.floats(30.0, 1e9),
    spread=st.floats(0.0, 1e9),
    dt=st.floats(1e-3, 10.0),
    x=st.floats(-1e9, 1e9),
    sensing=st.one_of(st.just(math.inf), st.floats(1e-300, 1e9)),
)
def test_floats_read_back_exactly(
    R_star: float, spread: float, dt: float, x: float, sensing: float
) -> None:
    """Every float the file holds (inf for sensing_radius included) reads back bit for bit."""
    overrides = [f"formation.R_star={R_star!r}", f"init.spread={spread!r}", f"sim.dt={dt!r}",
                 f"sim.duration={max(dt, 1.0)!r}", f"center.position=[{x!r}, {-x!r}]",
                 f"swarm.sensing_radius={sensing!r}"]  # fmt: skip
    sc = S.load("paper-ellipse", overrides).scenario
    back = S.Scenario.model_validate(tomllib.loads(resolved_toml(sc)))
    assert back == sc
    assert (back.formation.R_star, back.init.spread, back.sim.dt) == (R_star, spread, dt)
    assert back.center.position == (x, -x) and back.swarm.sensing_radius == sensing
