"""The scenario builder, one builder per section (swarmband.scenarios.sections): each one's
piece of the RunSpec for a small section, and a bad value in each section reported as the
same one-line error as before the builder was split (the messages below are the split's
predecessor's, word for word)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import swarmband.sim.resources as R
from swarmband.dynamics.ackermann import AckermannParams
from swarmband.scenarios import ScenarioError, build, load
from swarmband.scenarios.schema import (
    CenterSection,
    CommsSection,
    ConvoySection,
    Event,
    FormationSection,
    LeaderFollowerSection,
    ObstacleSection,
    Scenario,
    SwarmSection,
)
from swarmband.scenarios.sections.center import center_path
from swarmband.scenarios.sections.comms import comms
from swarmband.scenarios.sections.convoy import convoy
from swarmband.scenarios.sections.events import timeline
from swarmband.scenarios.sections.formation import even_spacing, plan
from swarmband.scenarios.sections.leader_follower import leader_follower
from swarmband.scenarios.sections.obstacles import obstacles
from swarmband.scenarios.sections.surfaces import surfaces
from swarmband.scenarios.sections.swarm import EVEN_REVERSE, fleet, vehicles
from swarmband.sim import CommsModel, EvenSpacing, Membership, RunSpec

GPX = Path(__file__).resolve().parent.parent / "examples" / "gpx"
CIRCLE = {"shape": "circle", "R_star": 8.0, "dR_in": 1.0, "dR_out": 1.0, "dR_avoid": 2.0}


def formation(**more: Any) -> FormationSection:
    return FormationSection.model_validate({**CIRCLE, **more})


# -- each section's piece ----------------------------------------------------------------------


def test_a_fixed_centre_without_a_heading_faces_0_and_one_with_faces_it() -> None:
    path, meta = center_path(CenterSection(position=(3.0, 4.0)), base=Path(), source="s")
    assert meta == {}
    assert path.position(10.0).tolist() == [3.0, 4.0]
    assert path.heading(10.0) == 0.0
    turned, _ = center_path(CenterSection(heading=1.25), base=Path(), source="s")
    assert turned.heading(0.0) == 1.25


def test_waypoints_and_a_track_give_the_paths_they_name() -> None:
    wp = CenterSection(path="waypoints", waypoints=[(0.0, 0.0), (10.0, 0.0)], speed=2.0)
    path, _ = center_path(wp, base=Path(), source="s")
    assert path.position(2.5).tolist() == pytest.approx([5.0, 0.0])
    tr = CenterSection(path="track", track=[(5.0, 0.0, 0.0), (7.0, 0.0, 4.0)])
    path, _ = center_path(tr, base=Path(), source="s")
    assert path.t.tolist() == [0.0, 2.0]  # shifted to start at 0
    assert path.position(1.0).tolist() == pytest.approx([0.0, 2.0])


def test_a_gpx_centre_carries_its_local_frame_in_the_metadata() -> None:
    section = CenterSection(path="gpx", file="korita-zbevnica.gpx")
    path, meta = center_path(section, base=GPX, source="s")
    assert set(meta) == {"utm_epsg", "utm_zone", "origin_easting", "origin_northing"}
    assert path.xy.shape[0] > 2


def test_the_timeline_gives_join_and_fail_times_and_the_read_changes() -> None:
    events = [
        Event(time=5.0, kind="join", robots=[1, 2]),
        Event(time=9.0, kind="fail", robots=[0]),
        Event(time=7.0, kind="set", values={"gamma": 4.0}),
    ]
    read = formation(shape="ellipse", reading={"gamma": "printed"}).read
    t = timeline(events, n_robots=3, read=read, source="s")
    assert t.membership.join_time.tolist() == [0.0, 5.0, 5.0]
    assert t.membership.fail_time.tolist() == [9.0, math.inf, math.inf]
    assert [(c.time, c.changes) for c in t.changes] == [(7.0, {"gamma": 0.25})]


def test_the_plan_carries_the_sections_flow_stages_and_changes() -> None:
    f = formation(flow="back", perp_until=30.0, stages=[{"n_robots": 5, "R_star": 12.0}])
    p = plan(f, vehicles={"holonomic"}, changes=())
    assert (p.flow, p.perp_until, p.stages, p.even) == (-1.0, 30.0, {5: {"R_star": 12.0}}, None)
    assert p.base.R_star == 8.0


def test_the_even_mode_rides_the_ring_with_cars_not_with_holonomic_robots_or_on_an_arc() -> None:
    even = formation(spacing="even", spacing_neighbours=3)
    ride = even_spacing(even, vehicles={"holonomic", "ackermann"})
    assert ride is not None
    assert (ride.neighbours, ride.circulation, ride.reverse) == (3, 0.5, 0.4)
    still = even_spacing(even, vehicles={"holonomic"})
    assert still is not None and (still.circulation, still.reverse) == (0.0, EvenSpacing.reverse)
    arc = even_spacing(formation(shape="arc", spacing="even"), vehicles={"unicycle"})
    assert arc is not None and (arc.circulation, arc.arc_fraction) == (0.0, 0.5)
    assert even_spacing(formation(), vehicles={"unicycle"}) is None


def max_reverse(section: SwarmSection, i: int, *, even: bool) -> float:
    p = fleet(section, even=even, source="s").robot_params(i)
    assert isinstance(p, AckermannParams)
    return float(p.max_reverse)


def test_cars_get_the_even_modes_reverse_gear_unless_their_params_set_one() -> None:
    cars = SwarmSection(n_robots=2, vehicle="ackermann")
    assert max_reverse(cars, 0, even=True) == EVEN_REVERSE
    assert max_reverse(cars, 0, even=False) == 0.0
    own = SwarmSection(n_robots=2, vehicle="ackermann", params={"max_reverse": 0.2})
    assert max_reverse(own, 1, even=True) == 0.2


def test_groups_take_their_own_model_and_max_speed_over_the_swarms() -> None:
    sw = SwarmSection.model_validate(
        {
            "n_robots": 3,
            "max_speed": 2.0,
            "groups": [{"count": 1, "vehicle": "unicycle", "max_speed": 5.0}, {"count": 2}],
        }
    )
    f = fleet(sw, even=False, source="s")
    assert f.models == ("unicycle", "holonomic", "holonomic")
    assert f.max_speed.tolist() == [5.0, 2.0, 2.0]
    assert vehicles(sw) == {"unicycle", "holonomic"}


def test_a_convoy_on_a_road_has_the_sections_vehicles_and_margin() -> None:
    section = ConvoySection(road=[(0.0, 0.0), (100.0, 0.0)], n_vehicles=2, speed=1.5, margin=9.0)
    part = convoy(section, base=Path(), source="s")
    assert part is not None
    assert (part.convoy.n_vehicles, part.convoy.speed, part.margin, part.meta) == (2, 1.5, 9.0, {})
    assert part.convoy.timing is None
    assert convoy(None, base=Path(), source="s") is None


def test_a_convoy_on_a_recorded_drive_keeps_its_timing_and_frame() -> None:
    section = ConvoySection(gpx="around-visnjan-with-car.gpx")
    part = convoy(section, base=GPX, source="s")
    assert part is not None and part.convoy.timing is not None
    t, s = part.convoy.timing
    assert t.shape == s.shape and s[0] == 0.0 and np.all(np.diff(s) >= 0)
    assert "utm_zone" in part.meta


def test_obstacles_without_a_kappa_keep_the_formations() -> None:
    entries = [
        ObstacleSection(position=(1.0, 2.0), radius=0.5),
        ObstacleSection(position=(3.0, 4.0), kappa=2.0),
    ]
    got = obstacles(entries)
    assert got is not None
    assert got.position.tolist() == [[1.0, 2.0], [3.0, 4.0]]
    assert np.isnan(got.kappa[0]) and got.kappa[1] == 2.0
    assert obstacles([]) is None


def test_surfaces_take_the_robots_in_order() -> None:
    sc = Scenario.model_validate(
        {"swarm": {"n_robots": 3}, "formation": CIRCLE,
         "surfaces": [{"robots": 1}, {"robots": 2, "offset": [20.0, 0.0]}]}
    )  # fmt: skip
    got = surfaces(sc.surfaces, formations=sc.surface_formations())
    assert got is not None and got.counts() == [1, 2]
    assert got.formations[1].center == (20.0, 0.0)
    assert surfaces([], formations=[]) is None


def test_comms_without_a_section_is_the_perfect_network() -> None:
    assert comms(None) == CommsModel()
    section = CommsSection(period=0.2, latency=0.1, loss=0.3, gps_sigma=0.5, timeout=4.0)
    assert comms(section) == CommsModel(
        period=0.2, latency=0.1, loss=0.3, gps_sigma=0.5, timeout=4.0
    )


def test_the_leader_follower_line_follows_the_robots_order() -> None:
    line = leader_follower(LeaderFollowerSection(spacing=6.0), n_robots=3)
    assert line is not None and (line.order, line.spacing, line.dR) == ((0, 1, 2), 6.0, 1.0)
    assert leader_follower(None, n_robots=3) is None


def test_build_composes_the_pieces() -> None:
    sc = Scenario.model_validate(
        {"swarm": {"n_robots": 4, "vehicle_radius": 0.5}, "formation": CIRCLE,
         "sim": {"seed": 3, "duration": 2.0},
         "convoy": {"road": [[0.0, 0.0], [100.0, 0.0]], "n_vehicles": 2},
         "obstacles": [{"position": [50.0, 50.0], "radius": 2.0}],
         "events": [{"time": 1.0, "kind": "fail", "robots": [3]}]}
    )  # fmt: skip
    spec = build(sc, source="composed")
    assert isinstance(spec.swarm.membership, Membership)
    assert spec.swarm.membership.fail_time[3] == 1.0
    assert spec.convoy is not None and spec.convoy_margin == sc.convoy.margin  # type: ignore[union-attr]
    assert spec.meta["obstacle_radii"] == [0.0, 0.0, 2.0]
    assert spec.meta["scenario"] == "composed" and spec.seed == 3
    assert build(sc, seed=4).seed == 4
    alone = build(sc.model_copy(update={"convoy": None}))
    assert alone.convoy is None and alone.convoy_margin == RunSpec.convoy_margin


# -- a bad value in each section: the same one-line error --------------------------------------

BASE = {
    "swarm": "n_robots = 4\n",
    "formation": 'shape = "circle"\nR_star = 8.0\ndR_in = 1.0\ndR_out = 1.0\ndR_avoid = 2.0\n',
    "sim": "duration = 1.0\n",
}
GROUPS = '[[swarm.groups]]\ncount = 2\nvehicle = "ackermann"\nparams = {wheelbase = -2.0}\n'
EVENTS = '[[events]]\ntime = 1.0\nkind = "fail"\nrobots = [1]\n'
EVENTS += '[[events]]\ntime = 2.0\nkind = "join"\nrobots = [1]\n'

#: (section, what it adds, what follows the sections, the error after "FILE: ")
BAD = {
    "swarm": ("swarm", "params = {wheelbase = 2.0}\n", "",
              "swarm: unknown holonomic parameter(s) wheelbase; allowed: gain, max_speed"),
    "swarm.groups": ("swarm", "", GROUPS + "[[swarm.groups]]\ncount = 2\n",
                     "swarm: AckermannParams.wheelbase = -2.0 is not allowed: must be finite "
                     "and in (0, inf)"),
    "swarm.max_speed": ("swarm", "max_speed = 0.0\n", "",
                        "swarm.max_speed: must be greater than 0, got 0.0"),
    "formation": ("formation", "gamma = 0.5\n", "",
                  "formation.gamma: gamma = 0.5 is not allowed for a circle: must be 1"),
    "formation.even": ("formation", 'spacing = "even"\nspacing_neighbours = 9\n', "",
                       "formation.spacing_neighbours: must be less than or equal to 8, got 9"),
    "center": ("center", 'path = "gpx"\nfile = "missing.gpx"\n', "",
               "center.file: DIR/missing.gpx: no such GPX file"),
    "center.waypoints": ("center", 'path = "waypoints"\nwaypoints = [[0.0, 0.0]]\n', "",
                         "center.path: path = 'waypoints' needs waypoints = [[x, y], ...] and "
                         "speed (m/s)"),
    "events": ("events", None, EVENTS, "events: robot 1 fails before it joins"),
    "convoy": ("convoy", "road = [[0.0, 0.0], [0.0, 0.0]]\n", "",
               "convoy: convoy.road: at least two distinct waypoints are needed"),
    "convoy.gpx": ("convoy", 'gpx = "missing.gpx"\n', "",
                   "convoy.gpx: DIR/missing.gpx: no such GPX file"),
    "comms": ("comms", "loss = 1.0\n", "", "comms.loss: must be less than 1, got 1.0"),
    "obstacles": ("obstacles", None, "[[obstacles]]\nposition = [0.0, 0.0]\nradius = -1.0\n",
                  "obstacles.0.radius: must be greater than or equal to 0, got -1.0"),
    "surfaces": ("surfaces", None, "[[surfaces]]\nrobots = 3\n",
                 "surfaces: the robots add up to 3, must equal swarm.n_robots = 4 (every robot "
                 "follows one surface)"),
    "init": ("init", "positions = [[0.0, 0.0]]\n", "",
             "init.positions: init.positions has 1 points, must have n_robots = 4"),
    "sim": ("sim", "dt = 2.0\n", "", "sim: sim.duration = 1.0 is not allowed: must be >= dt"),
    "faults": ("faults", 'kill = ["x"]\n', "",
               "faults.kill.0: 'x' is not allowed: write PERCENT%@TIME, e.g. 30%@60 (30 % of "
               "the agents at t = 60 s)"),
    "leader_follower": ("leader_follower", "spacing = 0.0\n", "",
                        "leader_follower.spacing: must be greater than 0, got 0.0"),
}  # fmt: skip


def load_and_build(path: Path) -> RunSpec:
    loaded = load(str(path))
    return build(loaded.scenario, loaded.source, loaded.base_dir)


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_value_in_each_section_gives_its_one_line_error(tmp_path: Path, case: str) -> None:
    section, body, after, message = BAD[case]
    sections = dict(BASE)
    if body is not None:
        sections[section] = sections.get(section, "") + body
    text = "".join(f"[{k}]\n{v}" for k, v in sections.items()) + after
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as err, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        load_and_build(path)
    line = str(err.value).replace(str(tmp_path), "DIR")
    assert line == f"DIR/bad.toml: {message}"
    assert "\n" not in line


def test_a_start_that_does_not_fit_in_memory_is_refused_as_init_spread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(R, "memory_limit", lambda: R.Limit(2**20, "test container"))
    path = tmp_path / "dense.toml"
    path.write_text(
        "[swarm]\nn_robots = 100000\n[formation]\nR_star = 500.0\ndR_avoid = 2.0\n"
        "[init]\nspread = 1.0\n",
        encoding="utf-8",
    )
    with pytest.raises(ScenarioError) as err:
        load_and_build(path)
    assert str(err.value) == (
        f"{path}: init.spread: a spread of 1 m starts 100,000 robots with about 61,977 others "
        "within 1.2 m (four vehicle radii) of each: drawing them apart would need about 127 GiB "
        "of memory, 1 MiB is available (test container): raise init.spread to at least "
        "1.29e+09 m or use fewer robots (swarm.n_robots)"
    )
