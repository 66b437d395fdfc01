"""The even mode's contact guard (swarmband.fields.guard) and joiners kept off members."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmband as sb
from swarmband.fields.guard import FLOOR, Barrier, Movers, closing_limit, contact_guard
from swarmband.scenarios import ScenarioError
from swarmband.sim.events import clear_spot

RING = str(Path(__file__).resolve().parents[1] / "benchmarks" / "spacing" / "ring.toml")
HOLO = {"steered": np.zeros(2, bool), "heading": np.zeros(2), "brake": np.inf}


def _guard(v, p, *, gain=2.0, clearance=1.0, contact=0.7, touch=0.6, rate=1.0, crawl=0.2,
           **kw):  # fmt: skip
    """Every robot senses every other (all pairs)."""
    n = p.shape[0]
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    kw = {**HOLO, **kw} if n == 2 else {"steered": np.zeros(n, bool), "heading": np.zeros(n),
                                          "brake": np.inf, **kw}  # fmt: skip
    return contact_guard(v, p, i, p[j], movers=Movers(gain=gain, **kw),
                         barrier=Barrier(clearance, contact, touch, rate, crawl))


def test_the_closing_limit_is_zero_at_the_clearance_negative_inside_and_bounded_by_braking():
    d = np.array([0.5, 1.0, 1.5, 11.0])
    a = closing_limit(d, 1.0, 1.0, np.inf)
    assert a[1] == 0.0 and a[0] == pytest.approx(-0.5) and a[2] == pytest.approx(0.5)
    braked = closing_limit(d, 1.0, 1.0, 2.0)  # sqrt(2 * 2 * 10) = 6.3 < 10
    assert braked[3] == pytest.approx(math.sqrt(40.0)) and braked[2] == pytest.approx(0.5)


def test_two_holonomic_robots_driven_at_each_other_stop_at_the_clearance_and_slide_on():
    dt, gain = 0.1, 2.0
    for side, lo, hi in ((0.0, 1.0, 1.05), (0.2, 1.0, 3.0)):  # head on; robot 0 also sideways
        p = np.array([[0.0, 0.0], [3.0, 0.0]])
        v = np.array([[1.0, side], [-1.0, 0.0]])
        closest = np.inf
        for _ in range(300):
            p = p + dt * gain * _guard(v, p)
            closest = min(closest, float(np.hypot(*(p[1] - p[0]))))
        assert lo - 1e-9 <= closest < hi  # it closes to the clearance, never below
        assert p[0, 1] >= 300 * dt * gain * side - 1e-9  # the sideways part is kept


def test_a_neighbour_far_away_or_moving_off_leaves_the_command_alone():
    p = np.array([[0.0, 0.0], [20.0, 0.0]])
    v = np.array([[1.0, 0.5], [1.0, -0.3]])  # robot 1 drives away from robot 0
    np.testing.assert_array_equal(_guard(v, p), v)


def test_a_steered_robot_facing_a_neighbour_slows_along_its_command_direction():
    p = np.array([[0.0, 0.0], [2.0, 0.0]])
    v = np.array([[0.0, 1.0], [0.0, 0.0]])  # robot 0 heads at robot 1, its command is +y
    out = _guard(v, p, steered=np.array([True, False]), heading=np.array([0.3, 0.0]),
                 turn_radius=0.0)  # fmt: skip
    a = closing_limit(np.array([2.0]), 0.7, 1.0, np.inf)[0]  # contact: turns on the spot
    assert 2.0 * np.hypot(*out[0]) * math.cos(0.3) <= a + 1e-12
    assert out[0, 0] == 0.0 and out[0, 1] > 0  # same direction, slower
    # nose to nose inside the contact distance: stopped, but not below the floor
    near = _guard(v, np.array([[0.0, 0.0], [0.65, 0.0]]), steered=np.array([True, False]),
                  heading=np.array([0.0, 0.0]))  # fmt: skip
    assert np.hypot(*near[0]) == pytest.approx(FLOOR, rel=0.01)


def test_a_car_inside_the_clearance_turns_away_on_its_headings_side_at_crawl():
    # a car 0.9 m from a neighbour 30 degrees off its nose to the left: it can turn right
    ang = math.radians(30.0)
    p = np.array([[0.0, 0.0], [0.9 * math.cos(ang), 0.9 * math.sin(ang)]])
    v = np.array([[0.0, 1.0], [0.0, 0.0]])  # the field sends it left, past the neighbour
    out = _guard(v, p, steered=np.array([True, False]), heading=np.array([0.0, 0.0]),
                 turn_radius=np.array([0.6, 0.0]), brake=2.0)  # fmt: skip
    u = (p[1] - p[0]) / 0.9
    assert float(out[0] @ u) == pytest.approx(0.0, abs=1e-12)  # perpendicular to the neighbour
    assert out[0, 1] < 0  # on the heading's side (right), not through the neighbour
    assert 2.0 * np.hypot(*out[0]) == pytest.approx(0.2)  # crawl


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 7),
    seed=st.integers(0, 10_000),
)
def test_holonomic_robots_on_random_commands_never_touch(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = np.stack([np.arange(n) * 1.5, np.zeros(n)], axis=1) + rng.uniform(-0.2, 0.2, (n, 2))
    target = rng.uniform(-3, 3, (n, 2))  # each drives to a point, through the others
    closest = np.inf
    for _ in range(150):
        v = np.clip(target - p, -1.5, 1.5)
        p = p + 0.1 * 2.0 * _guard(v, p)
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        closest = min(closest, float(d[~np.eye(n, dtype=bool)].min()))
    assert closest >= 0.6  # never closer than touching (two vehicle radii of 0.3 m)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 9), seed=st.integers(0, 10_000), box=st.sampled_from([1.5, 4.0, 30.0]))
def test_the_prefilter_gives_the_result_of_every_pair(n: int, seed: int, box: float) -> None:
    """Only pairs that can bind are worked through; the others are checked afterwards (and
    everything redone should one have bound): the result is the same, to the bit."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-box, box, (n, 2))
    v = rng.normal(0.0, 1.0, (n, 2)) * rng.choice([0.0, 0.3, 3.0], (n, 1))
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    movers = Movers(gain=rng.choice([1.0, 2.0], n), brake=rng.choice([np.inf, 2.0], n),
                    steered=rng.random(n) < 0.6, heading=rng.uniform(-np.pi, np.pi, n),
                    turn_radius=rng.choice([0.0, 0.6], n), reverse=rng.choice([0.0, 0.5], n))
    kw = dict(barrier=Barrier(clearance=1.0, contact=0.7, touch=0.6, rate=1.0, crawl=0.2),
              movers=movers)  # fmt: skip
    fast = contact_guard(v, p, i, p[j], **kw)
    every = contact_guard(v, p, i, p[j], prefilter=False, **kw)
    np.testing.assert_array_equal(fast, every)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_cars_driving_out_of_a_crowded_start_do_not_touch(seed: int) -> None:
    # ten cars in an 8.6 m square around the centre of a gamma 0.3 ring: without the guard
    # these seeds touched in the first 2 s (docs/spacing.md)
    r = sb.simulate(RING, {
        "swarm.n_robots": 10, "swarm.vehicle": "ackermann", "formation.shape": "ellipse",
        "formation.gamma": 0.3, "formation.R_star": 13.699, "formation.dR_avoid": 5.4,
        "init.spread": 4.11, "sim.duration": 60.0, "sim.dt": 0.1, "sim.record_every": 1,
    }, seed=seed)  # fmt: skip
    assert r.metrics["collisions"] == 0
    assert r.metrics["min_separation_all"] >= 0.6


