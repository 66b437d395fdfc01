"""Invariants of the vehicle models (swarmband.dynamics)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from swarmband import dynamics as dyn
from swarmband.dynamics import ackermann, holonomic, unicycle

DT = 0.05

MODULES: dict[str, Any] = {"holonomic": holonomic, "unicycle": unicycle, "ackermann": ackermann}


def random_state(rng: np.random.Generator, n: int, max_v: float = 2.0) -> np.ndarray:
    return dyn.make_state(
        rng.uniform(-20, 20, (n, 2)), rng.uniform(-np.pi, np.pi, n), rng.uniform(0, max_v, n)
    )


def random_u(rng: np.random.Generator, n: int, scale: float = 3.0) -> np.ndarray:
    return rng.normal(size=(n, 2)) * rng.uniform(0, scale, (n, 1))


def towards(target: np.ndarray, pos: np.ndarray, cap: float = 1.5) -> np.ndarray:
    """A point-attraction field: ``target - pos`` capped at length ``cap``."""
    u = target - pos
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return np.asarray(u * np.minimum(1.0, cap / np.maximum(norm, 1e-12)))


def simulate(
    step: Callable[[np.ndarray, np.ndarray], np.ndarray],
    state: np.ndarray,
    field: Callable[[np.ndarray], np.ndarray],
    steps: int,
) -> np.ndarray:
    """``[steps + 1, n, 4]`` states of a closed loop ``state <- step(state, field(state))``."""
    out = [state]
    for _ in range(steps):
        state = step(state, field(state))
        out.append(state)
    return np.array(out)


def per_robot_params(name: str, n: int, rng: np.random.Generator) -> dyn.ModelParams:
    """Params of model ``name`` with a different value per robot for every field."""
    base = {
        "holonomic": {"gain": 1.0, "max_speed": 2.0},
        "unicycle": {"gain": 1.0, "max_speed": 2.0, "max_turn_rate": 2.0, "k_heading": 2.0,
                     "max_accel": 3.0},
        "ackermann": {"wheelbase": 0.33, "max_steer": 0.5, "max_speed": 2.0, "max_accel": 2.0,
                      "gain": 1.0, "k_heading": 2.0, "k_speed": 4.0, "v_min": 0.5},
    }[name]
    cls = dyn.params_class(name)
    return cls(**{k: v * rng.uniform(0.5, 1.5, n) for k, v in base.items()})


# --- common ----------------------------------------------------------------------------------


def test_wrap_angle_range_and_identity() -> None:
    a = np.linspace(-20, 20, 1001)
    w = dyn.wrap_angle(a)
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)


def test_make_state_layout() -> None:
    s = dyn.make_state([[1.0, 2.0], [3.0, 4.0]], heading=[0.5, 7.0], speed=1.5)
    assert s.shape == (2, 4)
    assert dyn.STATE_COLUMNS == ("x", "y", "theta", "v")
    np.testing.assert_allclose(s[:, :2], [[1, 2], [3, 4]])
    np.testing.assert_allclose(s[:, 2], [0.5, 7.0 - 2 * np.pi])
    np.testing.assert_allclose(s[:, 3], 1.5)
    with pytest.raises(ValueError, match="speed"):
        dyn.make_state([[0.0, 0.0]], speed=-1.0)
    with pytest.raises(ValueError, match=r"\[n, 2\]"):
        dyn.make_state([0.0, 0.0])


def test_desired_speed_heading_caps_speed_and_keeps_heading_at_rest() -> None:
    s = dyn.make_state(np.zeros((3, 2)), heading=[0.3, -1.0, 2.0])
    u = np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 0.1]])
    speed, heading = dyn.desired_speed_heading(s, u, gain=1.0, max_speed=2.0)
    np.testing.assert_allclose(speed, [2.0, 0.0, 0.1])
    np.testing.assert_allclose(heading, [math.atan2(4, 3), -1.0, np.pi / 2])


# --- holonomic -------------------------------------------------------------------------------


def test_holonomic_never_exceeds_max_speed_and_moves_along_u() -> None:
    rng = np.random.default_rng(0)
    n = 500
    s = random_state(rng, n)
    u = random_u(rng, n, scale=5.0)
    p = dyn.HolonomicParams(gain=rng.uniform(0.5, 2.0, n), max_speed=rng.uniform(0.5, 3.0, n))
    new = holonomic.step(s, u, DT, p)
    disp = new[:, :2] - s[:, :2]
    speed = np.linalg.norm(disp, axis=1) / DT
    assert np.all(speed <= p.max_speed * (1 + 1e-12))
    assert np.all(new[:, 3] <= p.max_speed * (1 + 1e-12))
    np.testing.assert_allclose(new[:, 3], speed, rtol=1e-9)
    cross = disp[:, 0] * u[:, 1] - disp[:, 1] * u[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", disp, u) >= 0)
    moving = speed > 1e-6
    np.testing.assert_allclose(
        new[moving, 2], np.arctan2(u[moving, 1], u[moving, 0]), atol=1e-12
    )
    unsat = p.gain * np.linalg.norm(u, axis=1) < p.max_speed
    gain = np.asarray(p.gain)
    np.testing.assert_allclose(disp[unsat], DT * (gain[:, None] * u)[unsat], atol=1e-12)
    assert np.any(~unsat) and np.any(unsat)


def test_holonomic_keeps_heading_when_it_stops() -> None:
    s = dyn.make_state([[1.0, 1.0]], heading=1.2, speed=1.0)
    new = holonomic.step(s, np.zeros((1, 2)), DT, dyn.HolonomicParams())
    np.testing.assert_array_equal(new[0], [1.0, 1.0, 1.2, 0.0])


def test_holonomic_derivative_is_the_saturated_velocity() -> None:
    s = dyn.make_state(np.zeros((2, 2)))
    p = dyn.HolonomicParams(max_speed=1.0)
    d = holonomic.derivative(0.0, s, np.array([[3.0, 4.0], [0.3, 0.0]]), p)
    np.testing.assert_allclose(d, [[0.6, 0.8, 0, 0], [0.3, 0, 0, 0]])


@pytest.mark.parametrize("model", list(MODULES))
def test_zero_u_from_rest_gives_zero_motion(model: str) -> None:
    rng = np.random.default_rng(1)
    s = dyn.make_state(rng.uniform(-5, 5, (20, 2)), rng.uniform(-np.pi, np.pi, 20), 0.0)
    p = dyn.params_class(model)()
    x = s
    for _ in range(50):
        x = MODULES[model].step(x, np.zeros((20, 2)), DT, p)
    np.testing.assert_array_equal(x, s)


# --- unicycle --------------------------------------------------------------------------------


def test_unicycle_turn_rate_and_speed_never_exceed_limits() -> None:
    rng = np.random.default_rng(2)
    n = 300
    p = per_robot_params("unicycle", n, rng)
    assert isinstance(p, dyn.UnicycleParams)
    s = random_state(rng, n, max_v=0.0)
    for _ in range(100):
        u = random_u(rng, n)
        cmd = unicycle.command(s, u, p)
        assert np.all(np.abs(cmd[:, 1]) <= p.max_turn_rate)
        assert np.all((cmd[:, 0] >= 0) & (cmd[:, 0] <= p.max_speed))
        new = unicycle.step(s, u, DT, p)
        turn = np.abs(dyn.wrap_angle(new[:, 2] - s[:, 2]))
        assert np.all(turn <= p.max_turn_rate * DT * (1 + 1e-9))
        assert np.all((new[:, 3] >= 0) & (new[:, 3] <= p.max_speed))
        assert np.all(np.abs(new[:, 3] - s[:, 3]) <= p.max_accel * DT * (1 + 1e-9))
        path = np.linalg.norm(new[:, :2] - s[:, :2], axis=1)
        assert np.all(path <= DT * p.max_speed * (1 + 1e-9))
        s = new


@pytest.mark.parametrize("theta0", [0.0, 0.5, -2.0, 3.1, -3.1, np.pi - 1e-9])
def test_unicycle_converges_to_a_desired_heading(theta0: float) -> None:
    p = dyn.UnicycleParams()
    goal = 0.7
    s = dyn.make_state([[0.0, 0.0]], heading=theta0)
    u = np.array([[math.cos(goal), math.sin(goal)]])
    traj = simulate(lambda x, v: unicycle.step(x, v, DT, p), s, lambda x: u, 200)
    err = np.abs(dyn.wrap_angle(traj[:, 0, 2] - goal))
    assert err[-1] < 1e-6
    assert traj[-1, 0, 3] == pytest.approx(1.0)
    # the error never grows (proportional heading control, no overshoot at k dt = 0.1)
    assert np.all(np.diff(err) <= 1e-12)


def test_unicycle_slows_while_turning_and_turns_on_the_spot_when_goal_is_behind() -> None:
    p = dyn.UnicycleParams()
    s = dyn.make_state(np.zeros((4, 2)), heading=0.0)
    ang = np.array([0.0, np.pi / 3, np.pi / 2 + 0.01, np.pi - 0.01])
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    cmd = unicycle.command(s, u, p)
    np.testing.assert_allclose(cmd[:, 0], [1.0, 0.5, 0.0, 0.0], atol=1e-12)
    new = unicycle.step(s, u, DT, p)
    np.testing.assert_array_equal(new[2:, :2], 0.0)


def test_unicycle_acceleration_limit() -> None:
    p = dyn.UnicycleParams(max_accel=1.0)
    s = dyn.make_state([[0.0, 0.0]])
    traj = simulate(lambda x, v: unicycle.step(x, v, DT, p), s, lambda x: np.array([[2.0, 0]]),
                    60)
    dv = np.diff(traj[:, 0, 3])
    assert np.all(dv <= 1.0 * DT + 1e-12)
    assert traj[-1, 0, 3] == pytest.approx(2.0)  # reached, no overshoot
    assert np.max(traj[:, 0, 3]) <= 2.0


def _local_error(module: Any, s: np.ndarray, u: np.ndarray, p: Any, dt: float) -> float:
    """|step - accurate integral of derivative over dt with the command held|."""
    cmd = module.command(s, u, p)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(module.derivative(t, y.reshape(s.shape), cmd, p)).ravel()

    sol = solve_ivp(rhs, (0.0, dt), s.ravel(), rtol=1e-12, atol=1e-13)
    exact = sol.y[:, -1].reshape(s.shape)
    return float(np.max(np.abs(module.step(s, u, dt, p)[:, :2] - exact[:, :2])))


@pytest.mark.parametrize(
    ("module", "params"),
    [(unicycle, dyn.UnicycleParams(max_accel=1.0)), (ackermann, dyn.AckermannParams())],
)
def test_step_is_second_order_in_dt_against_the_derivative(module: Any, params: Any) -> None:
    s = dyn.make_state([[1.0, -2.0]], heading=0.3, speed=1.0)
    u = np.array([[-0.2, 1.4]])  # turn left and speed up
    e1 = _local_error(module, s, u, params, 0.04)
    e2 = _local_error(module, s, u, params, 0.02)
    assert e1 > 0
    assert e1 / e2 > 6.0  # local error O(dt^3)


# --- Ackermann -------------------------------------------------------------------------------


def _menger_radius(pos: np.ndarray, min_chord: float) -> np.ndarray:
    """Radii of the circles through consecutive position triples, ``pos [T, n, 2]``."""
    a, b, c = pos[:-2], pos[1:-1], pos[2:]
    ab = np.linalg.norm(b - a, axis=-1)
    bc = np.linalg.norm(c - b, axis=-1)
    ca = np.linalg.norm(a - c, axis=-1)
    cross = np.abs((b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0])
    ok = (ab > min_chord) & (bc > min_chord)
    r = ab * bc * ca / np.maximum(2 * cross, 1e-300)
    return np.asarray(r[ok])


def test_ackermann_turning_radius_never_below_the_steering_lock() -> None:
    rng = np.random.default_rng(3)
    n = 100
    p = dyn.AckermannParams()
    s = random_state(rng, n)
    targets = s[:, :2] + rng.uniform(-10, 10, (n, 2))
    traj = simulate(lambda x, v: ackermann.step(x, v, DT, p), s,
                    lambda x: towards(targets, x[:, :2]), 600)
    r = _menger_radius(traj[:, :, :2], min_chord=1e-3)
    assert r.size > 10_000
    r_min = p.wheelbase / math.tan(p.max_steer)
    assert p.min_turn_radius == pytest.approx(r_min)
    assert r.min() >= r_min * (1 - 1e-6)
    assert r.min() <= r_min * 1.01  # the lock is actually used
    # per step: heading change <= path length / r_min
    turn = np.abs(dyn.wrap_angle(np.diff(traj[:, :, 2], axis=0)))
    path = np.linalg.norm(np.diff(traj[:, :, :2], axis=0), axis=-1)
    assert np.all(turn <= path / r_min * (1 + 1e-9) + 1e-12)  # rounding of tiny steps


def test_ackermann_never_exceeds_speed_or_acceleration_and_never_reverses() -> None:
    rng = np.random.default_rng(4)
    n = 200
    p = per_robot_params("ackermann", n, rng)
    assert isinstance(p, dyn.AckermannParams)
    s = random_state(rng, n, max_v=0.0)
    for _ in range(200):
        u = random_u(rng, n, scale=5.0)
        cmd = ackermann.command(s, u, p)
        assert np.all(np.abs(cmd[:, 0]) <= p.max_accel)
        assert np.all(np.abs(cmd[:, 1]) <= p.max_steer)
        new = ackermann.step(s, u, DT, p)
        assert np.all((new[:, 3] >= 0) & (new[:, 3] <= p.max_speed))
        assert np.all(np.abs(new[:, 3] - s[:, 3]) <= p.max_accel * DT * (1 + 1e-9))
        disp = new[:, :2] - s[:, :2]
        assert np.all(np.linalg.norm(disp, axis=1) <= p.max_speed * DT * (1 + 1e-9))
        forward = disp[:, 0] * np.cos(s[:, 2]) + disp[:, 1] * np.sin(s[:, 2])
        assert np.all(forward >= -1e-12)
        s = new


@pytest.mark.parametrize("theta0", [0.0, 1.0, -1.5, 2.5, -3.0, np.pi - 1e-9])
def test_ackermann_follows_a_constant_desired_direction(theta0: float) -> None:
    p = dyn.AckermannParams()
    goal = -0.4
    u = np.array([[math.cos(goal), math.sin(goal)]]) * 1.2
    s = dyn.make_state([[0.0, 0.0]], heading=theta0, speed=0.0)
    traj = simulate(lambda x, v: ackermann.step(x, v, DT, p), s, lambda x: u, 400)
    err = np.abs(dyn.wrap_angle(traj[:, 0, 2] - goal))
    assert err[-1] < 1e-4
    assert np.all(err[-100:] < 1e-2)  # settled for the last 5 s
    assert traj[-1, 0, 3] == pytest.approx(1.2, rel=1e-4)
    # travels along the direction in the end
    d = traj[-1, 0, :2] - traj[-50, 0, :2]
    assert math.atan2(d[1], d[0]) == pytest.approx(goal, abs=1e-3)


def test_ackermann_commanded_towards_a_point_reaches_it() -> None:
    rng = np.random.default_rng(5)
    n = 100
    p = dyn.AckermannParams()
    s = dyn.make_state(np.zeros((n, 2)), rng.uniform(-np.pi, np.pi, n), rng.uniform(0, 2, n))
    targets = rng.uniform(-15, 15, (n, 2))
    traj = simulate(lambda x, v: ackermann.step(x, v, DT, p), s,
                    lambda x: towards(targets, x[:, :2]), int(60 / DT))
    dist = np.linalg.norm(traj[:, :, :2] - targets, axis=-1)
    reached = dist < 0.05
    assert reached.any(axis=0).all()
    # without reversing it may circle the point afterwards, but never farther than the
    # diameter of its tightest turn
    first = reached.argmax(axis=0)
    after = np.array([dist[first[i]:, i].max() for i in range(n)])
    assert after.max() <= 2 * p.min_turn_radius + 0.05


def test_ackermann_steering_law() -> None:
    p = dyn.AckermannParams()
    err = 0.2
    s = dyn.make_state(np.zeros((2, 2)), heading=0.0, speed=[0.1, 1.5])
    u = np.tile([math.cos(err), math.sin(err)], (2, 1))
    cmd = ackermann.command(s, u, p)
    expected = np.arctan(p.wheelbase * p.k_heading * err / np.array([p.v_min, 1.5]))
    np.testing.assert_allclose(cmd[:, 1], expected)
    # at the lock for a large error
    behind = ackermann.command(s, -u, p)
    np.testing.assert_allclose(np.abs(behind[:, 1]), p.max_steer)
    # the goal is behind: crawl at v_min while turning round, from both speeds
    expected_a = np.array([p.k_speed * (p.v_min - 0.1), -p.max_accel], dtype=float)
    np.testing.assert_allclose(behind[:, 0], expected_a)


def _drive(p: dyn.AckermannParams, u: np.ndarray, steps: int, speed: float = 0.0) -> np.ndarray:
    s = np.array([[0.0, 0.0, 0.0, speed]])  # (a car backing up has a negative speed)
    path = [s]
    for _ in range(steps):
        s = ackermann.step(s, u, DT, p)
        path.append(s)
    return np.concatenate(path)


def test_a_car_with_a_reverse_gear_backs_up_to_a_creep_command_behind_it() -> None:
    geared = dyn.AckermannParams(max_reverse=0.5)
    creep = np.array([[-0.2, 0.0]])  # 0.2 m/s (gain 1) straight behind
    path = _drive(geared, creep, 200)  # 10 s at 0.2 m/s
    assert path[-1, 0] < -1.8 and np.all(path[:, 3] >= -0.5 - 1e-12) and path[-1, 3] < 0
    assert np.allclose(path[:, 1], 0.0) and np.allclose(path[:, 2], 0.0)  # straight back
    # Behind and to the left: the tail swings towards it (the heading turns clockwise).
    left = _drive(geared, 0.2 * np.array([[-math.cos(0.4), math.sin(0.4)]]), 100)
    assert left[-1, 1] > 0.05 and left[-1, 2] < -0.05
    # Asked to hurry behind it (more than v_min), or without the gear: the forward U-turn.
    for p, u in ((geared, np.array([[-2.0, 0.0]])), (dyn.AckermannParams(), creep)):
        assert np.all(_drive(p, u, 100)[:, 3] >= 0.0)
    # From backing up to a goal ahead: it stops, then drives forward.
    ahead = _drive(geared, np.array([[1.0, 0.0]]), 60, speed=-0.5)
    assert ahead[-1, 3] > 0.5 and ahead[5, 3] > ahead[0, 3]


# --- vectorisation, fleets, determinism ------------------------------------------------------


@pytest.mark.parametrize("model", list(MODULES))
def test_vectorised_step_equals_a_per_robot_loop(model: str) -> None:
    rng = np.random.default_rng(6)
    n = 40
    p = per_robot_params(model, n, rng)
    s = random_state(rng, n)
    u = random_u(rng, n)
    mod = MODULES[model]
    whole = mod.step(s, u, DT, p)
    loop = np.array([mod.step(s[i:i + 1], u[i:i + 1], DT, p.take([i]))[0] for i in range(n)])
    np.testing.assert_allclose(whole, loop, rtol=0, atol=1e-12)
    cmd = mod.command(s, u, p)
    cmd_loop = np.array([mod.command(s[i:i + 1], u[i:i + 1], p.take([i]))[0] for i in range(n)])
    np.testing.assert_allclose(cmd, cmd_loop, rtol=0, atol=1e-12)


def _mixed_specs(rng: np.random.Generator, n: int) -> list[dict[str, Any]]:
    specs: list[dict[str, Any]] = []
    for _ in range(n):
        model = str(rng.choice(dyn.MODEL_NAMES))
        spec: dict[str, Any] = {"model": model, "max_speed": float(rng.uniform(1, 3))}
        if model == "ackermann":
            spec["wheelbase"] = float(rng.uniform(0.25, 0.4))
        if model == "unicycle":
            spec["max_turn_rate"] = float(rng.uniform(1, 3))
        specs.append(spec)
    return specs


def test_fleet_equals_each_model_on_its_own_subset() -> None:
    rng = np.random.default_rng(7)
    n = 60
    specs = _mixed_specs(rng, n)
    fleet = dyn.Fleet.from_specs(specs)
    assert set(fleet.kinds) == set(dyn.MODEL_NAMES)
    s = random_state(rng, n)
    for _ in range(20):
        u = random_u(rng, n)
        new = fleet.step(s, u, DT)
        for model in fleet.kinds:
            idx = fleet.indices(model)
            assert [fleet.models[i] for i in idx] == [model] * idx.size
            alone = MODULES[model].step(s[idx], u[idx], DT, fleet.params(model))
            np.testing.assert_array_equal(new[idx], alone)
            # and the same with params built robot by robot
            for j, i in enumerate(idx[:3]):
                p_i = dyn.params_class(model)(**{k: v for k, v in specs[i].items()
                                                 if k != "model"})
                assert fleet.robot_params(int(i)) == p_i
                one = MODULES[model].step(s[i:i + 1], u[i:i + 1], DT, p_i)
                np.testing.assert_allclose(new[i:i + 1], one, atol=1e-12, err_msg=f"{j}")
        s = new


def test_fleet_uniform_and_max_speed() -> None:
    rng = np.random.default_rng(8)
    n = 10
    vmax = rng.uniform(1, 3, n)
    fleet = dyn.Fleet.uniform(n, "ackermann", max_speed=vmax, wheelbase=0.3)
    assert len(fleet) == n and fleet.models == ("ackermann",) * n
    np.testing.assert_array_equal(fleet.max_speed, vmax)
    s, u = random_state(rng, n), random_u(rng, n)
    expected = ackermann.step(s, u, DT, dyn.AckermannParams(max_speed=vmax, wheelbase=0.3))
    np.testing.assert_array_equal(fleet.step(s, u, DT), expected)

    mixed = dyn.Fleet.from_models(["holonomic", "ackermann", "unicycle", "ackermann"],
                                  max_speed=[1.0, 2.0, 3.0, 4.0], wheelbase=0.5)
    np.testing.assert_array_equal(mixed.max_speed, [1.0, 2.0, 3.0, 4.0])
    ak = mixed.params("ackermann")
    assert isinstance(ak, dyn.AckermannParams)
    assert ak.wheelbase == 0.5
    np.testing.assert_array_equal(ak.max_speed, [2.0, 4.0])
    default = dyn.Fleet(["unicycle", "holonomic"])
    np.testing.assert_array_equal(default.max_speed, [2.0, 2.0])
    assert default.params("unicycle") == dyn.UnicycleParams()
    with pytest.raises(KeyError):
        default.params("ackermann")


def test_fleet_inactive_robots_do_not_move() -> None:
    rng = np.random.default_rng(9)
    n = 12
    fleet = dyn.Fleet.from_specs(_mixed_specs(rng, n))
    s, u = random_state(rng, n), random_u(rng, n)
    active = rng.random(n) < 0.5
    new = fleet.step(s, u, DT, active=active)
    np.testing.assert_array_equal(new[~active], s[~active])
    np.testing.assert_array_equal(new[active], fleet.step(s, u, DT)[active])


def test_fleet_rejects_bad_specs() -> None:
    with pytest.raises(ValueError, match="'boat'"):
        dyn.Fleet(["holonomic", "boat"])
    with pytest.raises(ValueError, match="wheelbase"):
        dyn.Fleet.from_specs([{"model": "holonomic", "wheelbase": 0.3}])
    with pytest.raises(ValueError, match="model"):
        dyn.Fleet.from_specs([{"max_speed": 1.0}])
    with pytest.raises(ValueError, match="wheelbase"):
        dyn.Fleet.from_models(["holonomic", "unicycle"], wheelbase=0.3)
    with pytest.raises(ValueError, match="max_speed"):
        dyn.Fleet.from_models(["holonomic", "unicycle"], max_speed=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="UnicycleParams"):
        dyn.Fleet(["holonomic"], [dyn.UnicycleParams()])
    with pytest.raises(ValueError, match="max_steer"):
        dyn.Fleet.uniform(3, "ackermann", max_steer=2.0)
    with pytest.raises(ValueError, match="robots"):
        dyn.Fleet.uniform(3, "holonomic").step(np.zeros((2, 4)), np.zeros((2, 2)), DT)


@pytest.mark.parametrize(
    ("cls", "name", "value", "allowed"),
    [
        (dyn.HolonomicParams, "max_speed", 0.0, "(0, inf)"),
        (dyn.HolonomicParams, "gain", -1.0, "(0, inf)"),
        (dyn.HolonomicParams, "max_speed", math.inf, "finite"),
        (dyn.UnicycleParams, "max_turn_rate", math.nan, "(0, inf)"),
        (dyn.UnicycleParams, "max_accel", -2.0, "(0, inf]"),
        (dyn.UnicycleParams, "k_heading", 0.0, "(0, inf)"),
        (dyn.AckermannParams, "max_steer", 1.6, "(0, 1.5708)"),
        (dyn.AckermannParams, "wheelbase", -0.3, "(0, inf)"),
        (dyn.AckermannParams, "max_accel", math.inf, "finite"),
        (dyn.AckermannParams, "v_min", np.array([0.5, 0.0]), "(0, inf)"),
        (dyn.AckermannParams, "max_reverse", -0.5, "[0, inf)"),
    ],
)
def test_invalid_params_raise_naming_the_parameter(
    cls: type[dyn.ModelParams], name: str, value: Any, allowed: str
) -> None:
    with pytest.raises(ValueError) as info:
        cls(**{name: value})
    msg = str(info.value)
    assert f"{cls.__name__}.{name} = " in msg
    assert allowed in msg


def test_unlimited_unicycle_acceleration_is_allowed() -> None:
    assert dyn.UnicycleParams(max_accel=math.inf).max_accel == math.inf


@pytest.mark.parametrize("model", list(MODULES))
def test_shape_and_dt_errors(model: str) -> None:
    mod = MODULES[model]
    p = dyn.params_class(model)()
    s = dyn.make_state(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="u_desired"):
        mod.step(s, np.zeros((2, 2)), DT, p)
    with pytest.raises(ValueError, match="state"):
        mod.step(np.zeros((3, 3)), np.zeros((3, 2)), DT, p)
    for dt in (0.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="dt"):
            mod.step(s, np.zeros((3, 2)), dt, p)
    with pytest.raises(ValueError, match="max_speed"):
        cls: Any = dyn.params_class(model)
        bad = cls(max_speed=np.ones(4))
        mod.step(s, np.zeros((3, 2)), DT, bad)
    with pytest.raises(ValueError, match="command"):
        mod.derivative(0.0, s, np.zeros((3, 3)), p)


@pytest.mark.parametrize("model", list(MODULES))
def test_deterministic_and_inputs_untouched(model: str) -> None:
    rng = np.random.default_rng(10)
    n = 30
    p = per_robot_params(model, n, rng)
    s, u = random_state(rng, n), random_u(rng, n)
    s0, u0 = s.copy(), u.copy()
    a = MODULES[model].step(s, u, DT, p)
    b = MODULES[model].step(s, u, DT, p)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(s, s0)
    np.testing.assert_array_equal(u, u0)
    f = dyn.Fleet.uniform(n, model)
    np.testing.assert_array_equal(f.step(s, u, DT), f.step(s, u, DT))


def test_params_are_frozen_comparable_and_subsettable() -> None:
    p = dyn.AckermannParams(max_speed=np.array([1.0, 2.0, 3.0]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.wheelbase = 1.0  # type: ignore[misc]
    assert isinstance(p.max_speed, np.ndarray) and not p.max_speed.flags.writeable
    assert p == dyn.AckermannParams(max_speed=np.array([1, 2, 3]))
    assert p != dyn.AckermannParams()
    sub = p.take([2, 0])
    np.testing.assert_array_equal(sub.max_speed, [3.0, 1.0])
    assert sub.wheelbase == p.wheelbase
    assert dyn.AckermannParams(max_speed=np.float64(1.5)).max_speed == 1.5
    assert type(dyn.AckermannParams(max_speed=np.float64(1.5)).max_speed) is float


@pytest.mark.parametrize("model", ["holonomic", "unicycle", "ackermann"])
def test_each_params_class_names_its_model(model: str) -> None:
    """``KIND`` is how the compiled kernels tell the models apart without importing them."""
    cls = dyn.params_class(model)
    assert cls.KIND == model and cls().KIND == model
    assert cls.STOP_SPEED == dyn.STOP_SPEED
