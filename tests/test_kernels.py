"""Layer 2 (swarmband.kernels): the compiled paths against the NumPy reference.

float64 must agree with ``control`` + ``dynamics`` to 1e-9 relative; float32 within the
bound stated in docs/performance.md (field vectors within 1e-5 absolute, in field units, for
swarms whose |p - c| * alpha stays below ~1e3). Sizes are small: the cost of this file is
Numba's compile time (once per machine, cached).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmband.control import robot_velocity, swarm_velocity
from swarmband.dynamics import (
    AckermannParams,
    Fleet,
    HolonomicParams,
    UnicycleParams,
    ackermann,
    holonomic,
    unicycle,
    wrap_angle,
)
from swarmband.formations import Formation
from swarmband.kernels import (
    DENSE_LIMIT,
    BatchedSwarms,
    FastSwarm,
    choose_search,
    fast_path_supported,
    field,
    pack_formations,
    pack_robot,
    robot_velocity_fast,
    step_batched,
)

RTOL = 1e-9
F32_ABS = 1e-5

TILTED = Formation(R_star=30.0, gamma=0.6, dR_in=3.0, dR_out=4.0, dR_avoid=6.0, kappa=1.3,
                   center=(2.0, -1.0), heading=0.3)
LINE = Formation(shape="line", R_star=40.0, gamma=0.1, dR_in=2.0, dR_out=2.0, dR_avoid=5.0,
                 center=(-3.0, 4.0), heading=-1.1)


def close(a: np.ndarray, b: np.ndarray, rtol: float = RTOL, floor: float = 1e-3) -> float:
    """The worst ``|a - b| / (|b| + floor)`` over rows (vectors, or scalars)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim == 1:
        a, b = a[:, None], b[:, None]
    d = np.linalg.norm(a - b, axis=-1)
    return float(np.max(d / (np.linalg.norm(b, axis=-1) + floor)))


def hard_positions(R: float, rng: np.random.Generator, n_random: int = 400) -> np.ndarray:
    """A lattice of spacing exactly R (pairs exactly at the sensing radius, points on cell
    borders), pairs one ulp inside and outside the radius, coincident robots, and random
    robots."""
    g = np.arange(-4, 5) * R
    lattice = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    base = rng.uniform(-50.0, 50.0, (6, 2))
    near = []
    for b in base:
        near += [b, b + np.array([np.nextafter(R, 0.0), 0.0]),
                 b + np.array([0.0, np.nextafter(R, np.inf)])]
    near.append(base[0])  # a robot at the very position of another
    return np.concatenate([lattice, np.array(near), rng.uniform(-70.0, 70.0, (n_random, 2))])


# --- automatic path choice -------------------------------------------------------------------


def test_choose_search() -> None:
    assert choose_search(DENSE_LIMIT, 20.0) == "dense"
    assert choose_search(DENSE_LIMIT + 1, 20.0) == "cells"
    assert choose_search(10_000, math.inf) == "dense"
    assert choose_search(10, 20.0, "cells") == "cells"
    assert choose_search(10_000, 20.0, "dense") == "dense"
    with pytest.raises(ValueError, match="finite sensing_radius"):
        choose_search(10, math.inf, "cells")
    with pytest.raises(ValueError, match="not allowed"):
        choose_search(10, 1.0, "kdtree")
    p = np.zeros((DENSE_LIMIT + 5, 2))
    p[:, 0] = np.arange(p.shape[0])
    assert FastSwarm(p, TILTED, sensing_radius=5.0).search == "cells"
    assert FastSwarm(p[:20], TILTED, sensing_radius=5.0).search == "dense"


# --- field vectors ---------------------------------------------------------------------------


