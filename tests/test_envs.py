"""The learning environments: PettingZoo's and Gymnasium's own checks, and the contract that
zero actions are the scenario's own run (the positions equal ``swarmband.simulate``'s step
for step), on built-ins and on scenarios drawn by Hypothesis."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test

import swarmband as sb
from swarmband.envs import ENV_ID, Weights, obs_dim, parallel_env
from swarmband.envs.layout import OWN
from swarmband.scenarios.loader import builtin_names
from swarmband.workflow import prepare

STEPS = 60


def _short(steps: int, name: str) -> dict[str, Any]:
    """Overrides that run ``name`` for ``steps`` steps, every step recorded."""
    return {"sim.duration": steps * prepare(name).spec.dt, "sim.record_every": 1}


def _zero_rollout_matches(name: str, overrides: dict[str, Any], seed: int) -> float:
    """The largest distance (m) between the environment's positions under zero actions and
    the simulation's, over every step."""
    env = parallel_env(name, overrides=overrides)
    env.reset(seed=seed)
    run = sb.simulate(name, overrides=overrides, seed=seed)
    pos = run.trajectory.pos
    n = pos.shape[1]
    worst, k = 0.0, 0
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
        k += 1
        for agent, info in infos.items():
            i = int(agent.split("_")[1])
            worst = max(worst, float(np.abs(info["position"] - pos[k, i]).max()))
    assert k == pos.shape[0] - 1 and len(env.possible_agents) == n
    return worst


@pytest.mark.parametrize("name", builtin_names())
def test_zero_actions_are_the_scenarios_own_run(name: str) -> None:
    assert _zero_rollout_matches(name, _short(STEPS, name), seed=1) <= 1e-6


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 12),
    R=st.floats(6.0, 30.0),
    gamma=st.floats(0.4, 1.0),
    spacing=st.sampled_from(["paper", "even"]),
    vehicle=st.sampled_from(["holonomic", "unicycle"]),
    seed=st.integers(0, 1000),
)
def test_zero_actions_are_the_run_of_generated_scenarios(
    n: int, R: float, gamma: float, spacing: str, vehicle: str, seed: int
) -> None:
    ov = {
        "swarm.n_robots": n, "swarm.vehicle": vehicle, "formation.shape": "ellipse",
        "formation.R_star": R,
        "formation.gamma": gamma, "formation.spacing": spacing,
        "formation.dR_avoid": 0.5 * 2 * np.pi * R * gamma / n, "sim.duration": 3.0,
        "sim.record_every": 1, "init.spread": 2.0 * R,
    }  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # start overlaps, dispersion notices
        assert _zero_rollout_matches("tuned-circle", ov, seed) <= 1e-6


@pytest.mark.parametrize("name", ["tuned-circle", "even-influx", "field-line"])
def test_pettingzoo_api(name: str) -> None:
    env = parallel_env(name, overrides=_short(STEPS, name))
    parallel_api_test(env, num_cycles=STEPS)


def test_pettingzoo_seeds() -> None:
    parallel_seed_test(lambda: parallel_env("tuned-circle", max_steps=30), num_cycles=30)


def test_gymnasium_env_checks_and_steps() -> None:
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, scenario="tuned-circle", max_steps=40)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=2)
    assert obs.shape == (10, obs_dim(6))
    steps = 0
    truncated = terminated = False
    while not (truncated or terminated):
        obs, reward, terminated, truncated, _ = env.step(np.zeros((10, 2), dtype=np.float32))
        steps += 1
    assert steps == 40 and truncated and np.isfinite(reward)


def test_observations_are_in_the_robots_formation_frame() -> None:
    env = parallel_env("tuned-circle", neighbours=3)
    obs, infos = env.reset(seed=0)
    run = env.run
    f = run.snap.targets.record
    for agent, o in obs.items():
        i = int(agent.split("_")[1])
        x, y = o[0:2]
        p = run.state[i, :2] - np.asarray(run.snap.targets.record_center)
        assert np.hypot(x, y) == pytest.approx(np.hypot(*p), rel=1e-5)  # a rotation
        assert o[5] == pytest.approx(f.R_star) and o[9] == pytest.approx(f.dR_avoid)
        mask = o[OWN + 2 :: 3]
        d = np.hypot(o[OWN::3], o[OWN + 1 :: 3])[mask > 0]
        assert np.all(np.diff(d) >= -1e-5)  # nearest first
        assert np.all(d <= env.run.spec.swarm.sensing_radius + 1e-4)
        np.testing.assert_array_equal(infos[agent]["position"], run.state[i, :2])


