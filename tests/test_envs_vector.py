"""The vector environment on the compiled batched kernels: the even mode, unicycles and the
contact guard compiled equal the NumPy reference (to 1e-9 m, built-ins and Hypothesis'
scenarios), the elliptic arc length equals SciPy's, and the Gymnasium 1.x vector contract
(spaces, seeds, next-step autoreset, errors)."""

from __future__ import annotations

import warnings
from typing import Any

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.special import ellipeinc

from swarmband.envs import parallel_env, vector_env
from swarmband.envs.batched import BatchedSteps, batched_reason
from swarmband.envs.parallel import EngineSteps
from swarmband.fields.guard import closing_limit
from swarmband.fields.perimeter import ellipse_arc_length
from swarmband.kernels import _elliptic
from swarmband.scenarios.loader import builtin_names
from swarmband.workflow import prepare

SMALL = {"swarm.n_robots": 12}


def _worst_gap(name: str, overrides: dict[str, Any], seeds: list[int], steps: int) -> float:
    """The largest distance (m) over ``steps`` zero-residual steps between the batched
    kernels' swarms (one per seed) and the NumPy reference's run of each seed."""
    spec = prepare(name, overrides).spec
    batch = BatchedSteps(spec, len(seeds))
    refs = [EngineSteps(prepare(name, overrides, s).spec) for s in seeds]
    for b, ref in enumerate(refs):
        batch.start(b, ref.state)
    worst = 0.0
    zero = np.zeros((spec.swarm.n, 2))
    for _ in range(steps):
        batch.step()
        state = batch.state
        for b, ref in enumerate(refs):
            ref.step(zero)
            worst = max(worst, float(np.abs(state[b, :, :2] - ref.state[:, :2]).max()))
    return worst


@pytest.mark.parametrize(
    ("name", "overrides", "steps"),
    [
        ("even-circle", SMALL, 400),  # unicycles, the even mode, the contact guard
        ("even-arc", {}, 300),  # holonomic robots on an arc (the walls' images)
        ("tuned-ellipse", {}, 300),
        ("skinny-line", {}, 150),  # the paper's field (28) on a line (30)
    ],
)
def test_the_batched_kernels_follow_the_reference(
    name: str, overrides: dict[str, Any], steps: int
) -> None:
    assert _worst_gap(name, overrides, [3, 4, 5], steps) <= 1e-9


@pytest.mark.parametrize("reverse", [0.0, 0.5])
def test_ackermann_cars_on_the_batched_kernels_follow_the_reference(reverse: float) -> None:
    ov = {**SMALL, "swarm.vehicle": "ackermann", "swarm.params.max_reverse": reverse}
    assert batched_reason(prepare("even-circle", ov).spec) is None
    assert _worst_gap("even-circle", ov, [1, 2], 400) <= 1e-9
    assert _worst_gap("tuned-circle", {"swarm.vehicle": "ackermann"}, [1], 200) <= 1e-9


def _at_the_edge(state: Any, reach: float) -> Any:
    """``state`` ``[n, 2+]`` with robot 0 at (0, 1e4), far from everyone, and robot 1 exactly
    ``reach`` east of it: a squared distance within a few ulp of ``reach^2``, which the
    kernels' vector loops leave to hypot (within: it senses robot 1, and nobody else)."""
    out = np.array(state, dtype=np.float64)
    out[0, :2] = (0.0, 1e4)
    out[1, :2] = (reach, 1e4)
    return out


