"""Layer 2 (swarmband.control): one robot's controller against the batched one, sensing, flow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmband.control import flow_sign, robot_velocity, sense, swarm_velocity, within
from swarmband.fields import s_out
from swarmband.formations import Formation, get_preset

pytestmark = pytest.mark.filterwarnings("error")


def rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def frame(f: Formation, v: np.ndarray) -> np.ndarray:
    """World vectors [n, 2] -> the formation's frame (rotation by -heading)."""
    return v @ rot(f.heading)


def band_geometry(f: Formation, rho: np.ndarray, theta: np.ndarray):
    """World points at elliptic distance rho R*, with their frame coordinates, n and t (frame)."""
    pf = np.stack([rho * f.R_star * np.cos(theta), rho * f.gamma * f.R_star * np.sin(theta)], -1)
    p = np.asarray(f.center) + pf @ rot(f.heading).T
    n = np.stack([pf[:, 0], pf[:, 1] / f.gamma**2], -1)
    n /= np.linalg.norm(n, axis=1)[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], -1)
    return p, pf, n, t


def random_formation(rng: np.random.Generator, shape: str) -> Formation:
    R = rng.uniform(5.0, 40.0)
    return Formation(
        shape=shape, R_star=R, gamma=1.0 if shape == "circle" else rng.uniform(0.3, 1.5),
        dR_in=R * rng.uniform(0.05, 0.5), dR_out=R * rng.uniform(0.05, 0.5),
        dR_avoid=rng.uniform(1.0, 8.0), kappa=rng.uniform(0.5, 2.0),
        epsilon=10 ** rng.uniform(-6, -1), center=tuple(rng.uniform(-1e3, 1e3, 2)),
        heading=rng.uniform(-math.pi, math.pi),
    )


def alone(p: np.ndarray, f: Formation, **kw) -> np.ndarray:
    """The controller at many points for robots that sense nobody (a radius of 1e-9 m)."""
    return swarm_velocity(p, f, sensing_radius=1e-9, **kw)


TILTED = Formation(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4,
                   center=(350.0, -120.0), heading=0.6)


# --- robot_velocity == swarm_velocity ----------------------------------------------------------


# 48 settings a seed (shapes, radii, perp, flow, obstacles, switches): six seeds for the small
# swarms, two for 30 robots (each of them 30 robots compared a setting).
@pytest.mark.parametrize(
    ("n", "seed"), [(n, seed) for n in (1, 2, 9) for seed in range(6)] + [(30, 0), (30, 1)]
)
def test_robot_and_swarm_controllers_agree(seed, n):
    """(28), (30): each robot's own computation equals its row of the batched one to 1e-12."""
    rng = np.random.default_rng(1000 * seed + n)
    for shape in ("ellipse", "circle", "arc", "line"):
        f = random_formation(rng, shape)
        pos = np.asarray(f.center) + rng.uniform(-2.5, 2.5, (n, 2)) * f.R_star
        if n > 2:
            pos[1] = pos[0]  # two robots at the same point
        for radius in (3.0, 0.5 * f.R_star, np.inf):
            for perp in (True, False):
                for flow in ("front", "back"):
                    obstacles = rng.uniform(-1.5, 1.5, (3, 2)) * f.R_star + f.center \
                        if rng.random() < 0.5 else None
                    active = rng.random(n) < 0.8 if rng.random() < 0.5 else None
                    v = swarm_velocity(pos, f, sensing_radius=radius, perp=perp, flow=flow,
                                       active=active, obstacles=obstacles)
                    assert v.shape == (n, 2)
                    act = np.ones(n, bool) if active is None else active
                    for i in range(n):
                        if not act[i]:
                            assert np.array_equal(v[i], [0.0, 0.0])
                            continue
                        heard = np.flatnonzero(act & (np.arange(n) != i))
                        # with ids, the coincident pair is pushed apart alike (E23)
                        vi = robot_velocity(pos[i], pos[heard], f, sensing_radius=radius,
                                            perp=perp, flow=flow, obstacles=obstacles,
                                            robot_id=i, neighbour_ids=heard)
                        np.testing.assert_allclose(vi, v[i], rtol=0, atol=1e-12)


def test_per_robot_perp_switch_matches_robot_controller():
    """Section V-A: swarm_velocity's per-robot perp [n] equals each robot's own perp flag."""
    rng = np.random.default_rng(7)
    f = TILTED
    pos = band_geometry(f, rng.uniform(0.95, 1.05, 12), rng.uniform(0.2, 6.0, 12))[0]
    perp = rng.random(12) < 0.5
    v = swarm_velocity(pos, f, perp=perp, sensing_radius=15.0)
    for i in range(12):
        vi = robot_velocity(pos[i], np.delete(pos, i, axis=0), f, perp=bool(perp[i]),
                            sensing_radius=15.0)
        np.testing.assert_allclose(vi, v[i], rtol=0, atol=1e-12)
    assert not np.allclose(v, swarm_velocity(pos, f, perp=False, sensing_radius=15.0))