@pytest.mark.parametrize("search", ["dense", "cells"])
@pytest.mark.parametrize(
    ("formation", "perp", "flow"),
    [(TILTED, True, "front"), (TILTED, False, "back"), (LINE, True, "front")],
)
def test_field_matches_reference(search: str, formation: Formation, perp: bool,
                                 flow: str) -> None:
    rng = np.random.default_rng(1)
    R = 10.0
    p = hard_positions(R, rng)
    ref = swarm_velocity(p, formation, sensing_radius=R, perp=perp, flow=flow)  # type: ignore[arg-type]
    v = field(p, formation, sensing_radius=R, perp=perp, flow=flow,  # type: ignore[arg-type]
              search=search)  # type: ignore[arg-type]
    assert close(v, ref) < RTOL


@pytest.mark.parametrize("search", ["dense", "cells"])
def test_neighbours_exactly_at_the_radius(search: str) -> None:
    """A neighbour at hypot = R is sensed, one an ulp beyond is not (control.sense's rule);
    dR_avoid = R makes either mistake an error of about kappa / 2."""
    R = 8.0
    f = TILTED.replace(dR_avoid=R, kappa=1.0)
    rng = np.random.default_rng(2)
    p = hard_positions(R, rng, n_random=200)
    ref = swarm_velocity(p, f, sensing_radius=R)
    assert close(field(p, f, sensing_radius=R, search=search), ref) < RTOL  # type: ignore[arg-type]
    # the far one of each ulp pair really is outside
    assert np.hypot(np.nextafter(R, np.inf), 0.0) > R


def test_infinite_radius_and_clustered_swarm() -> None:
    rng = np.random.default_rng(3)
    p = rng.normal(0.0, 3.0, (150, 2))  # many robots per cell
    ref = swarm_velocity(p, TILTED)
    assert close(field(p, TILTED), ref) < RTOL
    ref = swarm_velocity(p, TILTED, sensing_radius=2.5)
    assert close(field(p, TILTED, sensing_radius=2.5, search="cells"), ref) < RTOL


def test_far_outlier_and_regrid() -> None:
    """A robot far away makes the grid coarser; the results stay exact."""
    rng = np.random.default_rng(4)
    p = rng.uniform(-40.0, 40.0, (300, 2))
    p[0] = (5e5, -3e5)
    ref = swarm_velocity(p, TILTED, sensing_radius=6.0)
    assert close(field(p, TILTED, sensing_radius=6.0, search="cells"), ref) < RTOL


@pytest.mark.parametrize("search", ["dense", "cells"])
def test_float32_within_bound(search: str) -> None:
    rng = np.random.default_rng(5)
    R = 10.0
    p = hard_positions(R, rng).astype(np.float32).astype(np.float64)
    ref = swarm_velocity(p, TILTED, sensing_radius=R)
    v = field(p, TILTED, sensing_radius=R, dtype=np.float32, search=search)  # type: ignore[arg-type]
    assert np.max(np.abs(v - ref)) < F32_ABS


# --- steps -----------------------------------------------------------------------------------


def random_state(n: int, rng: np.random.Generator, spread: float = 60.0) -> np.ndarray:
    s = np.zeros((n, 4))
    s[:, :2] = rng.uniform(-spread, spread, (n, 2))
    s[:, 2] = rng.uniform(-math.pi, math.pi, n)
    s[:, 3] = rng.uniform(0.0, 1.5, n)
    return s


def same_state(a: np.ndarray, b: np.ndarray, tol: float = RTOL) -> None:
    assert close(a[:, :2], b[:, :2]) < tol
    assert np.max(np.abs(wrap_angle(a[:, 2] - b[:, 2]))) < 10 * tol
    assert np.max(np.abs(a[:, 3] - b[:, 3])) < tol


VEHICLES = [
    HolonomicParams(gain=1.3, max_speed=1.5),
    UnicycleParams(gain=1.0, max_speed=2.0, max_turn_rate=1.5, k_heading=2.5, max_accel=1.0),
    UnicycleParams(),
]


