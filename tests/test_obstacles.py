"""Round obstacles (``[[obstacles]]``): the field, the run, both backends, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import swarmband as sb
from swarmband import scenarios as S
from swarmband.fields import pairwise_avoidance, s_avoid
from swarmband.fields.avoid import edge_avoidance
from swarmband.metrics.center import center_offset
from swarmband.scenarios import ScenarioError

FP = {"alpha_avoid": 1.2, "dR_avoid": 4.0, "kappa": 1.0}


def with_obstacle(tmp_path, **obstacle: object) -> str:
    """tuned-circle with one ``[[obstacles]]`` table (keys as given), as a scenario file."""
    def value(v: object) -> str:
        return "[" + ", ".join(repr(float(x)) for x in v) + "]" if isinstance(v, list) else repr(v)

    table = "\n".join(f"{k} = {value(v)}" for k, v in obstacle.items())
    path = tmp_path / "obstacle.toml"
    path.write_text(S.builtin_text("tuned-circle") + f"\n[[obstacles]]\n{table}\n", "utf-8")
    return str(path)


def test_a_point_obstacle_pushes_as_a_member_does():
    rng = np.random.default_rng(3)
    p, c = rng.uniform(-10, 10, (6, 2)), rng.uniform(-10, 10, (4, 2))
    mask = rng.random((6, 4)) < 0.7
    a = edge_avoidance(p, c, np.zeros(4), mask, **FP)
    np.testing.assert_allclose(a, pairwise_avoidance(p, c, mask, **FP), rtol=0, atol=1e-15)


def test_a_disc_pushes_from_its_edge_with_its_own_kappa():
    p = np.array([[8.0, 0.0], [0.0, -4.5]])  # 3 m from the edge; 0.5 m inside it
    c, rho = np.array([[0.0, 0.0]]), np.array([5.0])
    out = edge_avoidance(p, c, rho, np.ones((2, 1), bool), **FP)
    assert out[0] == pytest.approx([float(s_avoid(3.0, 1.2, 4.0, 1.0)), 0.0])
    assert out[1] == pytest.approx([0.0, -float(s_avoid(0.0, 1.2, 4.0, 1.0))])  # outwards
    strong = edge_avoidance(p, c, rho, np.ones((2, 1), bool), **FP, obstacle_kappa=[3.0])
    np.testing.assert_allclose(strong, 3.0 * out)
    own = edge_avoidance(p, c, rho, np.ones((2, 1), bool), **FP, obstacle_kappa=[math.nan])
    np.testing.assert_array_equal(own, out)


def test_the_formation_passes_a_large_obstacle_and_its_centre_strays_then_returns():
    """Section VI, observation 3: "obstacles, particularly large static obstacles, will also
    cause deviations from the desired formation". Measured (seed 0): the robots' centroid is
    0.5 m from the formation centre before the disc, 8.2 m on average while passing it
    (t = 180-260 s), 0.01 m from t = 340 s; nobody closer than 16 m to the disc's centre
    (radius 6 m); all in the band at the end, spacing_cv 0.02."""
    r = sb.simulate("obstacle-pass", seed=0)
    tr = r.trajectory
    assert tr.obstacles.shape[1] == 1
    centre = tr.obstacles[:, 0, :]
    d = np.hypot(*(tr.pos - centre[:, None, :]).transpose(2, 0, 1))
    assert d.min() > 6.0 + 2.0  # never on the disc, and kept off its edge
    off = center_offset(tr)
    before = off[(tr.t >= 60) & (tr.t < 140)].mean()
    passing = off[(tr.t >= 180) & (tr.t < 260)].mean()
    after = off[tr.t >= 340].max()
    assert passing > 4.0 * before and passing > 3.0
    assert after < 0.5
    m = r.metrics
    assert m["band_fraction_final"] == 1.0 and m["collisions"] == 0
    assert m["spacing_cv"] <= 0.05


def test_robots_do_not_start_inside_an_obstacle(tmp_path):
    path = with_obstacle(tmp_path, position=[0.0, 0.0], radius=20.0)
    r = sb.simulate(path, {"sim.duration": 0.1}, seed=2)
    assert np.hypot(*r.trajectory.pos[0].T).min() >= 20.0


def test_a_moving_obstacle_moves_at_its_velocity(tmp_path):
    path = with_obstacle(tmp_path, position=[-40.0, 0.0], radius=2.0, velocity=[1.0, 0.5])
    r = sb.simulate(path, {"sim.duration": 10.0})
    tr = r.trajectory
    expected = np.array([-40.0, 0.0]) + tr.t[:, None] * np.array([1.0, 0.5])
    np.testing.assert_allclose(tr.obstacles[:, 0, :], expected)


@pytest.mark.parametrize(
    "obstacle, match",
    [
        ({"position": [0.0, 0.0], "radius": -1.0}, "obstacles.0.radius"),
        ({"position": [math.inf, 0.0]}, "obstacles.0.position"),
        ({"position": [0.0, 0.0], "kappa": 0.0}, "obstacles.0.kappa"),
        ({"position": [0.0, 0.0], "size": 3.0}, "obstacles.0.size"),
        ({"radius": 3.0}, "obstacles.0.position"),
    ],
)
def test_bad_obstacles_are_one_line_errors(
    tmp_path, obstacle: dict[str, object], match: str
) -> None:
    path = with_obstacle(tmp_path, **obstacle)
    with pytest.raises(ScenarioError, match=match) as err:
        sb.simulate(path, {"sim.duration": 1.0})
    assert "\n" not in str(err.value)