# --- sensing ----------------------------------------------------------------------------------


def test_far_neighbour_is_ignored_and_near_one_counts():
    """Section V: a neighbour beyond the sensing radius changes nothing; inside it, it repels."""
    f = TILTED
    me = band_geometry(f, np.array([1.0]), np.array([1.0]))[0][0]
    friend = me + np.array([3.0, 1.0])
    base = robot_velocity(me, [friend], f, sensing_radius=6.0)
    far = me + np.array([-4.0, 5.0])  # 6.40 m away: beyond the radius
    assert np.array_equal(robot_velocity(me, [friend, far], f, sensing_radius=6.0), base)
    near = me + np.array([-3.3, 4.4])  # 5.5 m away: inside, S_avoid(5.5) = 0.15
    moved = robot_velocity(me, [friend, near], f, sensing_radius=6.0)
    assert np.linalg.norm(moved - base) > 0.1
    # the change is the repulsion of (25)-(26) from the new neighbour, pushing me away from it
    assert np.dot(moved - base, me - near) > 0

    swarm = np.array([me, friend])
    v2 = swarm_velocity(swarm, f, sensing_radius=6.0)
    v3 = swarm_velocity(np.vstack([swarm, far]), f, sensing_radius=6.0)
    np.testing.assert_allclose(v3[0], v2[0], rtol=0, atol=1e-15)
    v4 = swarm_velocity(np.vstack([swarm, near]), f, sensing_radius=6.0)
    assert np.linalg.norm(v4[0] - v2[0]) > 0.1


def test_neighbour_exactly_at_radius_is_sensed():
    """sense(): a neighbour exactly at the sensing radius is seen; a robot never sees itself."""
    p = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 5.0 + 1e-9], [0.0, 0.0]])
    m = sense(p, 5.0)
    assert m.tolist() == [[False, True, False, True], [True, False, True, True],
                          [False, True, False, False], [True, True, False, False]]
    assert np.array_equal(m, m.T)
    assert within(p[0], p[1:], 5.0).tolist() == [[3.0, 4.0], [0.0, 0.0]]


def test_inactive_robots_are_not_seen_and_get_no_vector():
    """Failures (Section V-B): an inactive robot is neither sensed nor given a vector."""
    f = TILTED
    me = band_geometry(f, np.array([1.0]), np.array([2.0]))[0][0]
    pos = me + np.array([[0.0, 0.0], [1.0, 0.5], [30.0, 0.0]])
    v = swarm_velocity(pos, f, active=[True, False, True])
    assert np.array_equal(v[1], [0.0, 0.0])
    alone = swarm_velocity(pos[[0, 2]], f)
    np.testing.assert_allclose(v[[0, 2]], alone, rtol=0, atol=1e-15)
    assert not np.allclose(swarm_velocity(pos, f)[0], v[0])


def test_obstacles_are_seen_at_any_range():
    """(28): obstacles repel regardless of the sensing radius, in both controllers."""
    f = TILTED
    me = band_geometry(f, np.array([1.0]), np.array([0.3]))[0][0]
    obs = me + np.array([[2.0, 0.0]])
    a = robot_velocity(me, [], f, sensing_radius=0.1)
    b = robot_velocity(me, [], f, sensing_radius=0.1, obstacles=obs)
    assert b[0] - a[0] < -0.5  # S_avoid(2 m) with dR_avoid = 4.4 is about 0.98, pushing -x
    c = swarm_velocity(me[None, :], f, sensing_radius=0.1, obstacles=obs)
    np.testing.assert_allclose(c[0], b, rtol=0, atol=1e-12)


# --- the N_perp switch and the flow direction --------------------------------------------------


def test_perp_off_gives_purely_normal_vector_in_band():
    """Section V-A: with N_perp off, a robot in the band gets W(r) n only: no tangential part."""
    f = TILTED
    theta = np.linspace(0.1, 2 * np.pi, 40, endpoint=False)
    rho = np.resize([0.93, 0.97, 1.0, 1.03, 1.07], theta.size)
    p, _, n, t = band_geometry(f, rho, theta)
    assert f.in_band(p).all()
    off = frame(f, alone(p, f, perp=False))
    on = frame(f, alone(p, f, perp=True))
    np.testing.assert_allclose(np.sum(off * t, axis=1), 0.0, atol=1e-14)
    # the normal part is the same either way, and perp on adds a real tangential part
    np.testing.assert_allclose(np.sum(off * n, axis=1), np.sum(on * n, axis=1), atol=1e-14)
    assert np.all(np.abs(np.sum(on * t, axis=1)) > 1e-3)
    for i in range(0, 40, 7):
        vi = frame(f, robot_velocity(p[i], [], f, perp=False)[None, :])[0]
        assert abs(np.dot(vi, t[i])) < 1e-14