@pytest.mark.parametrize("search", ["dense", "cells"])
@pytest.mark.parametrize("vehicle", VEHICLES, ids=["holonomic", "unicycle-accel", "unicycle"])
def test_step_matches_reference(search: str, vehicle: HolonomicParams | UnicycleParams) -> None:
    rng = np.random.default_rng(6)
    R = 12.0
    state = random_state(300, rng)
    model = holonomic if isinstance(vehicle, HolonomicParams) else unicycle
    fs = FastSwarm(state, TILTED, vehicle=vehicle, sensing_radius=R, search=search)  # type: ignore[arg-type]
    ref = state
    center, heading = np.array(TILTED.center), TILTED.heading
    vel = np.array([0.8, -0.3])
    for k in range(6):  # a moving, turning centre with feedforward
        center = center + vel * 0.1
        heading += 0.02
        f = TILTED.replace(center=tuple(center), heading=heading)
        u = swarm_velocity(ref[:, :2], f, sensing_radius=R) + vel / vehicle.gain
        ref = model.step(ref, u, 0.1, vehicle)  # type: ignore[arg-type]
        fs.step(0.1, center=center, heading=heading, center_velocity=vel)
        same_state(fs.state, ref, tol=RTOL * (k + 1))


def test_float32_step_within_bound() -> None:
    rng = np.random.default_rng(7)
    state = random_state(200, rng)
    state = state.astype(np.float32).astype(np.float64)
    vehicle = HolonomicParams()
    u = swarm_velocity(state[:, :2], TILTED, sensing_radius=10.0)
    ref = holonomic.step(state, u, 0.05, vehicle)
    fs = FastSwarm(state, TILTED, vehicle=vehicle, sensing_radius=10.0, dtype=np.float32,
                   search="cells")
    fs.step(0.05)
    s = fs.state
    # positions: the field error times dt, plus float32 rounding of coordinates of ~60 m
    assert np.max(np.abs(s[:, :2] - ref[:, :2])) < 1e-5
    assert np.max(np.abs(s[:, 3] - ref[:, 3])) < 2 * F32_ABS


def test_dense_and_cells_agree_over_many_steps() -> None:
    rng = np.random.default_rng(8)
    state = random_state(250, rng, spread=40.0)
    a = FastSwarm(state, TILTED, sensing_radius=9.0, search="dense")
    b = FastSwarm(state, TILTED, sensing_radius=9.0, search="cells")
    for _ in range(40):  # past a re-sort of the cell list
        a.step(0.1)
        b.step(0.1)
    same_state(b.state, a.state, tol=1e-8)


# --- batched swarms --------------------------------------------------------------------------


def batch(rng: np.random.Generator, B: int) -> tuple[list[Formation], np.ndarray]:
    forms = [
        Formation(
            shape="line" if b % 5 == 0 else "ellipse",
            R_star=rng.uniform(5.0, 20.0), gamma=rng.uniform(0.4, 1.5), dR_in=1.0,
            dR_out=rng.uniform(1.0, 3.0), dR_avoid=rng.uniform(1.0, 5.0),
            kappa=rng.uniform(0.5, 2.0), epsilon=10 ** rng.uniform(-4, -2),
            center=tuple(rng.uniform(-10.0, 10.0, 2)), heading=rng.uniform(-3.0, 3.0),
        )
        for b in range(B)
    ]
    return forms, rng.uniform(3.0, 30.0, B)


def batched_start(rng: np.random.Generator, B: int, n: int,
                  spread: float) -> tuple[list[Formation], np.ndarray, np.ndarray, np.ndarray]:
    """B random formations (:func:`batch`), packed, and a random start ``[B, n, 4]`` each."""
    forms, radius = batch(rng, B)
    pk = pack_formations(forms, sensing_radius=radius)
    state = np.stack([random_state(n, rng, spread=spread) for _ in range(B)])
    return forms, radius, pk, state


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_batched_equals_separate_runs(dtype: type) -> None:
    rng = np.random.default_rng(9)
    B, n = 37, 10
    forms, radius, pk, state = batched_start(rng, B, n, spread=25.0)
    vel = rng.uniform(-1.0, 1.0, (B, 2))
    bs = BatchedSwarms(state, pk, dtype=dtype)
    v = bs.velocities()
    for _ in range(5):
        bs.step(0.05, center_velocity=vel)
    for b in range(B):
        ref = swarm_velocity(state[b, :, :2].astype(dtype).astype(np.float64), forms[b],
                             sensing_radius=radius[b])
        fs = FastSwarm(state[b], forms[b], sensing_radius=radius[b], search="dense",
                       dtype=dtype)
        for _ in range(5):
            fs.step(0.05, center_velocity=vel[b])
        if dtype == np.float64:
            assert close(v[b], ref) < RTOL
            same_state(bs.state[b], fs.state, tol=1e-12)
        else:
            assert np.max(np.abs(v[b] - ref)) < F32_ABS
            assert np.max(np.abs(bs.state[b][:, :2] - fs.state[:, :2])) < 1e-4