def test_a_neighbour_at_the_very_listening_range_is_heard_as_the_reference_hears_it() -> None:
    from swarmband.kernels._even import E_RANGE

    spec = prepare("even-circle", SMALL).spec
    reach = float(BatchedSteps(spec, 1).packed()[1][E_RANGE, 0])
    ov = {**SMALL, "init.positions": _at_the_edge(spec.swarm.init_pos, reach).tolist()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # start overlaps
        assert _worst_gap("even-circle", ov, [1], 3) <= 1e-9


def test_a_neighbour_at_the_very_sensing_radius_is_observed_as_the_reference_does() -> None:
    env = vector_env("even-circle", num_envs=2, overrides=SMALL)
    env.reset(seed=4)
    radius = float(env.run.spec.swarm.sensing_radius)
    env.run.start(1, _at_the_edge(env.run.state[1], radius))
    obs, terms = env.run.observe(env.neighbours)
    ref_obs, ref_terms = env.reference_view()
    assert ref_obs[1, 0, 12] == 1.0  # robot 0 sees robot 1 (its nearest neighbour's mask)
    assert np.allclose(obs, ref_obs, rtol=1e-6, atol=1e-5)
    assert np.allclose(terms[1], ref_terms["gap"])


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 12),
    R=st.floats(6.0, 30.0),
    gamma=st.floats(0.3, 1.0),
    vehicle=st.sampled_from(["holonomic", "unicycle", "ackermann"]),
    arc=st.sampled_from([None, 0.5]),
    seed=st.integers(0, 1000),
)
def test_the_even_mode_compiled_on_generated_scenarios(
    n: int, R: float, gamma: float, vehicle: str, arc: float | None, seed: int
) -> None:
    ov: dict[str, Any] = {
        "swarm.n_robots": n, "swarm.vehicle": vehicle,
        "formation.shape": "ellipse" if arc is None else "arc",
        "formation.R_star": R, "formation.gamma": gamma, "formation.spacing": "even",
        "formation.dR_avoid": 0.5 * 2 * np.pi * R * gamma / n, "init.spread": 1.5 * R,
    }  # fmt: skip
    if arc is not None:
        ov["formation.arc_fraction"] = arc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # start overlaps, dispersion notices
        assert _worst_gap("tuned-circle", ov, [seed, seed + 1], 120) <= 1e-9


@numba.njit
def _arcs(theta: Any, a: Any, b: Any) -> Any:
    out = np.empty_like(theta)
    for i in range(theta.size):
        out[i] = _elliptic.arc_length(theta[i], a[i], b[i])
    return out


@numba.njit
def _incomplete(phi: Any, m: Any) -> Any:
    out = np.empty_like(phi)
    for i in range(phi.size):
        out[i] = _elliptic.ellipeinc(phi[i], m[i])
    return out


def test_the_compiled_elliptic_integral_is_scipys() -> None:
    rng = np.random.default_rng(0)
    phi, m = rng.uniform(-12.0, 12.0, 20_000), rng.uniform(0.0, 0.999, 20_000)
    m[:100] = 0.0
    ref = ellipeinc(phi, m)
    assert np.max(np.abs(_incomplete(phi, m) - ref) / np.maximum(np.abs(ref), 1e-300)) < 1e-13
    th, a = rng.uniform(0.0, 2 * np.pi, 20_000), rng.uniform(0.1, 100.0, 20_000)
    b = a * rng.uniform(0.02, 3.0, 20_000)
    b[:100] = a[:100]  # circles
    assert np.max(np.abs(_arcs(th, a, b) - ellipse_arc_length(th, a, b)) / a) < 1e-13


def test_the_closing_limit_keeps_its_meaning() -> None:
    # inf brake (the speed is the command): rate (d - c) outside, and inside the clearance
    d = np.array([0.5, 1.0, 1.5, 3.0])
    assert np.array_equal(closing_limit(d, 1.0, 2.0, np.inf), 2.0 * (d - 1.0))
    a = closing_limit(d, 1.0, 2.0, 0.5)  # a braking limit: sqrt(2 brake gap) where smaller
    assert np.allclose(a, np.minimum(2.0 * (d - 1.0), np.sqrt(np.maximum(d - 1.0, 0.0))))


def test_runs_the_batched_kernels_cannot_take_are_named() -> None:
    reasons = {name: batched_reason(prepare(name).spec) for name in builtin_names()}
    assert reasons["even-circle"] is None and reasons["tuned-ellipse"] is None
    assert "robots that fail" in str(reasons["even-holes"])
    assert "[convoy]" in str(reasons["even-convoy"])
    with pytest.raises(ValueError, match="robots that join after the start"):
        vector_env("even-influx", num_envs=2)