@pytest.mark.parametrize(("flow", "sign"), [("front", 1.0), ("back", -1.0)])
def test_flow_runs_along_band_to_front_or_back(flow, sign):
    """(21), (23): with flow 'front' robots off the x-axis move to +x in the frame; 'back' to -x."""
    f = TILTED
    theta = np.concatenate([np.linspace(0.15, np.pi - 0.15, 15),
                            np.linspace(np.pi + 0.15, 2 * np.pi - 0.15, 15)])
    for rho in (0.93, 1.0, 1.07):
        p, _, _, t = band_geometry(f, np.full(theta.size, rho), theta)
        u = frame(f, alone(p, f, flow=flow))
        along = np.sum(u * t, axis=1)[:, None] * t
        assert np.all(sign * along[:, 0] > 0)
        if rho == 1.0:  # on R* W = 0: the whole vector goes that way
            assert np.all(sign * u[:, 0] > 0)
        for i in (0, 7, 20):
            ui = frame(f, robot_velocity(p[i], [], f, flow=flow)[None, :])[0]
            assert sign * np.dot(ui, t[i]) * t[i, 0] > 0


def test_flow_back_mirrors_front():
    """(23): flow 'back' reverses only the tangential term; the normal part is unchanged."""
    f = TILTED
    theta = np.linspace(0.2, 6.0, 25)
    p, _, n, t = band_geometry(f, np.full(25, 1.02), theta)
    front = frame(f, alone(p, f, flow="front"))
    back = frame(f, alone(p, f, flow="back"))
    np.testing.assert_allclose(np.sum(front * n, 1), np.sum(back * n, 1), atol=1e-14)
    np.testing.assert_allclose(np.sum(front * t, 1), -np.sum(back * t, 1), atol=1e-14)


def test_invalid_flow_raises_value_error():
    """The SGN flow direction is 'front' or 'back'; anything else raises ValueError naming it."""
    f = TILTED
    with pytest.raises(ValueError, match="flow = 'sideways'"):
        robot_velocity([0.0, 0.0], [], f, flow="sideways")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="'front' or 'back'"):
        swarm_velocity([[0.0, 0.0]], f, flow="Front")  # type: ignore[arg-type]
    assert (flow_sign("front"), flow_sign("back")) == (1.0, -1.0)


# --- the line field (30) ----------------------------------------------------------------------


def test_line_shape_uses_equation_30():
    """(30): a line has no S_in push outward from inside and no N_perp flow; only -S_out n."""
    f = Formation(shape="line", R_star=15.0, gamma=0.1, dR_in=1.5, dR_out=1.5, dR_avoid=4.0,
                  center=(10.0, 20.0), heading=-0.4)
    as_ellipse = f.replace(shape="ellipse")
    theta = np.linspace(0.1, 6.2, 20)
    fp = f.field_params()
    for rho in (0.2, 0.6, 0.95):  # inside the line's ellipse
        p, _, n, t = band_geometry(f, np.full(20, rho), theta)
        u = frame(f, alone(p, f))
        assert np.all(np.sum(u * n, 1) <= 0)  # never pushed outward
        assert np.all(np.linalg.norm(u, axis=1) <= f.epsilon)  # S_out < eps inside R*
        np.testing.assert_allclose(np.sum(u * t, 1), 0.0, atol=1e-15)
        ue = frame(f, alone(p, as_ellipse))
        assert np.all(np.sum(ue * n, 1) > 0)  # the ellipse field (23) does push out
    for rho in (1.1, 2.0, 5.0):  # outside: pulled in with weight S_out
        p, _, n, t = band_geometry(f, np.full(20, rho), theta)
        u = frame(f, alone(p, f, perp=True))
        expected = -s_out(rho * f.R_star, fp.alpha_out, f.R_star, f.dR_out)[None, None] * n
        np.testing.assert_allclose(u, expected, rtol=1e-9, atol=1e-15)
    one = band_geometry(f, np.array([0.5]), np.array([1.0]))[0][0]
    np.testing.assert_array_equal(robot_velocity(one, [], f, perp=True),
                                  robot_velocity(one, [], f, perp=False))


def test_line_members_repel_each_other():
    """(30): inside the skinny ellipse only the repulsion term moves the members apart."""
    f = Formation(shape="line", R_star=15.0, gamma=0.1, dR_in=1.5, dR_out=1.5, dR_avoid=4.0)
    v = swarm_velocity(np.array([[-1.0, 0.0], [1.0, 0.0]]), f)
    assert v[0, 0] < -0.5 and v[1, 0] > 0.5
    np.testing.assert_allclose(v[0], -v[1], atol=1e-15)


# --- the paper's presets ----------------------------------------------------------------------


def test_table2_ellipse_controller_pulls_in_and_pushes_out():
    """(23), Appendix: Table II pulls a robot at (30, 0) in and pushes one at (10, 0) out."""
    f = get_preset("paper-ellipse").formation
    assert robot_velocity([30.0, 0.0], [], f)[0] < -0.99
    assert robot_velocity([10.0, 0.0], [], f)[0] > 0.99
    assert np.array_equal(robot_velocity([0.0, 0.0], [], f), [0.0, 0.0])  # (8)