@pytest.mark.parametrize("parallel", [False, True])
def test_batched_swarms_of_several_tasks_equal_separate_runs(parallel: bool) -> None:
    """More swarms than one task holds (SWARMS_PER_TASK = 128; the last task partial), unicycles:
    every swarm of every task steps as it does alone (a task's swarm offset is where the
    kernels index by an unsigned offset)."""
    rng = np.random.default_rng(14)
    B, n = 300, 4
    forms, radius, pk, state = batched_start(rng, B, n, spread=25.0)
    vehicle = UnicycleParams(max_speed=2.0, max_turn_rate=1.5)
    bs = BatchedSwarms(state, pk, vehicle=vehicle, parallel=parallel)
    bs.run(4, 0.05)
    for b in range(B):
        fs = FastSwarm(state[b], forms[b], vehicle=vehicle, sensing_radius=radius[b],
                       search="dense")
        fs.run(4, 0.05)
        same_state(bs.state[b], fs.state, tol=1e-12)


@pytest.mark.parametrize("parallel", [False, True])
def test_batched_ackermann_cars_step_as_the_numpy_model_under_their_field(parallel: bool) -> None:
    """Ackermann cars in BatchedSwarms (the kernel that has cars, float64): each swarm's step
    is ``dynamics.ackermann.step`` under the field vectors ``velocities()`` gives, and every
    swarm of several tasks does so (SWARMS_PER_TASK = 128)."""
    rng = np.random.default_rng(21)
    B, n = 200, 5
    _, _, pk, state = batched_start(rng, B, n, spread=25.0)
    cars = AckermannParams(max_reverse=0.5, gain=2.0)
    bs = BatchedSwarms(state, pk, vehicle=cars, parallel=parallel)
    for _ in range(3):
        before, u = bs.state, bs.velocities()
        bs.step(0.05)
        for b in range(B):
            same_state(bs.state[b], ackermann.step(before[b], u[b], 0.05, cars), tol=1e-12)
    with pytest.raises(ValueError, match="float64"):
        BatchedSwarms(state, pk, vehicle=cars, dtype=np.float32)


def test_batched_moving_centres_and_function_form() -> None:
    rng = np.random.default_rng(10)
    B, n = 12, 6
    forms, radius, pk, state = batched_start(rng, B, n, spread=20.0)
    centers = rng.uniform(-5.0, 5.0, (B, 2))
    headings = rng.uniform(-1.0, 1.0, B)
    out = step_batched(state, pk, 0.1, center=centers, heading=headings)
    for b in range(B):
        f = forms[b].replace(center=tuple(centers[b]), heading=headings[b])
        u = swarm_velocity(state[b, :, :2], f, sensing_radius=radius[b])
        same_state(out[b], holonomic.step(state[b], u, 0.1, HolonomicParams()))


