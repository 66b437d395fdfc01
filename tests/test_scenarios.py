"""Acceptance tests of the built-in scenarios: the paper's claims (docs/reproduction.md).

Each built-in scenario has a test of its claim, measured with the stable metrics. Runs are
shortened (``sim.dt`` / ``sim.record_every`` overrides) only where the claim is measured the
same way; the thresholds leave a margin over the values measured on several seeds, noted at
each test as "measured: ...". Runs are cached per test process: tests must not modify them.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import swarmband
import swarmband.metrics as M
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.fields import elliptic_distance, to_formation_frame
from swarmband.sim import Trajectory

# dt = 0.1 s, record every 0.2 s: the same record step as the defaults of these scenarios,
# measured to give the same claim values (time_to_band, gaps, switch times) as dt = 0.05.
FAST = ("sim.dt=0.1", "sim.record_every=2")
# The compiled step: the reference run to 1e-8 m (test_backends) and 2-7 times faster for the
# runs of 10-40 robots without communication noise, where auto takes the NumPy step. Measured:
# paper-arc seeds 0-3, 8 (400 s), paper-convoy seed 0 (560 s), tuned-ellipse, tuned-circle and
# paper-ellipse seed 15 (60 s) within 2e-11 m of the NumPy step's positions throughout.
# The golden metrics and the determinism tests keep the default (auto) step.
COMPILED = ("sim.kernel=numba",)


def simulate(name: str, seed: int = 0, overrides: tuple[str, ...] = ()) -> Trajectory:
    """A fresh run (not cached) of a built-in scenario or file."""
    return swarmband.simulate(name, list(overrides), seed=seed).trajectory


@functools.cache
def run(name: str, seed: int = 0, overrides: tuple[str, ...] = ()) -> Trajectory:
    """A cached run: shared by the tests of one process, never to be modified."""
    return simulate(name, seed, overrides)


def arc_gaps_without_largest(tr: Trajectory) -> np.ndarray:
    """The arc-length gaps between neighbours at the end, less the one big empty gap."""
    return np.sort(M.final_arc_spacing(tr))[:-1]


# Every built-in scenario must have a claim test below: a scenario added without one fails here.
CLAIM_TESTS = {
    "paper-ellipse": "test_table2_as_printed_spreads_under_the_printed_root_not_by_distance",
    "paper-circle": "test_table2_as_printed_spreads_under_the_printed_root_not_by_distance",
    "tuned-ellipse": "test_table2_ellipse_and_circle_settle_evenly",
    "tuned-circle": "test_table2_ellipse_and_circle_settle_evenly",
    "paper-arc": "test_table2_arc_gathers_at_the_front_dR_avoid_apart",
    "paper-influx": "test_table3_influx_and_failure_switch_R_star",
    "paper-convoy": "test_convoy_ellipse_becomes_circular_in_the_turn",
    "field-ellipse": "test_table4_field_ellipse_holds_band_and_spacing",
    "field-line": "test_table4_field_line_ends_about_10_m_apart_in_a_line",
    # the even-spacing controller's scenarios: their claims are tested in test_spacing.py
    "even-circle": "test_spacing:test_the_untuned_circle_spreads_evenly_only_in_even_mode",
    "even-arc": "test_spacing:test_an_even_arc_covers_the_share_asked_with_equal_gaps",
    "even-influx": "test_spacing:test_the_ring_spreads_again_after_members_join_and_fail",
    "even-convoy": "test_spacing:test_the_even_convoy_escort_settles_evenly_on_the_straight",
    "even-holes": "test_spacing:"
    "test_holes_are_closed_in_even_mode_and_by_the_papers_field_once_perp_is_off",
    "skinny-line": "test_the_skinny_ellipse_holds_a_line_whose_offset_grows_with_gamma",
    "obstacle-pass": "test_obstacles:"
    "test_the_formation_passes_a_large_obstacle_and_its_centre_strays_then_returns",
    "surfaces-rings": "test_surfaces:test_two_rings_each_settle_evenly_with_their_own_robots",
    "surfaces-pair": "test_surfaces:test_two_ellipses_move_and_turn_with_the_centre",
    "even-surfaces": "test_surfaces:test_the_even_mode_spreads_each_surface_among_its_own_robots",
}


def test_every_builtin_scenario_has_a_claim_test() -> None:
    import importlib

    assert set(S.builtin_names()) == set(CLAIM_TESTS)
    for test_name in CLAIM_TESTS.values():
        module, _, name = test_name.rpartition(":")
        where = vars(importlib.import_module(module)) if module else globals()
        assert callable(where[name]), test_name


# -- Table II: ellipse and circle ------------------------------------------------------------


@pytest.mark.parametrize("name", ["tuned-ellipse", "tuned-circle"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_table2_ellipse_and_circle_settle_evenly(name: str, seed: int) -> None:
    """10 robots from random starts: all in the band by 45 s, no collisions, spread evenly,
    with dR_avoid re-chosen near the bound (29) (the printed values do not spread them).

    Measured (full 60 s runs, dt 0.05): time_to_band 13.0-29.5 s (ellipse) and 15.5-31.1 s
    (circle) for seeds 0-3; spacing_cv <= 0.034 (ellipse), <= 0.013 (circle), <= 0.064 over
    seeds 0-39; largest arc gap <= 1.06 x perimeter / n; min_separation >= 0.8 dR_avoid
    (>= 0.71 over seeds 0-39); front_fraction 0.5-0.6.
    """
    tr = run(name, seed, COMPILED)
    f = tr.formation
    assert tr.n_robots == 10
    assert tr.t[-1] >= 45.0
    assert np.all(M.band_fraction(tr)[tr.t >= 45.0] == 1.0), "not all 10 robots in band after 45 s"
    assert M.time_to_band(tr) <= 45.0
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    assert M.spacing_cv(tr) < 0.15
    gaps = M.gap_stats(tr)
    assert gaps["max"] < 1.5 * gaps["ideal"]
    assert gaps["min"] > 0.5 * gaps["ideal"]
    assert M.min_separation(tr) > 0.6 * float(f["dR_avoid"][-1])
    assert 0.3 <= M.front_fraction(tr) <= 0.7


@pytest.mark.xfail(
    strict=True,
    reason=(
        "tuned-ellipse misses 'all robots in the band by t = 45 s' for seeds 10, 15, 16, 20 "
        "(4 of seeds 0-39): time_to_band = 47.2, 55.8, 47.6, 54.7 s; the last robot out of "
        "the band creeps in slowly from just outside R_out = 26 m (elliptic r = 26.0-26.3 m "
        "at t = 45 s)"
    ),
)
def test_table2_ellipse_in_band_by_45_s_on_the_slow_seeds() -> None:
    late = {seed: M.time_to_band(run("tuned-ellipse", seed, COMPILED)) for seed in (10, 15, 16, 20)}
    assert all(t <= 45.0 for t in late.values()), late


# Table II's scenarios run the reading its numbers reproduce (the printed square root of (25),
# gamma as printed in (4)), on the NumPy reference (the compiled kernels refuse that root);
# swarmband's reading of the same parameters, for comparison, runs compiled.
BY_DISTANCE = ("formation.reading.avoid=distance", "formation.reading.gamma=ratio")


@pytest.mark.parametrize(
    ("name", "printed", "tuned", "cv_max"),
    [("paper-ellipse", 4.4, "tuned-ellipse", 0.15), ("paper-circle", 3.0, "tuned-circle", 0.02)],
)
def test_table2_as_printed_spreads_under_the_printed_root_not_by_distance(
    name: str, printed: float, tuned: str, cv_max: float
) -> None:
    """Table II's dR_avoid as printed (4.4 m, 3 m) spreads the robots with (25)'s printed
    square root (half strength at dR_avoid^2) and gamma as printed; read by distance, the
    same numbers leave them in the band but bunched up, which is why tuned-ellipse and
    tuned-circle re-choose dR_avoid near the bound (29) (10.5 m, 6.8 m).

    Measured (seeds 0-5, 60 s): the ellipse (24 m x 48 m) spacing_cv 0.039-0.118, in the band
    by 12.9-52.6 s, no collisions; the circle spacing_cv 0.001-0.004 with every robot in the
    band by 36-50 s on seeds 1-5 (seed 0: two stay outside, band fraction 0.8). By distance
    (ellipse, seeds 0-15): time_to_band 7.1-15.1 s, spacing_cv 0.50-1.46 (tuned-ellipse <=
    0.064).
    """
    for seed in (1, 2, 3):
        tr = run(name, seed)
        assert np.all(tr.formation["dR_avoid"] == printed)
        assert M.band_fraction_final(tr) == 1.0, seed
        assert M.collisions(tr) == 0
        assert M.spacing_cv(tr) <= cv_max, (seed, M.spacing_cv(tr))
        flat = run(name, seed, BY_DISTANCE + COMPILED)
        assert M.band_fraction_final(flat) == 1.0
        assert M.time_to_band(flat) <= 45.0
        assert M.collisions(flat) == 0
        cv = M.spacing_cv(flat)
        assert cv > 0.3, f"seed {seed}: spacing_cv {cv:.3f} - read by distance, it spreads?"
        assert cv > 5.0 * M.spacing_cv(run(tuned, seed, COMPILED))


def test_the_papers_names_run_the_printed_parameters() -> None:
    """One name, one formation: what ``swarmband params NAME`` shows (the paper's tables)
    is what ``swarmband run NAME`` runs, for every built-in name that has a table."""
    from swarmband.cli.resolve import known_names, resolve_after, resolve_formation
    from swarmband.formations import PRESETS

    keys = ("shape", "R_star", "gamma", "dR_in", "dR_out", "dR_avoid", "kappa", "epsilon")
    assert set(PRESETS) <= set(S.builtin_names())
    for name in known_names():
        shown, _, _ = resolve_formation(name)
        sc = S.load(name).scenario
        ran = sc.formation.formation()
        assert {k: getattr(shown, k) for k in keys} == {k: getattr(ran, k) for k in keys}, name
        after = resolve_after(name)
        if after is not None:  # Table III's second row is the scenario's stage
            stage = ran.replace(**sc.formation.stages[0].overrides())
            assert after[0].R_star == stage.R_star and after[1] == sc.formation.stages[0].n_robots
        if name in PRESETS and name != "paper-influx":  # the influx starts with 5 of its 10
            assert PRESETS[name].n_robots == sc.swarm.n_robots, name
    tuned = [n for n in S.builtin_names() if n.startswith("tuned-")]
    assert tuned and all(n not in PRESETS for n in tuned)


# -- Table II: arc ----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 3])
def test_table2_arc_gathers_at_the_front_dR_avoid_apart(seed: int) -> None:
    """R* = 100 m: the robots gather at the front, evenly apart, N_perp is switched off once
    they are equally dispersed (Section V-A's rule), and they spread over about half the
    circle (Section IV-B) with (25)'s printed square root; read by distance, they stay
    about dR_avoid apart over a tenth of it.

    Measured (seeds 0-3, 8, dt 0.1): N_perp off at 132-168 s; front_fraction 0.9-1,
    band_fraction_final 1, arc gaps between neighbours 5.0-6.4 dR_avoid (dR_avoid = 6 m, half
    strength at 36 m), 0.44-0.46 of the circle covered; by distance (seeds 0-2, 4-7, 9-11):
    gaps 1.05-1.22 dR_avoid.
    """
    tr = run("paper-arc", seed, FAST)
    dR = float(tr.formation["dR_avoid"][-1])
    assert sum("N_perp switched off" in line for line in tr.meta["log"]) == 1
    assert M.front_fraction(tr) >= 0.9
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    gaps = arc_gaps_without_largest(tr)
    assert gaps.size == tr.n_robots - 1
    assert np.all(gaps >= 4.5 * dR) and np.all(gaps <= 7.0 * dR), gaps / dR
    covered = gaps.sum() / M.gap_stats(tr)["perimeter"]
    assert 0.4 <= covered <= 0.5, covered  # "about half" of it


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_table2_arc_read_by_distance_gathers_dR_avoid_apart(seed: int) -> None:
    """The same arc read by distance: neighbours about dR_avoid apart, a tenth of the circle.

    Measured (seeds 0-3, 8, dt 0.1): N_perp off by the rule at 181-354 s, front_fraction 1,
    band_fraction_final 1, arc gaps 1.26-1.65 dR_avoid, 0.12-0.13 of the circle covered (with
    N_perp kept on, seeds 0-2, 4-7, 9-11: 1.05-1.22 dR_avoid, time_to_band 42-48 s).
    """
    tr = run("paper-arc", seed, FAST + BY_DISTANCE + COMPILED)
    dR = float(tr.formation["dR_avoid"][-1])
    assert M.front_fraction(tr) == 1.0 and M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    gaps = arc_gaps_without_largest(tr)
    assert np.all(gaps >= 0.8 * dR) and np.all(gaps <= 2.0 * dR), gaps / dR
    # the robots form one arc: the empty gap is most of the circle
    assert np.sort(M.final_arc_spacing(tr))[-1] > 0.8 * M.gap_stats(tr)["perimeter"]


def test_table2_arc_gathered_by_the_end_on_the_slow_seeds() -> None:
    for seed in (8,):
        tr = run("paper-arc", seed, FAST)
        gaps = arc_gaps_without_largest(tr)
        assert np.all(gaps <= 7.0 * float(tr.formation["dR_avoid"][-1])), (seed, gaps)
    for seed in (3, 8):
        tr = run("paper-arc", seed, FAST + BY_DISTANCE + COMPILED)
        gaps = arc_gaps_without_largest(tr)
        assert np.all(gaps <= 2.0 * float(tr.formation["dR_avoid"][-1])), (seed, gaps)


# -- Table III: influx and failure ---------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "timeout", "period"),
    [((), 3.0, 0.5), (("comms.timeout=6",), 6.0, 0.5)],
    ids=["timeout3", "timeout6"],
)
def test_table3_influx_and_failure_switch_R_star(
    overrides: tuple[str, ...], timeout: float, period: float
) -> None:
    """5 robots; 5 join at 60 s and R* grows 12 -> 24; they fail at 160 s and the others,
    after the communication timeout, return to R* = 12.

    Measured (seeds 0-3, dt 0.05 and 0.1, record step 0.2 s): R* = 24 from t = 60.0 s,
    R* = 12 again from 162.6 s (timeout 3 s; 165.6 s with timeout 6 s): the last broadcast
    heard at 159.5 s plus the timeout, at the next record. Band fraction 1 in every phase.
    """
    tr = run("paper-influx", 0, FAST + overrides)
    t, f = tr.t, tr.formation
    rec = float(t[1] - t[0])
    R = f["R_star"]
    switches = np.flatnonzero(np.diff(R) != 0) + 1
    assert len(switches) == 2, [(t[k], R[k]) for k in switches]
    up, down = switches
    assert R[up] == 24.0 and R[down] == 12.0
    assert abs(t[up] - 60.0) <= rec + 1e-9
    # not before the timeout has run out since the last broadcast, nor much after
    assert 160.0 + timeout - period - 1e-9 <= t[down] <= 160.0 + timeout + period + rec + 1e-9
    assert np.all(R[:up] == 12.0) and R[-1] == 12.0
    # who takes part
    n_active = tr.active.sum(axis=1)
    assert np.all(n_active[t < 60.0 - 1e-9] == 5)
    assert np.all(n_active[(t >= 60.0) & (t < 160.0 - 1e-9)] == 10)
    assert np.all(n_active[t >= 160.0] == 5)
    assert np.all(~tr.active[t >= 160.0][:, 5:])
    # in formation before the join, with R* = 24 before the failure, and at the end
    bf = M.band_fraction(tr)
    for a, b in ((45.0, 60.0), (140.0, 160.0), (200.0, 240.1)):
        sel = (t >= a) & (t < b)
        assert bf[sel].min() >= 0.95, (a, b, bf[sel].min())
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    # the centre moved (waypoints at 0.5 m/s) and the swarm went with it
    c0 = np.array([f["xc"][0], f["yc"][0]])
    c1 = np.array([f["xc"][-1], f["yc"][-1]])
    assert np.hypot(*(c1 - c0)) > 100.0


# -- Section V-C: convoy --------------------------------------------------------------------


def test_convoy_ellipse_becomes_circular_in_the_turn() -> None:
    """40 robots around a 3-vehicle convoy; the enclosing ellipse comes from the convoy and
    becomes circular as it bunches up in the turn (Fig. 15). With (28) as printed the robots
    trail the convoy, bunched behind it; with swarmband's centre-velocity term (the remedy of
    Section VI-C) they hold the band around it.

    Measured (seed 0, full 560 s at dt 0.1): gamma = 0.556 on both straights, > 0.85 for
    t in [303, 315] s, max 0.889-0.916 with the middle vehicle at the corner (R* 27 -> 18 m);
    vehicles within 0.48 (R* - dR_in) of the centre. (28) alone: band_fraction_final 0.35,
    0.41 on average after 100 s, the robots' mean formation-frame x from t = 400 s -28 m (behind
    the centre), no collisions. With the term: band_fraction_final 1, mean x 0.02 m, robots
    >= 8.5 m from the vehicles after 5 s (>= 3.19 m at t = 0, seeds 0 and 3).
    """
    tr = run("paper-convoy", 0, COMPILED)
    assert not S.load("paper-convoy").scenario.center.feedforward  # (28) as printed
    held = run("paper-convoy", 0, (*COMPILED, "center.feedforward=true"))
    behind = tr.formation_frame()[tr.t >= 400.0, :, 0].mean()
    assert M.band_fraction_final(tr) < 0.6 and behind < -10.0, (M.band_fraction_final(tr), behind)
    assert M.collisions(tr) == 0
    assert np.array_equal(held.formation["gamma"], tr.formation["gamma"])  # the convoy's ellipse
    t, f, veh = tr.t, tr.formation, tr.obstacles
    assert tr.n_robots == 40 and veh.shape[1] == 3
    g = f["gamma"]
    assert g[(t >= 30.0) & (t <= 240.0)].max() < 0.65, "ellipse not elongated on the straight"
    assert g[t >= 440.0].max() < 0.65, "ellipse not elongated again after the turn"
    k = int(np.argmax(g))
    assert g[k] > 0.85
    corner = np.array([260.0, 0.0])
    assert np.hypot(*(veh[k, 1] - corner)) < 30.0, "gamma peaks away from the turn"
    assert f["R_star"][k] < 0.8 * np.median(f["R_star"])
    # the ellipse encloses the convoy, inside the band's inner edge
    c = np.stack([f["xc"], f["yc"]], axis=-1)[:, None, :]
    r = elliptic_distance(to_formation_frame(veh, c, f["phi"][:, None]), g[:, None])
    assert np.all(r < (f["R_star"] - f["dR_in"])[:, None])
    assert M.band_fraction_final(held) >= 0.95
    assert M.collisions(held) == 0
    assert abs(held.formation_frame()[held.t >= 400.0, :, 0].mean()) < 2.0
    d = np.hypot(*(held.pos[:, :, None, :] - veh[:, None, :, :]).transpose(3, 0, 1, 2))
    assert d[t >= 5.0].min() > 1.5 + 0.3, "a robot drove into a convoy vehicle"


@pytest.mark.parametrize("name", S.builtin_names())
def test_robots_do_not_start_in_a_collision(name: str) -> None:
    """Random starts never put two robots (or a robot and a convoy vehicle) in contact.

    Uniform starts without a minimum distance did: paper-convoy seed 3 began with two robots
    0.55 m apart (collisions = 1 at t = 0), seeds 0, 1, 6 with a robot 0.56-1.74 m from a
    convoy vehicle (radius 1.5 m + 0.3 m).
    """
    from scipy.spatial.distance import pdist

    loaded = S.load(name)
    sc = loaded.scenario
    if sc.init.positions is not None:
        pytest.skip(f"{name} gives its starting positions")
    bad = []
    for seed in range(20):
        spec = S.build(sc, loaded.source, loaded.base_dir, seed=seed)
        p = spec.swarm.init_pos
        d_robots = float(pdist(p).min())
        d_vehicles = math.inf
        reach = math.inf
        if spec.convoy is not None and sc.convoy is not None:
            v0 = spec.convoy.positions(np.zeros(1))[0][0]
            d_vehicles = float(np.hypot(*(p[:, None, :] - v0[None, :, :]).transpose(2, 0, 1)).min())
            reach = sc.convoy.vehicle_radius + sc.swarm.vehicle_radius
        if d_robots < 2 * sc.swarm.vehicle_radius or d_vehicles < reach:
            bad.append((seed, round(d_robots, 2), round(d_vehicles, 2)))
    assert not bad, "(seed, closest robots, closest robot to a vehicle)"


# -- Table IV: field ellipse and line -------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_table4_field_ellipse_holds_band_and_spacing(seed: int) -> None:
    """4 Ackermann UGVs with noisy GPS (sigma 1 m, 5 % loss) hold a 7 m circle around a
    centre that moves as a function of time, staying dR_avoid apart; with (28) as printed
    they trail the centre (Section VI's observation 1), with the centre-velocity term (its
    remedy, VI-C) they keep up.

    dt not coarsened: dt = 0.1 lowers the separation (seed 0: 4.64 m against 5.78 m). The
    first 240 s of the 420 s. (28) alone (seeds 0, 1): band_fraction_final 1, at least 3 of
    the 4 in the band after 60 s, separation after 60 s >= 0.967 dR_avoid, center_lag 8.1,
    7.7 m (R* = 7 m). With the term: time_to_band 11.0, 11.8 s, band fraction 1 after 60 s,
    separation after 60 s >= 1.69 dR_avoid, centre 75 m away, center_lag 0.19-0.30 R*.
    """
    tr = run("field-ellipse", seed, ("sim.duration=240",))
    f = tr.formation
    dR, R = float(f["dR_avoid"][-1]), float(f["R_star"][-1])
    assert M.band_fraction_final(tr) == 1.0
    assert np.all(M.band_fraction(tr)[tr.t >= 60.0] >= 0.75)
    assert M.min_separation(tr) >= 0.9 * dR
    assert np.nanmin(M.separation_per_step(tr)[tr.t >= 60.0]) >= 0.9 * dR
    assert M.collisions(tr) == 0
    moved = np.hypot(f["xc"][-1] - f["xc"][0], f["yc"][-1] - f["yc"][0])
    assert moved > 50.0
    assert M.center_lag(tr) > 0.8 * R  # trailing the centre
    held = run("field-ellipse", seed, ("sim.duration=240", "center.feedforward=true"))
    assert M.band_fraction_final(held) == 1.0 and M.time_to_band(held) < 60.0
    assert np.nanmin(M.separation_per_step(held)[held.t >= 60.0]) >= 0.9 * dR
    assert M.collisions(held) == 0
    assert M.center_lag(held) < 0.5 * R


def test_table4_field_ellipse_spacing_through_the_start_of_motion() -> None:
    tr = run("field-ellipse", 5, ("sim.duration=100",))
    assert M.min_separation(tr) >= 0.9 * float(tr.formation["dR_avoid"][-1])


@pytest.mark.parametrize(("seed", "overrides"), [(0, ()), (1, FAST)], ids=["0", "1-dt0.1"])
def test_table4_field_line_ends_about_10_m_apart_in_a_line(
    seed: int, overrides: tuple[str, ...]
) -> None:
    """3 UGVs, leader-follower: they end up about 10 m apart in a line (Fig. 18).

    Measured (seeds 0-5, last 60 s): mean distance 0-1 9.39-9.78 m, 1-2 10.03-10.20 m, each
    within 6.87-11.71 m; angle between the links 0->1 and 1->2 <= 21.4 deg (mean 5-7.4 deg,
    5.8-16.5 deg at the end); links along the direction of travel (cos >= 0.96). At dt 0.1
    (seeds 0-2) the same: means 9.47-9.77 and 10.13-10.20 m, angle <= 16.8 deg.
    """
    tr = run("field-line", seed, overrides)
    last = tr.t >= tr.t[-1] - 60.0
    D = M.member_distances(tr, [0, 1, 2])[last]
    for a, b in ((0, 1), (1, 2)):
        assert 8.0 <= D[:, a, b].mean() <= 12.0, (a, b, D[:, a, b].mean())
        assert np.all((D[:, a, b] >= 6.0) & (D[:, a, b] <= 13.0))
    P = tr.pos[last]
    link01, link12 = P[:, 0] - P[:, 1], P[:, 1] - P[:, 2]

    def angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        cos = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
        return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), dtype=np.float64)

    bend = angle(link01, link12)
    assert bend[-1] < 30.0 and bend.mean() < 15.0, (bend[-1], bend.mean())
    phi = tr.formation["phi"][last]
    travel = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    assert np.all(angle(link01, travel) < 30.0) and np.all(angle(link12, travel) < 30.0)
    assert M.collisions(tr) == 0


# -- golden metrics and determinism --------------------------------------------------------

# tuned-ellipse, seed 0, the full scenario (60 s, dt 0.05), as measured; the tolerances catch a
# change of behaviour but not the last digits of floating point.
GOLDEN_TUNED_ELLIPSE_SEED0 = {
    "band_fraction_final": (1.0, 0.0),
    "time_to_band": (26.0, 2.0),
    "min_separation": (10.4525, 0.3),
    "min_separation_all": (6.0797, 0.3),
    "collisions": (0, 0),
    "spacing_cv": (0.0286, 0.015),
    "front_fraction": (0.6, 0.0),
    "center_lag": (0.5621, 0.15),
    "time_to_band_all": (26.0, 2.0),
    "arc_gap_ratio": (1.0775, 0.05),
    "arc_coverage": (0.8938, 0.01),
    "respread_time": (0.0, 0.0),  # nobody joins or fails
}


def test_golden_metrics_tuned_ellipse_seed0() -> None:
    m = M.all_metrics(run("tuned-ellipse", 0))
    assert set(m) == set(GOLDEN_TUNED_ELLIPSE_SEED0)
    for key, (value, tol) in GOLDEN_TUNED_ELLIPSE_SEED0.items():
        assert math.isclose(m[key], value, rel_tol=0.0, abs_tol=tol + 1e-9), (key, m[key], value)


@pytest.mark.parametrize(
    ("name", "overrides"),
    [("paper-ellipse", ("sim.duration=20",)), ("field-ellipse", ("sim.duration=40",))],
)
def test_same_seed_same_trajectory_bit_for_bit(name: str, overrides: tuple[str, ...]) -> None:
    """field-ellipse has GPS noise (1 m), 5 % packet loss and latency: all drawn from the
    run's seeded generators, never the global random state."""
    a = simulate(name, 0, overrides)
    np.random.seed(12345)  # noqa: NPY002 - the global state must play no part
    np.random.random(100)  # noqa: NPY002
    b = simulate(name, 0, overrides)
    assert np.array_equal(a.pos, b.pos)
    assert np.array_equal(a.heading, b.heading) and np.array_equal(a.speed, b.speed)
    assert np.array_equal(a.active, b.active)
    for k in sim.FORMATION_COLUMNS:
        assert np.array_equal(a.formation[k], b.formation[k])
    c = simulate(name, 1, overrides)
    assert c.pos.shape == a.pos.shape
    assert not np.array_equal(a.pos, c.pos)
    assert a.meta["seed"] == 0 and c.meta["seed"] == 1


