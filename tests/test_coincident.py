"""Erratum-level choice E23: robots at the very same point separate (docs/errata.md).

Two robots at one point have no offset to push along; the repulsion (26) corrected gave them
nothing, so a swarm started at one point (``init.spread = 0``, duplicate ``init.positions``)
stayed fused at the centre for the whole run. swarmband pushes each robot of such a pair with
full strength S_avoid(0) along a direction fixed by the pair of ids, the two in opposite
directions; the compiled kernels do the same.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import swarmband as sb
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.control import robot_velocity, swarm_velocity
from swarmband.fields import (
    formation_field,
    pairwise_avoidance,
    s_avoid,
    sparse_avoidance,
    tie_direction,
)
from swarmband.scenarios.builder import StartOverlapWarning, start_overlaps

F = sb.get_preset("paper-circle").formation
FP = F.field_params()
S0 = float(s_avoid(0.0, FP.alpha_avoid, FP.dR_avoid, FP.kappa))


def repulsion(p: np.ndarray, **kw: object) -> np.ndarray:
    """The swarm controller's vectors less the formation field: the repulsion alone."""
    return swarm_velocity(p, F, **kw) - formation_field(p, F.center, F.heading, FP)


def test_two_coincident_robots_get_opposite_full_strength_repulsions() -> None:
    p = np.array([[5.0, 3.0], [5.0, 3.0]])
    rep = repulsion(p)
    np.testing.assert_allclose(rep[0], -rep[1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.hypot(*rep.T), [S0, S0], rtol=1e-12)
    np.testing.assert_allclose(rep[0], S0 * tie_direction(0, 1), rtol=1e-12)
    # each robot's own controller, with ids, gives the same
    v0 = robot_velocity(p[0], p[1:], F, robot_id=0, neighbour_ids=[1])
    v1 = robot_velocity(p[1], p[:1], F, robot_id=1, neighbour_ids=[0])
    np.testing.assert_allclose(np.stack([v0, v1]), swarm_velocity(p, F), rtol=0, atol=1e-14)


def test_without_ids_a_coincident_neighbour_contributes_nothing() -> None:
    """It cannot be told from the robot itself (robot_velocity without robot_id)."""
    me = np.array([5.0, 3.0])
    alone = robot_velocity(me, [], F)
    np.testing.assert_array_equal(robot_velocity(me, [me], F), alone)
    np.testing.assert_array_equal(
        pairwise_avoidance(me[None], me[None], None, FP.alpha_avoid, FP.dR_avoid, FP.kappa),
        [[0.0, 0.0]],
    )
    # the entry whose id is the robot's own is the robot itself
    assert np.array_equal(robot_velocity(me, [me], F, robot_id=4, neighbour_ids=[4]), alone)


def test_tie_direction_is_antisymmetric_unit_and_depends_on_the_pair_only() -> None:
    rng = np.random.default_rng(0)
    i = rng.integers(0, 10**6, 500)
    j = rng.integers(0, 10**6, 500)
    j[i == j] += 1
    u = tie_direction(i, j)
    np.testing.assert_allclose(np.hypot(*u.T), 1.0, rtol=1e-15)
    np.testing.assert_array_equal(tie_direction(j, i), -u)
    np.testing.assert_array_equal(tie_direction(i[:3], j[:3]), u[:3])


def test_ten_coincident_robots_spread_in_two_dimensions() -> None:
    """The pushes of a group at one point are not all along one line."""
    n = 10
    rep = repulsion(np.full((n, 2), 4.0))
    assert np.all(np.hypot(*rep.T) > 0.1 * S0)
    np.testing.assert_allclose(rep.sum(axis=0), 0.0, atol=1e-12)  # equal and opposite
    u = rep / np.hypot(*rep.T)[:, None]
    cross = u[:, 0, None] * u[None, :, 1] - u[:, 1, None] * u[None, :, 0]
    assert np.abs(cross).max() > 0.5  # two directions at least 30 degrees off one line
    assert np.linalg.svd(u, compute_uv=False)[1] > 0.5  # spread over the plane, not a line


def test_a_mask_trusts_its_entries_and_obstacles_are_pushed_off() -> None:
    """With a mask (a robot never senses itself) every sensed entry at distance 0 pushes,
    ids defaulting to row and column; an obstacle at a robot's position pushes it off in a
    fixed direction."""
    p = np.array([[1.0, 1.0], [1.0, 1.0], [7.0, 0.0]])
    mask = ~np.eye(3, dtype=bool)
    rep = pairwise_avoidance(p, p, mask, FP.alpha_avoid, FP.dR_avoid, FP.kappa)
    far = pairwise_avoidance(p[:2], p[2:], None, FP.alpha_avoid, FP.dR_avoid, FP.kappa)
    np.testing.assert_allclose(rep[:2] - far, S0 * np.stack([tie_direction(0, 1),
                                                             tie_direction(1, 0)]), atol=1e-15)
    obstacle = np.array([[7.0, 0.0]])
    v = swarm_velocity(p, F, obstacles=obstacle)
    pushed = v[2] - swarm_velocity(p, F)[2]
    np.testing.assert_allclose(pushed, S0 * tie_direction(2, -1), rtol=1e-12)
    np.testing.assert_allclose(robot_velocity(p[2], p[:2], F, obstacles=obstacle, robot_id=2,
                                              neighbour_ids=[0, 1]), v[2], atol=1e-14)


def test_sparse_pairs_equal_the_dense_mask_for_coincident_robots() -> None:
    rng = np.random.default_rng(3)
    p = rng.uniform(-5.0, 5.0, (12, 2))
    p[4] = p[1]
    p[7] = p[1]
    p[9] = p[2]
    mask = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1)) <= 4.0
    np.fill_diagonal(mask, False)
    dense = pairwise_avoidance(p, p, mask, FP.alpha_avoid, FP.dR_avoid, FP.kappa)
    i, j = np.nonzero(mask)
    sparse = sparse_avoidance(p, i, j, FP.alpha_avoid, FP.dR_avoid, FP.kappa)
    np.testing.assert_allclose(sparse, dense, rtol=0, atol=1e-14)
    # and a pair listing a robot with itself adds nothing
    again = sparse_avoidance(p, np.r_[i, 3], np.r_[j, 3], FP.alpha_avoid, FP.dR_avoid, FP.kappa)
    np.testing.assert_array_equal(again, sparse)