def test_a_car_nose_to_nose_whose_turn_would_touch_backs_up_where_it_has_a_reverse_gear():
    # 0.8 m apart, head on: a turn away at 0.6 m radius passes 0.56 m from the other car
    p = np.array([[0.0, 0.0], [0.8, 0.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    cars = {"steered": np.array([True, True]), "heading": np.array([0.0, math.pi]),
            "turn_radius": 0.6, "brake": 2.0}  # fmt: skip
    stuck = _guard(v, p, **cars)  # no reverse gear: both stopped at the floor (the deadlock)
    assert np.all(np.hypot(*stuck.T) < 1e-3)  # a creep at most: stopped
    out = _guard(v, p, reverse=0.5, **cars)
    assert np.allclose(out, [[-0.1, 0.0], [0.1, 0.0]])  # straight back at crawl / gain
    # Somebody within the clearance behind robot 0: it stays; robot 1 still backs up.
    p3 = np.array([[0.0, 0.0], [0.8, 0.0], [-0.9, 0.0]])
    three = _guard(np.r_[v, [[0.0, 0.0]]], p3, reverse=0.5, steered=np.array([True, True, False]),
                   heading=np.array([0.0, math.pi, 0.0]), turn_radius=0.6, brake=2.0)  # fmt: skip
    assert three[0, 0] > -1e-3 and np.allclose(three[1], [0.1, 0.0])  # 0 does not back up


def test_a_car_beside_a_neighbour_is_not_sent_off_along_it():
    # two cars abreast 0.65 m apart, heading north, their field pulling them west: the
    # escape turn is for a neighbour in front; abreast (e.u = 0.1) the command is kept
    p = np.array([[0.0, 0.0], [0.65, -0.065]])
    v = np.array([[-1.0, -0.2], [-1.0, -0.2]])
    out = _guard(v, p, steered=np.array([True, True]), heading=np.array([math.pi / 2] * 2),
                 turn_radius=0.6, brake=2.0)  # fmt: skip
    assert out[0, 0] < -0.4  # robot 0 (the neighbour is off its right side) still goes west


@pytest.mark.parametrize(("n", "gamma", "seed"), [(10, 0.3, 7), (50, 1.0, 9)])
def test_the_goal_tables_deadlocked_cars_now_settle(n: int, gamma: float, seed: int) -> None:
    """docs/spacing.md: these runs left two cars nose to nose (n10) or abreast (n50) for good;
    with the even mode's reverse gear and the escape for neighbours in front they settle."""
    import sys

    sys.path.insert(0, str(Path(RING).parents[1]))
    from spacing import ring  # benchmarks/spacing.py: the goal table's ring cell

    sw = ring(n, gamma, "ackermann", 1, False)
    r = sb.simulate(sw.scenario, sw.overrides, seed=seed)
    m = r.metrics
    assert m["time_to_band_all"] <= 60.0 and m["spacing_cv"] <= 0.05 and m["collisions"] == 0
    assert np.any(r.trajectory.speed < 0.0)  # somebody backed up
    forward_only = sb.simulate(sw.scenario, {**sw.overrides, "swarm.params": {"max_reverse": 0.0}},
                               seed=seed) if n == 10 else None  # fmt: skip
    if forward_only is not None:  # without the reverse gear the deadlock is back
        assert math.isnan(forward_only.metrics["time_to_band_all"])
        assert np.all(forward_only.trajectory.speed >= 0.0)


def test_the_even_mode_gives_cars_a_reverse_gear_the_papers_mode_does_not() -> None:
    from swarmband.workflow import prepare

    def gear(**over: object) -> float:
        fleet = prepare(RING, {"swarm.vehicle": "ackermann", **over}).spec.swarm.fleet
        return float(np.max(fleet.params("ackermann").max_reverse))

    assert gear() == 0.5
    assert gear(**{"swarm.params": {"max_reverse": 0.2}}) == 0.2
    fleet = prepare(
        RING, ["swarm.vehicle=ackermann", "swarm.params.max_reverse=0.3"]
    ).spec.swarm.fleet
    assert float(np.max(fleet.params("ackermann").max_reverse)) == 0.3  # --set's nested key
    assert gear(**{"formation.spacing": "paper"}) == 0.0
    assert float(sb.simulate("field-ellipse", {"sim.duration": 20.0}).trajectory.speed.min()) >= 0.0


def test_a_joining_robot_appears_clear_of_the_members() -> None:
    others = np.array([[0.1, 0.0], [5.0, 5.0]])
    spot = clear_spot(np.array([0.0, 0.0]), others, 1.2)
    assert np.hypot(*(others - spot).T).min() >= 1.2
    assert np.hypot(*spot) == pytest.approx(1.2)  # on the first ring
    free = np.array([3.0, 0.0])
    np.testing.assert_array_equal(clear_spot(free, others, 1.2), free)


def test_the_influx_joiner_that_appeared_on_a_member_now_joins_beside_it() -> None:
    r = sb.simulate("even-influx", {"sim.dt": 0.1, "sim.duration": 70.0}, seed=8)
    assert r.metrics["collisions"] == 0
    assert any("joined" in line and "a member stood there" in line for line in r.log)


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"formation.clearance": 0.0}, "clearance"),
        ({"formation.clearance": math.inf}, "clearance"),
        ({"formation.spacing": "paper", "formation.clearance": 1.0}, "clearance"),
    ],
)
def test_bad_clearances_are_one_line_errors(overrides: dict[str, object], match: str) -> None:
    with pytest.raises(ScenarioError, match=match) as err:
        sb.simulate("even-circle", {"sim.duration": 1.0, **overrides})
    assert "\n" not in str(err.value)
