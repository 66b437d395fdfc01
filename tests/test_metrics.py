"""Metrics on hand-built trajectories whose answers are known."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from swarmband.fields import ellipse_perimeter, ellipse_perimeter_exact, to_world_frame
from swarmband.metrics import (
    METRIC_NAMES,
    all_metrics,
    arc_spacing,
    band_fraction,
    band_fraction_final,
    center_lag,
    center_offset,
    collisions,
    contact_events,
    ellipse_arc_length,
    final_arc_spacing,
    front_fraction,
    gap_stats,
    member_distances,
    min_separation,
    min_separation_all,
    separation_per_step,
    spacing_cv,
    time_to_band,
)
from swarmband.sim.trajectory import Trajectory

R_STAR = 24.0
GAMMA = 0.5


def make_traj(
    pos: np.ndarray,
    *,
    active: np.ndarray | None = None,
    t: np.ndarray | None = None,
    R_star: float = R_STAR,
    gamma: float = GAMMA,
    dR_in: float = 2.0,
    dR_out: float = 2.0,
    phi: float | np.ndarray = 0.0,
    xc: float | np.ndarray = 0.0,
    yc: float | np.ndarray = 0.0,
    radius: float | np.ndarray = 0.3,
) -> Trajectory:
    pos = np.asarray(pos, dtype=np.float64)
    if pos.ndim == 2:
        pos = pos[None]
    T, n, _ = pos.shape
    full = lambda v: np.broadcast_to(np.asarray(v, dtype=np.float64), (T,)).copy()  # noqa: E731
    act = np.ones((T, n), dtype=bool) if active is None else np.asarray(active, dtype=bool)
    formation = {
        "xc": full(xc),
        "yc": full(yc),
        "phi": full(phi),
        "R_star": full(R_star),
        "gamma": full(gamma),
        "dR_in": full(dR_in),
        "dR_out": full(dR_out),
        "dR_avoid": full(4.4),
        "n_active": act.sum(axis=1).astype(np.float64),
    }
    return Trajectory(
        t=np.arange(T, dtype=np.float64) * 0.5 if t is None else np.asarray(t, dtype=np.float64),
        pos=pos,
        heading=np.zeros((T, n)),
        speed=np.zeros((T, n)),
        active=act,
        formation=formation,
        vehicle_radius=np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy(),
    )


def sampled_arc(a: float, b: float, m: int = 400_001) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: cumulative polyline length of a finely sampled ellipse."""
    th = np.linspace(0.0, 2.0 * np.pi, m)
    x, y = a * np.cos(th), b * np.sin(th)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    return th, s


def even_on_ellipse(
    n: int, a: float = R_STAR, b: float = GAMMA * R_STAR, offset: float = 0.3
) -> np.ndarray:
    """n points at equal arc length along the ellipse (reference arc length, not ellipeinc)."""
    th, s = sampled_arc(a, b)
    targets = (np.arange(n) + offset) / n * s[-1]
    tt = np.interp(targets, s, th)
    return np.stack([a * np.cos(tt), b * np.sin(tt)], axis=-1)


# --- arc length ------------------------------------------------------------------------------


@pytest.mark.parametrize(("a", "b"), [(24.0, 12.0), (10.0, 10.0), (5.0, 20.0), (100.0, 3.0)])
def test_ellipse_arc_length_matches_sampled_length(a: float, b: float) -> None:
    th, s = sampled_arc(a, b)
    probe = np.linspace(0.0, 2.0 * np.pi, 37)
    ref = np.interp(probe, th, s)
    got = ellipse_arc_length(probe, a, b)
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6 * a)
    assert np.all(np.diff(got) > 0)