# --- whole runs from one point ------------------------------------------------------------------


def run(overrides: list[str]) -> tuple[sim.Trajectory, float]:
    # read by distance: the compiled kernels refuse paper-circle's printed square root of (25)
    loaded = S.load("paper-circle", ["formation.reading.avoid=distance", *overrides])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StartOverlapWarning)
        spec = S.build(loaded.scenario, loaded.source, loaded.base_dir)
    return sim.simulate(spec), float(spec.swarm.vehicle_radius[0])


def assert_separated(tr: sim.Trajectory, vehicle_radius: float) -> None:
    p = tr.pos[-1]
    d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 2.0 * vehicle_radius  # measured: 6.4 m (numpy and numba alike)
    r = np.hypot(*(p - np.asarray(F.center)).T)
    assert r.min() > 0.5 * F.R_star  # measured: 10.8 m of R* = 12 m


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_a_swarm_started_at_one_point_separates(kernel: str) -> None:
    """``init.spread = 0``: every robot at the centre. It used to stay there, fused."""
    tr, vr = run(["init.spread=0", "sim.duration=20", f"sim.kernel={kernel}"])
    assert_separated(tr, vr)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_duplicate_start_positions_separate(kernel: str) -> None:
    pts = [[5.0, 5.0]] * 4 + [[-3.0, 2.0]] * 3 + [[0.0, -20.0], [20.0, 0.0], [20.0, 0.0]]
    tr, vr = run([f"init.positions={pts}", "sim.duration=20", f"sim.kernel={kernel}"])
    assert_separated(tr, vr)


# --- the warning --------------------------------------------------------------------------------


def build_warnings(name: str, overrides: list[str]) -> list[warnings.WarningMessage]:
    loaded = S.load(name, overrides)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        S.build(loaded.scenario, loaded.source, loaded.base_dir)
    return [w for w in caught if issubclass(w.category, StartOverlapWarning)]


def test_a_start_at_one_point_warns_naming_init_spread() -> None:
    (w,) = build_warnings("paper-circle", ["init.spread=0"])
    assert isinstance(w.message, StartOverlapWarning)
    assert w.message.key == "init.spread" and w.message.count == 10
    assert w.message.closest == 0.0
    assert str(w.message).startswith("10 robots start closer than 2 vehicle_radius = 0.6 m")
    assert "\n" not in str(w.message) and "E23" in str(w.message)
    assert w.filename == __file__  # reported at the caller of build


def test_duplicate_positions_warn_naming_init_positions() -> None:
    pts = [[float(k), 0.0] for k in range(10)]
    assert build_warnings("paper-circle", [f"init.positions={pts}"]) == []
    pts[3] = [2.1, 0.0]  # 0.1 m from robot 2
    (w,) = build_warnings("paper-circle", [f"init.positions={pts}"])
    assert w.message.key == "init.positions" and w.message.count == 2
    assert w.message.closest == pytest.approx(0.1)


@pytest.mark.parametrize("name", S.builtin_names())
def test_the_built_in_scenarios_do_not_warn(name: str) -> None:
    assert build_warnings(name, []) == []


def test_start_overlaps_counts_duplicates_and_near_pairs() -> None:
    p = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.2, 0.0], [9.0, 9.0]])
    assert start_overlaps(p, 0.6) == (5, 0.0)
    assert start_overlaps(p[3:], 0.6) == (2, pytest.approx(0.2))
    assert start_overlaps(p[5:], 0.6) == (0, float("inf"))
    # a million robots at one point: a sort, not a million-squared pair list
    count, closest = start_overlaps(np.zeros((10**6, 2)), 0.6)
    assert (count, closest) == (10**6, 0.0)