def test_an_action_is_a_velocity_added_to_the_controller() -> None:
    """Holonomic robots: a residual of +0.5 m/s along x moves each by 0.5 dt more along x
    than no residual (below the speed limit), and nothing else changes."""
    ov = {"formation.R_star": 12.0, "swarm.max_speed": 50.0}
    zero, push = (parallel_env("tuned-circle", overrides=ov) for _ in range(2))
    zero.reset(seed=4)
    push.reset(seed=4)
    _, _, _, _, a = zero.step({x: np.zeros(2) for x in zero.agents})
    _, _, _, _, b = push.step({x: np.array([0.5, 0.0]) for x in push.agents})
    dt = zero.run.spec.dt
    for agent in a:
        d = b[agent]["position"] - a[agent]["position"]
        np.testing.assert_allclose(d, [0.5 * dt, 0.0], atol=1e-12)


def test_failed_robots_terminate_and_leave() -> None:
    env = parallel_env("even-influx")
    env.reset(seed=0)
    fail = env.run.spec.swarm.membership.fail_time
    first = float(np.min(fail[np.isfinite(fail)]))
    terminated: set[str] = set()
    while env.agents and env.run.k * env.run.spec.dt <= first + 1.0:
        _, _, term, _, _ = env.step({a: np.zeros(2) for a in env.agents})
        terminated |= {a for a, t in term.items() if t}
    assert terminated
    assert terminated.isdisjoint(env.agents)
    gone = {int(a.split("_")[1]) for a in terminated}
    assert all(fail[i] <= first + 1.0 for i in gone)


def test_rewards_are_the_weighted_terms() -> None:
    w = Weights(band=2.0, gap=0.0, contact=3.0)
    env = parallel_env("tuned-circle", weights=w)
    env.reset(seed=0)
    _, rew, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    for agent, r in rew.items():
        t = infos[agent]["reward_terms"]
        assert r == pytest.approx(2.0 * t["band"] - 3.0 * t["contact"])
        assert set(t) == {"band", "gap", "contact"} and 0.0 <= t["gap"] <= 1.0


def test_render_draws_a_frame() -> None:
    env = parallel_env("tuned-circle", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img is not None and img.shape == (400, 400, 3) and img.dtype == np.uint8
    assert (img < 200).any(axis=-1).mean() > 0.01  # robots and the ellipse drawn


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"render_mode": "human"}, "render_mode"),
        ({"max_steps": 0}, "max_steps"),
        ({"neighbours": -1}, "neighbours"),
        ({"overrides": {"swarm.n_robots": 0}}, "n_robots"),
    ],
)
def test_bad_arguments_are_one_line_errors(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(ValueError, match=words):
        parallel_env("tuned-circle", **kwargs)


def test_bad_actions_are_errors() -> None:
    env = parallel_env("tuned-circle")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="robot_0"):
        env.step({"robot_0": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="robot_99"):
        env.step({"robot_99": np.zeros(2)})
    with pytest.raises(ValueError, match="band"):
        Weights(band=-1.0)


def test_a_reset_without_a_seed_is_a_new_start_and_a_seed_repeats_one() -> None:
    env = parallel_env("tuned-circle")

    def start(seed: int | None) -> np.ndarray:
        _, infos = env.reset(seed=seed)
        return np.array([infos[a]["position"] for a in env.possible_agents])

    first = start(7)
    again = start(None), start(None)
    assert not np.array_equal(again[0], again[1]) and not np.array_equal(first, again[0])
    np.testing.assert_array_equal(start(7), first)
    np.testing.assert_array_equal((start(None), start(None))[0], again[0])  # as after 7
    run = sb.simulate("tuned-circle", seed=7, overrides={"sim.duration": 0.05})
    np.testing.assert_array_equal(first, run.trajectory.pos[0])


def test_a_robot_observes_its_own_gps_fix_not_the_truth() -> None:
    env = parallel_env("tuned-circle", overrides={"comms.gps_sigma": 0.5})
    obs, _ = env.reset(seed=0)
    run = env.run
    c = np.asarray(run.snap.targets.record_center)
    for agent, o in obs.items():
        i = int(agent.split("_")[1])
        seen = np.hypot(*o[0:2])
        assert seen == pytest.approx(np.hypot(*(run.snap.fixes[i] - c)), rel=1e-5)
        assert seen != pytest.approx(np.hypot(*(run.state[i, :2] - c)), rel=1e-5)
