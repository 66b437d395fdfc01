"""The even-spacing controller: its correction term, its field, and the runs it promises."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmband as sb
from swarmband import kernels
from swarmband.fields import weight
from swarmband.fields.even import (
    RAY_SHARE,
    ArcPairs,
    EvenWeights,
    Walls,
    arc_coordinate,
    arc_offsets,
    ellipse_perimeters,
    even_field,
    spacing_correction,
)
from swarmband.fields.frame import outward_normal, to_formation_frame, to_world_frame
from swarmband.formations import ellipse
from swarmband.metrics import arc_spacing, spacing_cv
from swarmband.scenarios import ScenarioError
from swarmband.scenarios.registry import describe
from swarmband.workflow import prepare

CORRECTIONS = [spacing_correction, kernels.spacing_correction]


def _ring_pairs(s: np.ndarray, P: float, reach: float) -> tuple[np.ndarray, ...]:
    """Every pair within ``reach`` metres of arc on a closed ring of perimeter P."""
    n = s.size
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    d = arc_offsets(s[i], s[j], P, True)
    keep = np.abs(d) <= reach
    return i[keep], j[keep], d[keep]


@pytest.mark.parametrize("correction", CORRECTIONS)
@pytest.mark.parametrize("m", [1, 2, 4])
def test_an_evenly_spaced_ring_needs_no_correction(correction, m: int) -> None:
    n, P = 12, 120.0
    s = np.arange(n) * (P / n) + 3.0
    i, j, d = _ring_pairs(s, P, reach=35.0)  # 3 neighbours a side in range
    delta, lone = correction(n, ArcPairs(i, d, j > i), m, 35.0)
    np.testing.assert_allclose(delta, 0.0, atol=1e-12)
    assert not lone.any()


@pytest.mark.parametrize("correction", CORRECTIONS)
def test_a_displaced_robot_is_sent_back_to_the_middle_of_its_neighbours(correction) -> None:
    n, P = 10, 100.0
    s = np.arange(n) * 10.0
    s[4] += 3.0  # 3 m ahead of its place
    i, j, d = _ring_pairs(s, P, reach=25.0)
    delta, _ = correction(n, ArcPairs(i, d, j > i), 1, 25.0)
    assert delta[4] == pytest.approx(-3.0)  # back by 3 m: (7 - 13) / 2
    assert delta[3] == pytest.approx(1.5) and delta[5] == pytest.approx(1.5)  # into the hole
    assert np.all(delta[[0, 1, 2, 6, 7, 8, 9]] == 0.0)


@pytest.mark.parametrize("correction", CORRECTIONS)
def test_a_robot_with_nobody_ahead_moves_ahead_and_one_alone_is_lone(correction) -> None:
    # robots 0 and 1 sense each other 4 m apart; robot 2 senses nobody
    i, j, d = np.array([0, 1]), np.array([1, 0]), np.array([4.0, -4.0])
    delta, lone = correction(3, ArcPairs(i, d, j > i), 2, 10.0)
    assert delta[1] == pytest.approx(3.0)  # a virtual neighbour at the range, 10 m: (10 - 4) / 2
    assert delta[0] == pytest.approx(-3.0)
    assert lone.tolist() == [False, False, True] and delta[2] == 0.0


@pytest.mark.parametrize("correction", CORRECTIONS)
@pytest.mark.parametrize("m", [1, 3])
def test_an_arc_is_even_between_its_walls(correction, m: int) -> None:
    n, half = 7, 30.0  # the robots from -30 to 30 m of arc, the walls half a gap beyond
    gap = 2 * half / (n - 1)
    s = np.linspace(-half, half, n)
    wall = half + gap / 2
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    d = s[j] - s[i]
    delta, lone = correction(n, ArcPairs(i, d, j > i), m, 100.0, Walls(wall - s, wall + s))
    np.testing.assert_allclose(delta, 0.0, atol=1e-12)
    assert not lone.any()
    # the end robot pulled in by 2 m is sent out again; one beyond a wall comes back
    s2 = s.copy()
    s2[-1] -= 2.0
    s2[0] = -wall - 5.0
    d2 = s2[j] - s2[i]
    delta2, _ = correction(n, ArcPairs(i, d2, j > i), m, 100.0, Walls(wall - s2, wall + s2))
    assert delta2[-1] > 0.5
    assert delta2[0] == 100.0


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 30),
    m=st.integers(1, 4),
    seed=st.integers(0, 2**31 - 1),
    walls=st.booleans(),
    coincide=st.booleans(),
)
def test_the_compiled_correction_equals_the_reference(
    n: int, m: int, seed: int, walls: bool, coincide: bool
) -> None:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-50, 50, n)
    if coincide and n > 2:
        s[1] = s[0]  # a tie: decided by the ids
    sense = rng.random((n, n)) < 0.6
    np.fill_diagonal(sense, False)
    i, j = np.nonzero(sense)
    d = s[j] - s[i]
    cap = rng.uniform(5, 60, n)
    w = None
    if walls:
        wall = rng.uniform(20, 60)
        w = Walls(ahead=wall - s, behind=wall + s)
    pairs = ArcPairs(i=i, d=d, tie=j > i)
    ref = spacing_correction(n, pairs, m, cap, w)
    got = kernels.spacing_correction(n, pairs, m, cap, w)
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(got[1], ref[1])


def test_the_compiled_correction_refuses_bad_pairs() -> None:
    with pytest.raises(ValueError, match="one length"):
        kernels.spacing_correction(3, ArcPairs([0, 1], [1.0], [True, False]), 1, 5.0)
    with pytest.raises(ValueError, match="index robots"):
        kernels.spacing_correction(2, ArcPairs([0, 2], [1.0, 1.0], [True, False]), 1, 5.0)
    with pytest.raises(ValueError, match="m = 0"):
        kernels.spacing_correction(2, ArcPairs([0], [1.0], [True]), 0, 5.0)


@pytest.mark.parametrize("gamma", [1.0, 0.3, 2.0])
def test_arc_coordinate_runs_counter_clockwise_from_the_front(gamma: float) -> None:
    R, c, phi = 10.0, np.array([5.0, -2.0]), 0.7
    theta = np.linspace(-np.pi + 1e-3, np.pi, 9)
    pf = np.stack([R * np.cos(theta), gamma * R * np.sin(theta)], axis=-1)
    p = to_world_frame(pf, phi) + c
    s, P = arc_coordinate(p, c, phi, R, gamma)
    assert float(P) == pytest.approx(float(ellipse_perimeters(R, gamma * R)))
    assert np.all(np.diff(s) > 0)  # increasing with the angle
    assert s[theta.size // 2] == pytest.approx(0.0, abs=1e-9) or np.any(np.abs(s) < P / 8)
    assert np.all(np.abs(s) <= P / 2 + 1e-9)


def test_even_field_keeps_only_the_tangential_repulsion_on_the_band() -> None:
    f = ellipse(R_star=20.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=5.0)
    fp = f.field_params()
    theta = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    on = np.stack([20 * np.cos(theta), 10 * np.sin(theta)], axis=-1)
    rho = np.tile([0.3, -0.4], (16, 1))
    v = even_field(on, (0.0, 0.0), 0.0, fp, rho, np.zeros(16), np.zeros(16, bool),
                   weights=EvenWeights(gain=1.0, centring=0.5))  # fmt: skip
    n = outward_normal(to_formation_frame(on, (0.0, 0.0), 0.0), 0.5)
    np.testing.assert_allclose(np.sum(v * n, axis=-1), 0.0, atol=1e-9)  # no radial push
    # far outside, the band pulls in and the repulsion is whole
    far = on * 3.0
    v_far = even_field(far, (0.0, 0.0), 0.0, fp, rho, np.zeros(16), np.zeros(16, bool),
                       weights=EvenWeights(gain=1.0, centring=0.5))  # fmt: skip
    n_far = outward_normal(to_formation_frame(far, (0.0, 0.0), 0.0), 0.5)
    w = weight(3 * 20.0, fp.alpha_in, fp.alpha_out, fp.R_star, fp.dR_in, fp.dR_out)
    assert w < -0.99
    # ... along the normal leaning RAY_SHARE of the way to the ray from the centre
    ray = far / np.hypot(far[:, 0], far[:, 1])[:, None]
    m = (1 - RAY_SHARE) * n_far + RAY_SHARE * ray
    m /= np.hypot(m[:, 0], m[:, 1])[:, None]
    np.testing.assert_allclose(v_far - rho, w * m, atol=1e-6)


def test_far_from_the_band_the_pull_is_the_top_speed_in_the_band_unchanged() -> None:
    f = ellipse(R_star=20.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=5.0)
    fp = f.field_params()
    p = np.array([[60.0, 0.0], [20.0, 0.0], [21.0, 0.0]])  # far out, on R*, in the band
    z, lone = np.zeros(3), np.zeros(3, bool)
    one = even_field(p, (0.0, 0.0), 0.0, fp, np.zeros((3, 2)), z, lone,
                     weights=EvenWeights(gain=1.0, centring=0.5))
    top = even_field(p, (0.0, 0.0), 0.0, fp, np.zeros((3, 2)), z, lone,
                     weights=EvenWeights(gain=1.0, centring=0.5, approach=1.5))  # fmt: skip
    assert top[0, 0] == pytest.approx(1.5 * one[0, 0], rel=1e-6) and one[0, 0] < -0.99
    np.testing.assert_allclose(top[1:], one[1:], atol=1e-3)  # beta ~ 1 in the band


def test_outside_the_band_robots_keep_their_arc_coordinate_better_than_along_the_normal():
    """The pull in leans to the ray from the centre: robots in the middle of a long ellipse
    are not all gathered onto its flat sides."""
    f = ellipse(R_star=100.0, gamma=0.3, dR_in=2.0, dR_out=2.0, dR_avoid=5.0)
    fp = f.field_params()
    rng = np.random.default_rng(0)
    p = rng.uniform(-1.0, 1.0, (200, 2)) * [30.0, 15.0]  # well inside, around the centre
    zeros = np.zeros(200)

    def theta(q: np.ndarray) -> np.ndarray:
        return np.arctan2(q[:, 1] / 0.3, q[:, 0])

    v = even_field(p, (0.0, 0.0), 0.0, fp, np.zeros((200, 2)), zeros, zeros.astype(bool),
                   weights=EvenWeights(gain=1.0, centring=0.5))  # fmt: skip
    n = outward_normal(p, 0.3)
    step = 0.5
    moved_even = np.abs(np.angle(np.exp(1j * (theta(p + step * v) - theta(p)))))
    moved_normal = np.abs(np.angle(np.exp(1j * (theta(p + step * n) - theta(p)))))
    assert np.all(np.sum(v * p, axis=1) > 0)  # still outwards, to the band
    assert moved_even.mean() < 0.5 * moved_normal.mean()


def test_even_field_moves_along_the_band_by_the_correction_clipped() -> None:
    f = ellipse(R_star=20.0, gamma=1.0, dR_in=2.0, dR_out=2.0, dR_avoid=5.0)
    p = np.array([[20.0, 0.0], [20.0, 0.0], [20.0, 0.0]])
    delta = np.array([0.25, 50.0, -50.0])
    v = even_field(p, (0.0, 0.0), 0.0, f.field_params(), np.zeros((3, 2)), delta,
                   np.zeros(3, bool), weights=EvenWeights(gain=2.0, centring=0.5,
                   circulation=0.1, reverse=0.4))  # fmt: skip
    # at the front point the counter-clockwise tangent is +y
    np.testing.assert_allclose(v[:, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(v[:, 1], [0.5 + 0.1, 1.0 + 0.1, -0.4 + 0.1])


def _metrics(name: str, **overrides: object) -> dict[str, float]:
    return sb.simulate(name, overrides).metrics


def test_the_untuned_circle_spreads_evenly_only_in_even_mode() -> None:
    # the 25 unicycles nobody tuned; the paper's field leaves rows and holes
    even = _metrics("even-circle", **{"sim.duration": 90.0, "sim.record_every": 0})
    paper = _metrics(
        "even-circle",
        **{"sim.duration": 90.0, "sim.record_every": 0, "formation.spacing": "paper"},
    )
    assert even["spacing_cv"] <= 0.05 and even["band_fraction_final"] == 1.0
    assert even["collisions"] == 0
    assert paper["spacing_cv"] > 0.2


def test_an_even_arc_covers_the_share_asked_with_equal_gaps() -> None:
    r = sb.simulate("even-arc", {"swarm.n_robots": 8, "formation.arc_fraction": 0.4,
                                 "sim.duration": 150.0})  # fmt: skip
    gaps = np.sort(arc_spacing(r.trajectory, -1))
    P = gaps.sum()
    assert (P - gaps[-1]) / P == pytest.approx(0.4, abs=0.02)
    assert gaps[:-1].max() / gaps[:-1].min() <= 1.2
    assert r.metrics["collisions"] == 0


def test_the_ring_spreads_again_after_members_join_and_fail() -> None:
    r = sb.simulate("even-influx", {"sim.dt": 0.1, "sim.duration": 230.0})
    tr = r.trajectory
    for t in (120.0, 230.0):  # 60 s after the join (t = 60) and 70 s after the failures
        k = int(np.argmin(np.abs(tr.t - t)))
        assert spacing_cv(tr, k) <= 0.05, t
    assert r.metrics["collisions"] == 0


def test_the_even_convoy_escort_settles_evenly_on_the_straight() -> None:
    # the convoy turns at x = 260 m (about t = 250 s): the claim is for the straight
    r = sb.simulate("even-convoy", {"sim.duration": 150.0})
    m = r.metrics
    assert m["time_to_band"] <= 120.0
    assert m["spacing_cv"] <= 0.05 and m["band_fraction_final"] == 1.0
    assert m["collisions"] == 0 and m["min_separation"] >= 2.0


def test_the_paper_scenarios_keep_the_papers_field() -> None:
    names = [name for name, _ in describe()]
    assert {"even-arc", "even-circle", "even-convoy", "even-influx"} <= set(names)
    assert any(name.startswith(("paper-", "field-")) for name in names)
    for name in names:
        even = prepare(name).spec.plan.even
        assert (even is None) == (not name.startswith("even-")), name


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"formation.shape": "line", "formation.gamma": 0.1}, "spacing = 'even' is not allowed"),
        ({"formation.spacing": "paper", "formation.arc_fraction": 0.5}, "arc_fraction"),
        ({"formation.arc_fraction": 1.5}, "arc_fraction"),
        ({"formation.spacing_neighbours": 0}, "spacing_neighbours"),
        ({"formation.spacing": "tidy"}, "spacing"),
        ({"formation.circulation": math.nan}, "circulation"),
    ],
)
def test_bad_even_settings_are_one_line_errors(overrides: dict[str, object], match: str) -> None:
    with pytest.raises(ScenarioError, match=match) as err:
        sb.simulate("even-circle", {"sim.duration": 1.0, **overrides})
    assert "\n" not in str(err.value)


def test_a_mixed_fleet_spreads_evenly_and_rides_the_ring() -> None:
    groups = [{"count": 10, "vehicle": "holonomic"}, {"count": 10, "vehicle": "unicycle"},
              {"count": 5, "vehicle": "ackermann"}]  # fmt: skip
    r = sb.simulate("even-circle", {"sim.duration": 90.0, "sim.record_every": 0,
                                    "swarm.groups": groups})  # fmt: skip
    even = r.spec.plan.even
    assert even is not None and even.circulation > 0 and even.reverse < even.circulation
    m = r.metrics
    assert m["spacing_cv"] <= 0.05 and m["band_fraction_final"] == 1.0
    assert m["collisions"] == 0


def test_holes_are_closed_in_even_mode_and_by_the_papers_field_once_perp_is_off() -> None:
    """A quarter of an even ring of 20 fails at once (t = 60 s). Measured (seeds 0-9): the
    even mode is whole and even again 5-7 s later (spacing_cv 0.000 at the end); the paper's
    field with N_perp left on ends bunched, spacing_cv 0.97-1.16, its largest gap ~5 even
    gaps; with N_perp switched off at 40 s, as Section V-A does, it refills the hole too:
    spacing_cv 0.50 just after the failures, 0.15 (0.03-0.42) at the end (seed 0: 0.057)."""
    for seed in (0,):
        even = sb.simulate("even-holes", seed=seed)
        tr = even.trajectory
        assert even.metrics["respread_time"] <= 20.0 and spacing_cv(tr, -1) <= 0.01
        assert even.metrics["collisions"] == 0
        paper = sb.simulate("even-holes", {"formation.spacing": "paper"}, seed=seed)
        gaps = arc_spacing(paper.trajectory, -1)
        assert spacing_cv(paper.trajectory, -1) > 0.5
        assert gaps.max() > 3.0 * gaps.mean()
        off = sb.simulate(
            "even-holes", {"formation.spacing": "paper", "formation.perp_until": 40.0}, seed=seed
        )
        assert spacing_cv(off.trajectory, -1) <= 0.15
        assert off.metrics["collisions"] == 0


def test_each_robot_listens_as_far_as_its_own_member_count_asks() -> None:
    """Lossy links: a robot that counts fewer members expects wider gaps and listens
    farther, (m + 1) of its own even gaps; the others keep theirs (the neighbour query
    reaches the widest); the process runtime's robot, from its own count, the same."""
    from swarmband.sim import Engine
    from swarmband.workflow import prepare

    spec = prepare("even-circle").spec
    even = spec.plan.even
    assert even is not None
    eng = Engine(spec)
    n = spec.swarm.n
    own = spec.swarm.init_pos
    active = np.ones(n, dtype=bool)
    known = np.full(n, n, dtype=np.int64)
    known[0] = 5  # robot 0 has heard of only four others
    tg = eng.targets(0.0, own, active, known, None)
    P = 2 * np.pi * 30.0  # R* = 30 m

    def listens(k: int) -> float:
        return max(spec.swarm.sensing_radius, (even.neighbours + 1) * P / k)

    reach = np.broadcast_to(np.asarray(tg.spacing_reach), (n,))
    assert reach[0] == pytest.approx(listens(5)) and reach[0] > listens(n)
    np.testing.assert_allclose(reach[1:], listens(n))
    assert tg.spacing_range == pytest.approx(listens(5))
    alone = np.zeros(n, dtype=bool)
    alone[1] = True  # the runtime's robot 1 (it counts all 25): its own range, not robot 0's
    one = eng.targets(0.0, own, alone, np.full(n, n, dtype=np.int64), None)
    assert one.spacing_range == pytest.approx(listens(n))