def test_even_ellipse_has_zero_cv_and_full_band() -> None:
    n = 12
    traj = make_traj(even_on_ellipse(n))
    assert spacing_cv(traj) < 1e-5
    gaps = final_arc_spacing(traj)
    assert gaps.shape == (n,)
    P = ellipse_perimeter(R_STAR, GAMMA * R_STAR)
    np.testing.assert_allclose(gaps, P / n, rtol=2e-3)
    assert gaps.sum() == pytest.approx(ellipse_perimeter_exact(R_STAR, GAMMA * R_STAR))
    assert band_fraction_final(traj) == 1.0
    np.testing.assert_array_equal(band_fraction(traj), [1.0])
    st = gap_stats(traj)
    assert st["n"] == n
    assert st["ideal"] == pytest.approx(P / n, rel=2e-3)
    assert st["cv"] == pytest.approx(spacing_cv(traj))


def test_equal_angles_are_not_equal_arcs() -> None:
    # Equal elliptic angles on a 2:1 ellipse give unequal arc gaps: the metric must use arc
    # length. Compare the gaps with the sampled reference.
    n = 8
    th = np.arange(n) * 2.0 * np.pi / n
    pos = np.stack([R_STAR * np.cos(th), GAMMA * R_STAR * np.sin(th)], axis=-1)
    traj = make_traj(pos)
    ths, s = sampled_arc(R_STAR, GAMMA * R_STAR)
    ref = np.diff(np.interp(np.append(th, 2.0 * np.pi), ths, s))
    np.testing.assert_allclose(final_arc_spacing(traj), ref, rtol=1e-5)
    ref_cv = ref.std() / ref.mean()
    assert ref_cv > 0.1
    assert spacing_cv(traj) == pytest.approx(ref_cv, rel=1e-4)


def test_projection_by_elliptic_angle_ignores_radius_and_order() -> None:
    n = 10
    on = even_on_ellipse(n)
    rng = np.random.default_rng(3)
    scale = rng.uniform(0.6, 1.4, size=(n, 1))  # radial moves keep the elliptic angle
    perm = rng.permutation(n)
    traj = make_traj((on * scale)[perm])
    assert spacing_cv(traj) < 1e-5


def test_spacing_in_formation_frame_of_moved_rotated_formation() -> None:
    n = 9
    phi, c = 1.1, np.array([40.0, -7.0])
    world = to_world_frame(even_on_ellipse(n), phi) + c
    traj = make_traj(world, phi=phi, xc=c[0], yc=c[1])
    assert spacing_cv(traj) < 1e-5
    assert band_fraction_final(traj) == 1.0
    # The same points judged in an unrotated frame are neither even nor in the band.
    wrong = make_traj(world, phi=0.0, xc=c[0], yc=c[1])
    assert spacing_cv(wrong) > 0.05
    assert band_fraction_final(wrong) < 1.0