def test_comms_noise_takes_effect_reproducibly() -> None:
    """The same start with and without GPS noise / losses: the noise changes the run, and
    the noisy run repeats exactly."""
    base = (
        "sim.duration=20",
        "init.positions=[[-10.0, 0.0], [10.0, 0.0], [0.0, -10.0], [0.0, 10.0]]",
    )
    quiet = (*base, "comms.gps_sigma=0.0", "comms.loss=0.0")
    a, b = simulate("field-ellipse", 0, base), simulate("field-ellipse", 0, quiet)
    assert np.array_equal(a.pos[0], b.pos[0])
    assert not np.array_equal(a.pos, b.pos), "gps_sigma / loss have no effect"
    c = simulate("field-ellipse", 0, base)
    assert np.array_equal(a.pos, c.pos)


# -- Section IV-C: the skinny-ellipse line ------------------------------------------------


@pytest.mark.parametrize("gamma", [0.02, 0.3])
def test_the_skinny_ellipse_holds_a_line_whose_offset_grows_with_gamma(gamma: float) -> None:
    """(30), Fig. 9: "if the gamma parameter is chosen to be small, the swarm members will
    have a zigzag pattern ...; if chosen to be large, an offset line pattern". Measured
    (seeds 0, 1, unicycles and cars alike): the robots settle in a staggered line along the
    major axis, alternating sides (sign changes between neighbours 0.71-1.0), at
    |y| = 0.65 B from the axis: 0.26 m for gamma 0.02 (a zigzag about the path), 3.7-4.4 m
    for gamma 0.3 (two offset rows). Overshoot in time, the zigzag of Section IV-C, in one
    robot only and small (gamma 0.02, seeds 0-4, unicycles: one robot crosses the path
    about twice a second in the last 100 s, 0.05-0.06 m to either side; the other seven
    never, a side counted beyond 0.1 B)."""
    tr = simulate("skinny-line", 0, (f"formation.gamma={gamma}",))
    B = gamma * 20.0
    pf = tr.formation_frame()
    x, y = pf[-1, :, 0], pf[-1, :, 1]
    assert 0.4 * B <= np.abs(y).mean() <= 0.9 * B
    ys = y[np.argsort(x)]
    assert np.mean(np.sign(ys[1:]) != np.sign(ys[:-1])) >= 0.7  # staggered, side to side
    assert np.ptp(x) > 30.0  # along the major axis (2 R* = 40 m)
    assert M.collisions(tr) == 0
    if gamma == 0.02:
        since = tr.t[-1] - 100.0
        crossings = M.path_crossings(tr, since, 0.1 * B)
        (swinging,) = np.flatnonzero(crossings)  # one robot only
        assert crossings[swinging] >= 100, crossings
        assert np.abs(pf[tr.t >= since, swinging, 1]).max() < 0.25 * B