def test_vector_env_steps_as_the_parallel_env() -> None:
    B, steps = 3, 40
    env = vector_env("even-circle", num_envs=B, overrides=SMALL, max_steps=steps)
    obs, _ = env.reset(seed=7)
    assert obs.shape == (B, 12, env.single_observation_space.shape[1])
    assert env.observation_space.contains(obs)
    ones = [parallel_env("even-circle", overrides=SMALL, max_steps=steps) for _ in range(B)]
    first = [p.reset(seed=7 + b)[0] for b, p in enumerate(ones)]
    for b in range(B):  # swarm b starts where simulate(seed = 7 + b) starts
        assert np.array_equal(obs[b], np.stack([first[b][f"robot_{i}"] for i in range(12)]))
    rng = np.random.default_rng(0)
    for _ in range(steps):
        act = rng.uniform(-0.5, 0.5, (B, 12, 2))  # residuals reach the vehicles alike
        obs, rew, term, trunc, info = env.step(act)
        outs = [p.step({f"robot_{i}": act[b, i] for i in range(12)}) for b, p in enumerate(ones)]
        for b, (o, r, _, _, inf) in enumerate(outs):
            pos = np.stack([inf[f"robot_{i}"]["position"] for i in range(12)])
            assert np.abs(pos - info["position"][b]).max() <= 1e-9
            ro = np.array([r[f"robot_{i}"] for i in range(12)])
            assert np.allclose(info["robot_rewards"][b], ro, atol=1e-9)
            assert rew[b] == pytest.approx(ro.mean(), abs=1e-9)
            oo = np.stack([o[f"robot_{i}"] for i in range(12)])
            assert np.allclose(obs[b], oo, atol=1e-4)
        assert not term.any()
    assert trunc.all()


def test_vector_env_resets_on_the_next_step() -> None:
    env = vector_env("even-circle", num_envs=2, overrides=SMALL, max_steps=3)
    env.reset(seed=1)
    zero = np.zeros((2, 12, 2))
    for _ in range(2):
        _, _, _, trunc, _ = env.step(zero)
        assert not trunc.any()
    _, _, _, trunc, _ = env.step(zero)
    assert trunc.all()
    obs, rew, term, trunc, info = env.step(zero)  # the next step starts new episodes
    assert not trunc.any() and not term.any() and np.all(rew == 0.0)
    assert np.all(info["t"] == 0.0)
    assert env.observation_space.contains(obs)
    _, _, _, trunc, info = env.step(zero)
    assert np.all(info["t"] == pytest.approx(0.05)) and not trunc.any()


def test_vector_env_seeds_repeat_and_differ() -> None:
    env = vector_env("even-circle", num_envs=2, overrides=SMALL)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=[4, 3])
    assert np.array_equal(a, b) and np.array_equal(c[1], a[0]) and not np.array_equal(a[0], a[1])
    d, _ = env.reset()
    assert not np.array_equal(d, a)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"num_envs": 0}, "num_envs = 0"),
        ({"num_envs": 2, "max_steps": 0}, "max_steps = 0"),
        ({"num_envs": 2, "neighbours": -1}, "neighbours = -1"),
    ],
)
def test_bad_vector_env_arguments_are_one_line_errors(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(ValueError, match=words):
        vector_env("even-circle", overrides=SMALL, **kwargs)


def test_bad_vector_actions_are_errors() -> None:
    env = vector_env("even-circle", num_envs=2, overrides=SMALL)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 12, 2\)"):
        env.step(np.zeros((2, 12)))
    bad = np.zeros((2, 12, 2))
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)


@pytest.mark.parametrize(("name", "neighbours"), [("even-circle", 6), ("tuned-ellipse", 0),
                                                  ("even-arc", 12)])
def test_the_compiled_observations_and_rewards_are_the_layouts(name: str, neighbours: int) -> None:
    env = vector_env(name, num_envs=4, overrides=SMALL if name == "even-circle" else None,
                     neighbours=neighbours)  # fmt: skip
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(30):
        ref_obs, ref_terms = env.reference_view()
        assert np.allclose(obs, ref_obs, rtol=1e-6, atol=1e-5)
        act = rng.uniform(-env.max_speed, env.max_speed, env.action_space.shape)
        obs, _, _, _, info = env.step(act)
    _, ref_terms = env.reference_view()
    w = env.weights
    robot = w.band * ref_terms["band"] - w.gap * ref_terms["gap"] - w.contact * ref_terms["contact"]
    assert np.allclose(info["robot_rewards"], robot, atol=1e-12)


def test_gymnasium_make_vec_gives_the_compiled_vector_env() -> None:
    import gymnasium

    from swarmband.envs import ENV_ID, FormationVectorEnv

    env = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                             scenario="even-circle", overrides=SMALL)  # fmt: skip
    assert isinstance(env.unwrapped, FormationVectorEnv) and env.num_envs == 3
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 12, env.unwrapped.single_observation_space.shape[1])