# --- one robot's call ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("formation", "perp", "flow"),
    [(TILTED, True, "front"), (TILTED, False, "back"), (LINE, True, "front")],
)
def test_robot_velocity_fast(formation: Formation, perp: bool, flow: str) -> None:
    rng = np.random.default_rng(11)
    R = 12.0
    pk = pack_robot(formation, sensing_radius=R, perp=perp, flow=flow)  # type: ignore[arg-type]
    for _ in range(100):
        p = rng.uniform(-60.0, 60.0, 2)
        nb = p + rng.uniform(-18.0, 18.0, (10, 2))
        nb[0] = p  # itself
        nb[1] = p + np.array([R, 0.0])  # exactly at the radius
        ref = robot_velocity(p, nb, formation, sensing_radius=R, perp=perp, flow=flow)  # type: ignore[arg-type]
        got = np.array(robot_velocity_fast(p, nb, pk))
        assert np.max(np.abs(got - ref)) <= 1e-12 * max(1.0, float(np.linalg.norm(ref)))
    alone = robot_velocity((1.0, 2.0), np.zeros((0, 2)), formation, perp=perp, flow=flow)  # type: ignore[arg-type]
    got = robot_velocity_fast((1.0, 2.0), [], pack_robot(formation, perp=perp, flow=flow))  # type: ignore[arg-type]
    assert np.max(np.abs(np.array(got) - alone)) <= 1e-12


# --- the engine's step ---------------------------------------------------------------------


def test_fast_path_supported() -> None:
    assert fast_path_supported(Fleet.uniform(4, "unicycle", max_speed=1.8))
    assert not fast_path_supported(Fleet.from_models(["holonomic", "ackermann"]))


# --- the thread pool -------------------------------------------------------------------------


def test_parallel_and_serial_kernels_agree() -> None:
    """The thread-pool kernels (used from PARALLEL_MIN robots) give the serial results, to the
    last bit (``_jit.twins`` compiles both from one function)."""
    rng = np.random.default_rng(13)
    state = random_state(1500, rng, spread=120.0)
    a = FastSwarm(state, TILTED, sensing_radius=9.0, search="cells", parallel=False)
    b = FastSwarm(state, TILTED, sensing_radius=9.0, search="cells", parallel=True)
    for _ in range(20):
        a.step(0.1)
        b.step(0.1)
    assert np.array_equal(b.state, a.state)  # (one compiled block, a stable sort)
    forms, radius = batch(rng, 40)
    pk = pack_formations(forms, sensing_radius=radius)
    s = np.stack([random_state(10, rng, spread=25.0) for _ in range(40)])
    bs = [BatchedSwarms(s, pk, parallel=par) for par in (False, True)]
    for x in bs:
        x.run(3, 0.05)
    assert np.array_equal(bs[0].state, bs[1].state)


# --- coincident robots: the tie-break of E23 -------------------------------------------------


def coincident_swarm(rng: np.random.Generator, n: int = 200, spread: float = 40.0) -> np.ndarray:
    """Random robots with groups of 2 to 6 at exactly one point each."""
    p = rng.uniform(-spread, spread, (n, 2))
    k = 0
    for size in (2, 3, 4, 6, 2):
        p[k:k + size] = p[k]
        k += size
    return p[rng.permutation(n)]  # the groups scattered over the robot order


@pytest.mark.parametrize("dtype, bound", [(np.float64, 2e-15), (np.float32, 3e-7)])
def test_fexp_against_numpy(dtype: type, bound: float) -> None:
    """The vectorisable exp is NumPy's to its stated relative error over the clamped range
    (float64 [-460, 460], float32 [-50, 50]), and exactly 1 at 0."""
    import numba

    from swarmband.kernels._fastmath import fexp
    from swarmband.kernels._jit import FASTMATH

    @numba.njit(fastmath=FASTMATH, error_model="numpy")  # (as the kernels that inline it)
    def many(x: np.ndarray) -> np.ndarray:
        out = np.empty_like(x)
        for k in range(x.shape[0]):
            out[k] = fexp(x[k])
        return out

    top = 460.0 if dtype == np.float64 else 50.0
    rng = np.random.default_rng(21)
    x = np.r_[rng.uniform(-top, top, 200_000), rng.uniform(-1.0, 1.0, 100_000),
              np.linspace(-top, top, 100_001), 0.0].astype(dtype)
    ref = np.exp(x.astype(np.longdouble))
    got = many(x).astype(np.longdouble)
    assert float(np.max(np.abs(got - ref) / ref)) <= bound
    assert many(np.zeros(1, dtype=dtype))[0] == 1.0