def test_bunched_robots_have_large_cv() -> None:
    n = 10
    pos = np.tile([[R_STAR, 0.0]], (n, 1)) + np.linspace(0, 1e-9, n)[:, None] * [0, 1]
    traj = make_traj(pos)
    assert spacing_cv(traj) == pytest.approx(math.sqrt(n - 1), rel=1e-6)
    gaps = final_arc_spacing(traj)
    assert gaps.max() == pytest.approx(ellipse_perimeter(R_STAR, GAMMA * R_STAR), rel=2e-3)
    # Half bunched is worse than even, better than all bunched.
    half = make_traj(np.concatenate([even_on_ellipse(n // 2), pos[: n // 2]]))
    assert 0.3 < spacing_cv(half) < math.sqrt(n - 1)


def test_spacing_needs_two_active_robots_and_ignores_inactive() -> None:
    assert math.isnan(spacing_cv(make_traj(np.array([[R_STAR, 0.0]]))))
    pos = np.concatenate([even_on_ellipse(6), [[R_STAR, 0.0]]])  # 7th robot breaks evenness
    act = np.array([[True] * 6 + [False]])
    assert spacing_cv(make_traj(pos, active=act)) < 1e-5
    assert spacing_cv(make_traj(pos)) > 0.1
    one = np.array([[True] + [False] * 6])
    assert math.isnan(spacing_cv(make_traj(pos, active=one)))
    assert arc_spacing(make_traj(pos, active=one)).size == 0


# --- band ------------------------------------------------------------------------------------


def test_robot_leaving_band_at_end_lowers_final_fraction() -> None:
    n = 10
    p0 = even_on_ellipse(n)
    p1 = p0.copy()
    p1[3] *= (R_STAR + 2.5) / R_STAR  # r = 26.5 > R_out = 26
    traj = make_traj(np.stack([p0, p0, p1]))
    assert band_fraction_final(traj) == pytest.approx(0.9)
    np.testing.assert_allclose(band_fraction(traj), [1.0, 1.0, 0.9])
    # On the band's edges counts as in the band.
    edge = p0.copy()
    edge[0] = [R_STAR + 2.0, 0.0]
    edge[1] = [0.0, GAMMA * (R_STAR - 2.0)]
    assert band_fraction_final(make_traj(edge)) == 1.0
    # An inactive robot out of the band does not count.
    act = np.ones((3, n), dtype=bool)
    act[2, 3] = False
    assert band_fraction_final(make_traj(np.stack([p0, p0, p1]), active=act)) == 1.0
    # An inactive robot in the band does not count either, at any step.
    two = np.array([[[R_STAR, 0.0], [3.0 * R_STAR, 0.0]]] * 2)
    act2 = np.array([[False, True], [False, True]])
    np.testing.assert_array_equal(band_fraction(make_traj(two, active=act2)), [0.0, 0.0])
    assert band_fraction_final(make_traj(two, active=act2)) == 0.0
    assert math.isnan(time_to_band(make_traj(two, active=act2)))


def constructed_approach(n: int = 20, T: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Robot i starts at r = 2 R* and jumps onto the ellipse at step i + 1; [T, n, 2]."""
    on = even_on_ellipse(n)
    pos = np.repeat(2.0 * on[None], T, axis=0)
    for i in range(n):
        pos[i + 1 :, i] = on[i]
    t = 0.1 * np.arange(T)
    return pos, t


def test_time_to_band_constructed_approach() -> None:
    pos, t = constructed_approach()
    traj = make_traj(pos, t=t)
    # 19 of 20 (= 95 %) are in from step 19 on (robot 18 enters at step 19).
    assert time_to_band(traj) == pytest.approx(t[19])
    assert time_to_band(traj, threshold=1.0) == pytest.approx(t[20])
    assert time_to_band(traj, threshold=0.5) == pytest.approx(t[10])
    # Leaving and coming back: the time is after the return.
    pos2 = pos.copy()
    pos2[24:26, :3] *= 2.0  # three robots out at steps 24, 25
    assert time_to_band(make_traj(pos2, t=t)) == pytest.approx(t[26])
    # Out at the end: never.
    pos3 = pos.copy()
    pos3[-1, :2] *= 2.0
    assert math.isnan(time_to_band(make_traj(pos3, t=t)))
    # Settled from the start.
    assert time_to_band(make_traj(pos[-5:], t=t[-5:])) == pytest.approx(t[-5])


def test_time_to_band_counts_active_robots_only() -> None:
    pos, t = constructed_approach()
    act = np.ones(pos.shape[:2], dtype=bool)
    act[:, 15:] = False  # robots 15..19 never active: 15 robots, all in from step 15
    assert time_to_band(make_traj(pos, t=t, active=act), threshold=1.0) == pytest.approx(t[15])


# --- separation and collisions ---------------------------------------------------------------


def test_min_separation_after_time_to_band_vs_whole_run() -> None:
    pos, t = constructed_approach()
    traj_ref = make_traj(pos, t=t)
    settled_min = min_separation_all(make_traj(pos[19:], t=t[19:]))
    # Before settling, robots 0 and 1 (already in band) pass 0.5 m apart at step 5.
    pos[5, 1] = pos[5, 0] + [0.3, 0.4]
    traj = make_traj(pos, t=t)
    assert min_separation_all(traj) == pytest.approx(0.5)
    assert min_separation(traj) == pytest.approx(settled_min)
    assert min_separation(traj) == min_separation(traj_ref)
    assert settled_min > 3.0
    # Never in the band: NaN; the whole-run minimum still exists.
    far = make_traj(pos * 3.0, t=t)
    assert math.isnan(min_separation(far))
    assert min_separation_all(far) == pytest.approx(1.5)


def test_separation_ignores_inactive_robots() -> None:
    pos = np.array([[[0.0, 0.0], [0.1, 0.0], [5.0, 0.0]]] * 2)
    act = np.array([[True, False, True], [True, False, True]])
    traj = make_traj(pos, active=act)
    np.testing.assert_allclose(separation_per_step(traj), [5.0, 5.0])
    act[:, 2] = False
    assert np.isnan(separation_per_step(make_traj(pos, active=act))).all()
    assert math.isnan(min_separation_all(make_traj(pos, active=act)))


def pair_track(gaps: list[float]) -> np.ndarray:
    """Robot 0 at the origin, robot 1 at distance gaps[k] on x, robot 2 far away."""
    T = len(gaps)
    pos = np.zeros((T, 3, 2))
    pos[:, 1, 0] = gaps
    pos[:, 2] = [50.0, 50.0]
    return pos


def test_collisions_count_contacts_not_steps() -> None:
    # rho = 0.3 each: contact when d < 0.6.
    one_long = pair_track([1.0, 0.5, 0.4, 0.2, 0.5, 0.59, 1.0, 1.0])
    assert collisions(make_traj(one_long)) == 1
    two = pair_track([1.0, 0.5, 0.4, 1.0, 1.0, 0.3, 0.3, 1.0])
    assert collisions(make_traj(two)) == 2
    ev = contact_events(make_traj(two))
    assert [(e.i, e.j, e.start, e.stop) for e in ev] == [(0, 1, 1, 2), (0, 1, 5, 6)]
    assert ev[0].min_distance == pytest.approx(0.4)
    # Touching exactly the radii sum is not a contact; open at the end still counts.
    assert collisions(make_traj(pair_track([0.6, 0.6, 0.6]))) == 0
    assert collisions(make_traj(pair_track([1.0, 1.0, 0.1]))) == 1


def test_collisions_ignore_inactive_robots_and_use_each_radius() -> None:
    pos = pair_track([0.2] * 6)
    act = np.ones((6, 3), dtype=bool)
    act[:, 1] = False
    assert collisions(make_traj(pos, active=act)) == 0
    # Inactive in the middle splits one contact into two.
    act[:, 1] = True
    act[3, 1] = False
    assert collisions(make_traj(pos, active=act)) == 2
    # Heterogeneous radii: 0.1 + 0.5 = 0.6 > 0.55 is a contact; 0.1 + 0.3 = 0.4 is not.
    pos = pair_track([0.55])
    assert collisions(make_traj(pos, radius=np.array([0.1, 0.5, 0.3]))) == 1
    assert collisions(make_traj(pos, radius=np.array([0.1, 0.3, 0.3]))) == 0


def test_pairwise_matches_brute_force() -> None:
    rng = np.random.default_rng(7)
    T, n = 40, 25
    pos = rng.uniform(-5, 5, size=(T, n, 2))
    act = rng.random((T, n)) > 0.2
    traj = make_traj(pos, active=act, radius=0.4)
    ref_min = np.array([pdist(pos[k][act[k]]).min() for k in range(T)])
    ref_contact = np.zeros((T, n, n), dtype=bool)
    for k in range(T):
        d = np.hypot(*(pos[k][:, None] - pos[k][None]).transpose(2, 0, 1))
        ref_contact[k] = np.triu(d < 0.8, 1) & act[k][:, None] & act[k][None]
    prev = np.concatenate([np.zeros((1, n, n), dtype=bool), ref_contact[:-1]])
    ref_count = int((ref_contact & ~prev).sum())
    assert ref_count > 5
    np.testing.assert_allclose(separation_per_step(traj), ref_min)
    assert collisions(traj) == ref_count
    assert all_metrics(traj)["collisions"] == ref_count
    assert all_metrics(traj)["min_separation_all"] == pytest.approx(ref_min.min())
    ev = contact_events(traj)
    assert len(ev) == ref_count
    for e in ev:
        assert ref_contact[e.start : e.stop + 1, e.i, e.j].all()
        assert e.start == 0 or not ref_contact[e.start - 1, e.i, e.j]
        assert e.stop == T - 1 or not ref_contact[e.stop + 1, e.i, e.j]


def test_member_distances_line_of_three() -> None:
    T = 4
    pos = np.zeros((T, 3, 2))
    pos[:, 1, 0] = 10.0
    pos[:, 2, 0] = 20.0
    act = np.ones((T, 3), dtype=bool)
    act[0, 2] = False
    d = member_distances(make_traj(pos, active=act))
    assert d.shape == (T, 3, 3)
    np.testing.assert_allclose(d[1:, 0, 1], 10.0)
    np.testing.assert_allclose(d[1:, 0, 2], 20.0)
    np.testing.assert_allclose(d[1:, 2, 1], 10.0)
    assert np.isnan(d[0, 0, 2]) and np.isnan(d[0, 2, 2])
    sub = member_distances(make_traj(pos), members=[2, 0])
    assert sub.shape == (T, 2, 2)
    np.testing.assert_allclose(sub[:, 0, 1], 20.0)


# --- front fraction and centre lag -----------------------------------------------------------


def test_front_fraction_uses_formation_frame() -> None:
    # Heading pi/2: the formation's +x is the world's +y.
    pos = np.array([[-1.0, 5.0], [-3.0, 2.0], [4.0, 0.5], [6.0, -1.0]])
    rotated = make_traj(pos, phi=np.pi / 2)
    assert front_fraction(rotated) == pytest.approx(0.75)
    assert front_fraction(make_traj(pos, phi=0.0)) == pytest.approx(0.5)
    # Moved centre: in front of (0, 3) along +y are only the first robot.
    assert front_fraction(make_traj(pos, phi=np.pi / 2, yc=3.0)) == pytest.approx(0.25)
    act = np.array([[True, False, False, True]])
    assert front_fraction(make_traj(pos, phi=np.pi / 2, active=act)) == pytest.approx(0.5)
    # An arc on the front half of a large circle gives 1.
    th = np.linspace(-1.2, 1.2, 7)
    arc = 100.0 * np.stack([np.cos(th), np.sin(th)], axis=-1)
    assert front_fraction(make_traj(arc, R_star=100.0, gamma=1.0)) == 1.0


OFFSET = np.array([3.0, 4.0])  # |OFFSET| = 5


def test_center_lag_known_offset() -> None:
    n, T = 8, 12
    th = np.arange(n) * 2.0 * np.pi / n
    ring = R_STAR * np.stack([np.cos(th), np.sin(th)], axis=-1)
    pos = np.repeat((ring + OFFSET)[None], T, axis=0)
    pos[:4] = ring * 3.0 + [30.0, 0.0]  # far off and out of the band for the first 4 steps
    traj = make_traj(pos, gamma=1.0, dR_in=6.0, dR_out=6.0)
    assert time_to_band(traj) == pytest.approx(traj.t[4])
    np.testing.assert_allclose(center_offset(traj)[:4], 30.0)
    assert center_lag(traj) == pytest.approx(5.0)
    # A moving centre with the swarm trailing by 2 m behind it.
    xc = np.linspace(0.0, 11.0, T)
    follow = np.repeat(ring[None], T, axis=0) + np.stack([xc - 2.0, np.zeros(T)], axis=-1)[:, None]
    assert center_lag(make_traj(follow, gamma=1.0, xc=xc)) == pytest.approx(2.0)
    # Inactive robots do not pull the centroid.
    pos2 = np.repeat((ring + OFFSET)[None], T, axis=0)
    pos2 = np.concatenate([pos2, np.full((T, 1, 2), 500.0)], axis=1)
    act = np.ones((T, n + 1), dtype=bool)
    act[:, -1] = False
    assert center_lag(make_traj(pos2, gamma=1.0, dR_in=6.0, dR_out=6.0, active=act)) == (
        pytest.approx(5.0)
    )
    assert math.isnan(center_lag(make_traj(pos * 5.0, gamma=1.0)))


# --- all metrics -----------------------------------------------------------------------------


def test_all_metrics_names_and_types() -> None:
    pos, t = constructed_approach()
    m = all_metrics(make_traj(pos, t=t))
    assert tuple(m) == METRIC_NAMES
    assert set(m) == {
        "band_fraction_final",
        "time_to_band",
        "min_separation",
        "min_separation_all",
        "collisions",
        "spacing_cv",
        "front_fraction",
        "center_lag",
        "time_to_band_all",
        "arc_gap_ratio",
        "arc_coverage",
        "respread_time",
    }
    assert type(m["collisions"]) is int and m["collisions"] == 0
    for k, v in m.items():
        if k != "collisions":
            assert type(v) is float, k
    assert m["band_fraction_final"] == 1.0
    assert m["time_to_band"] == pytest.approx(t[19])
    assert m["spacing_cv"] < 1e-5
    json.dumps(m)
    never = all_metrics(make_traj(pos * 3.0, t=t))
    assert math.isnan(never["time_to_band"]) and math.isnan(never["center_lag"])
    assert math.isnan(never["min_separation"])


@pytest.mark.parametrize(("T", "n"), [(0, 3), (5, 0), (5, 1)])
def test_all_metrics_degenerate_runs_are_nan(T: int, n: int) -> None:
    traj = make_traj(np.ones((T, n, 2)) * R_STAR)
    m = all_metrics(traj)
    assert m["collisions"] == 0
    for k in ("min_separation", "min_separation_all", "spacing_cv"):
        assert math.isnan(m[k]), k
    if T == 0 or n == 0:
        assert all(math.isnan(v) for k, v in m.items() if k != "collisions")


def test_path_crossings_count_side_changes_beyond_the_hysteresis() -> None:
    """Robot 0 zigzags across the axis (0.3 m each side), robot 1 jitters on it (1e-9 m),
    robot 2 keeps its side; the formation turned 90 degrees, so the axis is world x = 0.
    Only t >= since counts."""
    from swarmband.metrics import path_crossings

    ys = np.array([0.3, -0.3, 0.3, -0.3, 0.3, 0.2])
    jitter = np.array([1e-9, -1e-9, 1e-9, -1e-9, 1e-9, -1e-9])
    pos = np.zeros((6, 3, 2))
    pos[:, 0, 0], pos[:, 1, 0], pos[:, 2, 0] = -ys, -jitter, -0.5  # y_frame = -x_world
    pos[:, :, 1] = np.arange(6)[:, None]  # along the axis
    tr = make_traj(pos, phi=math.pi / 2, t=np.arange(6.0))
    assert path_crossings(tr, 0.0, 0.05).tolist() == [4, 0, 0]
    assert path_crossings(tr, 2.0, 0.05).tolist() == [2, 0, 0]  # t = 2, 3, 4, 5
    assert path_crossings(tr, 0.0, 0.0).tolist() == [4, 5, 0]  # no hysteresis: the jitter
    with pytest.raises(ValueError, match="hysteresis"):
        path_crossings(tr, 0.0, -1.0)