@pytest.mark.parametrize("dtype, bound", [(np.float64, 1e-15), (np.float32, 5e-7)])
def test_fatan2_against_numpy(dtype: type, bound: float) -> None:
    """The branch-free atan2 is NumPy's to its bound (radians) for directions all round and
    lengths from 1e-13 to 1e13, the axes and diagonals included."""
    import numba

    from swarmband.kernels._jit import FASTMATH
    from swarmband.kernels._lift import fatan2

    @numba.njit(fastmath=FASTMATH, error_model="numpy")  # (as the kernels that inline it)
    def many(y: np.ndarray, x: np.ndarray) -> np.ndarray:
        out = np.empty_like(x)
        for k in range(x.shape[0]):
            out[k] = fatan2(y[k], x[k])
        return out

    rng = np.random.default_rng(22)
    a = np.r_[rng.uniform(-np.pi, np.pi, 200_000), np.arange(-4, 5) * np.pi / 4]
    r = np.exp(rng.uniform(-30.0, 30.0, a.size))
    x = (r * np.cos(a)).astype(dtype)
    y = (r * np.sin(a)).astype(dtype)
    ref = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    err = np.abs(many(y, x) - ref)
    err = np.minimum(err, np.abs(err - 2.0 * np.pi))  # -pi and +pi are one direction
    assert float(err.max()) <= bound


@pytest.mark.parametrize("top", [4.0, 1e3])
def test_fsincos_against_numpy(top: float) -> None:
    """The branch-free sin and cos are NumPy's to 2.3e-16 (absolute) for angles up to 1e3
    rad, the multiples of pi / 4 included, float32 angles too, inside a loop compiled with the
    kernels' fast-math flags (which would re-associate its rounding away if they reached it)."""
    import numba

    from swarmband.kernels._fastmath import fsincos
    from swarmband.kernels._jit import FASTMATH

    @numba.njit(fastmath=FASTMATH, error_model="numpy")  # (as the kernels that inline it)
    def many(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.empty_like(a)
        co = np.empty_like(a)
        for k in range(a.shape[0]):
            s[k], co[k] = fsincos(a[k])
        return s, co

    rng = np.random.default_rng(23)
    a = np.r_[rng.uniform(-top, top, 200_000), np.arange(-8, 9) * np.pi / 4, 0.0, -0.0]
    s, co = many(a)
    assert float(np.max(np.abs(s - np.sin(a)))) <= 2.3e-16
    assert float(np.max(np.abs(co - np.cos(a)))) <= 2.3e-16
    a32 = a[:10_000].astype(np.float32)
    s32, c32 = many(a32)
    assert s32.dtype == np.float32
    assert float(np.max(np.abs(s32 - np.sin(a32.astype(np.float64))))) <= 3e-8
    assert float(np.max(np.abs(c32 - np.cos(a32.astype(np.float64))))) <= 3e-8


def test_tie_unit_is_tie_direction() -> None:
    """The compiled hash and angle are the NumPy ones (integer arithmetic, bit for bit)."""
    import numba

    from swarmband.fields import tie_direction
    from swarmband.kernels._core import tie_unit

    @numba.njit
    def units(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        out = np.empty((i.shape[0], 2))
        for k in range(i.shape[0]):
            out[k, 0], out[k, 1] = tie_unit(i[k], j[k])
        return out

    rng = np.random.default_rng(20)
    i = np.r_[np.arange(20), rng.integers(-2**40, 2**40, 500)]
    j = np.r_[np.arange(20)[::-1], rng.integers(-2**40, 2**40, 500)]
    np.testing.assert_allclose(units(i, j), tie_direction(i, j), rtol=0, atol=1e-15)


@pytest.mark.parametrize("search", ["dense", "cells"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_coincident_robots_match_the_reference(search: str, dtype: type) -> None:
    rng = np.random.default_rng(21)
    p = coincident_swarm(rng).astype(dtype).astype(np.float64)
    R = 9.0
    ref = swarm_velocity(p, TILTED, sensing_radius=R)
    v = field(p, TILTED, sensing_radius=R, search=search, dtype=dtype)  # type: ignore[arg-type]
    if dtype == np.float64:
        assert close(v, ref) < RTOL
    else:
        assert np.max(np.abs(v - ref)) < F32_ABS
    # and the tie-break did act: without it the coincident robots' vectors differ by ~kappa
    alone = swarm_velocity(p + rng.normal(0.0, 1e-3, p.shape), TILTED, sensing_radius=R)
    assert np.max(np.abs(v - alone)) > 0.1


def test_coincident_robots_after_the_cell_list_resorts() -> None:
    """The cell list keeps the robots sorted by cell: their ids must follow them."""
    rng = np.random.default_rng(22)
    p = coincident_swarm(rng, n=300)
    state = np.zeros((300, 4))
    state[:, :2] = p
    fs = FastSwarm(state, TILTED, sensing_radius=8.0, search="cells")
    assert not np.array_equal(fs.ids, np.arange(300))  # stored in cell order
    assert close(fs.velocities(), swarm_velocity(p, TILTED, sensing_radius=8.0)) < RTOL
    ref = state
    for _ in range(4):
        u = swarm_velocity(ref[:, :2], TILTED, sensing_radius=8.0)
        ref = holonomic.step(ref, u, 0.1, HolonomicParams())
        fs.step(0.1)
    same_state(fs.state, ref, tol=1e-8)
    gap = np.hypot(*(fs.positions[:, None] - fs.positions[None]).transpose(2, 0, 1))
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > 0.01  # the groups came apart


def test_fast_swarm_ids_give_the_reference_with_those_ids() -> None:
    from swarmband.control import sense
    from swarmband.fields import combined_field

    rng = np.random.default_rng(23)
    p = coincident_swarm(rng, n=40, spread=15.0)
    ids = rng.permutation(1000)[:40]
    mask = sense(p, 7.0)
    ref = combined_field(p, TILTED.center, TILTED.heading, TILTED.field_params(), p, mask,
                         p_ids=ids, q_ids=ids)
    for search in ("dense", "cells"):
        fs = FastSwarm(p, TILTED, sensing_radius=7.0, search=search, ids=ids)  # type: ignore[arg-type]
        assert close(fs.velocities(), ref) < RTOL
    with pytest.raises(ValueError, match="distinct"):
        FastSwarm(p, TILTED, ids=np.zeros(40, dtype=int))


def test_batched_coincident_robots_match_the_reference() -> None:
    rng = np.random.default_rng(24)
    B, n = 9, 8
    forms, radius, pk, state = batched_start(rng, B, n, spread=20.0)
    state[:, 1, :2] = state[:, 0, :2]
    state[:, 5, :2] = state[:, 0, :2]
    state[:, 7, :2] = state[:, 3, :2]
    v = BatchedSwarms(state, pk).velocities()
    for b in range(B):
        assert close(v[b], swarm_velocity(state[b, :, :2], forms[b], sensing_radius=radius[b])) \
            < RTOL


def test_robot_velocity_fast_with_ids() -> None:
    rng = np.random.default_rng(25)
    pk = pack_robot(TILTED, sensing_radius=12.0)
    for _ in range(30):
        p = rng.uniform(-40.0, 40.0, 2)
        nb = p + rng.uniform(-10.0, 10.0, (6, 2))
        nb[[1, 4]] = p  # two neighbours at the robot's very position
        ids = rng.permutation(50)[:6]
        me = int(rng.integers(50, 60))
        ref = robot_velocity(p, nb, TILTED, sensing_radius=12.0, robot_id=me, neighbour_ids=ids)
        got = robot_velocity_fast(p, nb, pk, robot_id=me, neighbour_ids=ids)
        assert close(np.array(got)[None], ref[None]) < RTOL
        without = robot_velocity(p, nb, TILTED, sensing_radius=12.0)
        assert close(np.array(robot_velocity_fast(p, nb, pk))[None], without[None]) < RTOL
