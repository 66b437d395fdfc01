"""Each vehicle and spacing term written once (swarmband.fields.vehicle, fields.even) computes
in the kernels (lifted, kernels._lift.lift) what NumPy computes over arrays."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from swarmband.fields import vehicle
from swarmband.fields.even import beyond_walls, window_middle
from swarmband.kernels import _core
from swarmband.kernels._core import VehicleTerms
from swarmband.kernels._lift import lift

N = 2000
DTYPES = [(np.float64, 1e-9), (np.float32, 2e-4)]


def _angle_gap(a, b):
    """|a - b| as angles (a wrap at +-pi is no difference)."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    return np.abs(np.angle(np.exp(1j * d)))


def _robots(rng: np.random.Generator):
    """Random states, field vectors (some tiny or zero: the stop speed) and parameters."""
    x, y = rng.normal(0.0, 50.0, (2, N))
    th = rng.uniform(-np.pi, np.pi, N)
    v = rng.uniform(0.0, 2.0, N)
    ux, uy = rng.normal(0.0, 1.5, (2, N))
    ux[:40] *= 1e-9
    ux[40:50] = uy[40:50] = 0.0
    vp = vehicle.VehicleLimits(
        gain=rng.uniform(0.5, 2.0, N), max_speed=rng.uniform(0.5, 3.0, N),
        max_turn=rng.uniform(0.5, 3.0, N), k_heading=rng.uniform(0.5, 4.0, N),
        max_accel=np.where(rng.random(N) < 0.3, np.inf, rng.uniform(0.5, 3.0, N)),
        stop_speed=np.full(N, 1e-6),
    )  # fmt: skip
    return x, y, th, v, ux, uy, vp


@numba.njit
def _wrap_loop(f, a, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i])


@pytest.mark.parametrize(("dtype", "tol"), DTYPES)
def test_wrap(dtype, tol) -> None:
    rng = np.random.default_rng(1)
    a = np.concatenate([rng.uniform(-30.0, 30.0, N), [np.pi, -np.pi, 3 * np.pi, -1e-20, 7.0]])
    a = a.astype(dtype)
    out = np.empty_like(a)
    _wrap_loop(lift(vehicle.wrap), a, out)
    ref = vehicle.wrap(a.astype(np.float64))
    pi = dtype(np.pi)  # (float32: a little above pi)
    assert np.all((out >= -pi) & (out < pi))
    assert np.max(_angle_gap(out, ref)) <= tol * 30
    inside = (a >= -pi) & (a < pi)
    np.testing.assert_array_equal(out[inside], a[inside])  # unchanged, bit for bit
    assert _core.wrap is lift(vehicle.wrap)  # the kernels' wrap is this one


@numba.njit
def _saturated_loop(f, vx, vy, vmax, ox, oy):
    for i in range(vx.shape[0]):
        ox[i], oy[i] = f(vx[i], vy[i], vmax[i])


@numba.njit
def _desired_loop(f, ux, uy, th, gain, vmax, stop, o1, o2):
    for i in range(ux.shape[0]):
        o1[i], o2[i] = f(ux[i], uy[i], th[i], gain[i], vmax[i], stop[i])


@numba.njit
def _ramp_loop(f, v, target, dv, out):
    for i in range(v.shape[0]):
        out[i] = f(v[i], target[i], dv[i])


@pytest.mark.parametrize(("dtype", "tol"), DTYPES)
def test_saturated_desired_speed_heading_and_ramp(dtype, tol) -> None:
    rng = np.random.default_rng(2)
    _, _, th, v, ux, uy, vp = _robots(rng)
    c = [np.asarray(a, dtype) for a in (ux, uy, th, v, *vp)]
    ux32, uy32, th32, v32, gain, vmax, _, _, accel, stop = c
    ox, oy = np.empty_like(ux32), np.empty_like(ux32)
    _saturated_loop(lift(vehicle.saturated), ux32, uy32, vmax, ox, oy)
    rx, ry = vehicle.saturated(ux, uy, vp.max_speed)
    np.testing.assert_allclose(ox, rx, rtol=tol, atol=tol)
    np.testing.assert_allclose(oy, ry, rtol=tol, atol=tol)
    assert np.all(np.hypot(rx, ry) <= vp.max_speed * (1 + 1e-15))
    _desired_loop(lift(vehicle.desired_speed_heading), ux32, uy32, th32, gain, vmax, stop, ox, oy)
    speed, heading = vehicle.desired_speed_heading(ux, uy, th, vp.gain, vp.max_speed, 1e-6)
    np.testing.assert_allclose(ox, speed, rtol=tol, atol=tol)
    assert np.max(_angle_gap(oy, heading)) <= tol
    np.testing.assert_array_equal(heading[40:50], th[40:50])  # stopped: heading kept
    dv = (accel * dtype(0.05)).astype(dtype)
    _ramp_loop(lift(vehicle.ramp), v32, vmax, dv, ox)
    np.testing.assert_allclose(ox, vehicle.ramp(v, vp.max_speed, vp.max_accel * 0.05),
                               rtol=tol, atol=tol)  # fmt: skip


@numba.njit
def _holonomic_loop(f, x, y, th, ux, uy, veh, dt, o):
    for i in range(x.shape[0]):
        vp = VehicleTerms(veh[0, i], veh[1, i], veh[2, i], veh[3, i], veh[4, i], veh[5, i])
        o[0, i], o[1, i], o[2, i], o[3, i] = f(x[i], y[i], th[i], ux[i], uy[i], vp, dt)


@numba.njit
def _unicycle_loop(f, x, y, th, v, ux, uy, veh, dt, o):
    for i in range(x.shape[0]):
        vp = VehicleTerms(veh[0, i], veh[1, i], veh[2, i], veh[3, i], veh[4, i], veh[5, i])
        o[0, i], o[1, i], o[2, i], o[3, i] = f(x[i], y[i], th[i], v[i], ux[i], uy[i], vp, dt)


@numba.njit
def _heading_loop(f, v_des, err, veh, o1, o2):
    for i in range(v_des.shape[0]):
        vp = VehicleTerms(veh[0, i], veh[1, i], veh[2, i], veh[3, i], veh[4, i], veh[5, i])
        o1[i], o2[i] = f(v_des[i], err[i], vp)


def _check_step(got, ref, tol) -> None:
    np.testing.assert_allclose(got[0], ref[0], rtol=tol, atol=tol * 50)  # x, y: |p| ~ 50
    np.testing.assert_allclose(got[1], ref[1], rtol=tol, atol=tol * 50)
    assert np.max(_angle_gap(got[2], ref[2])) <= tol * 10
    np.testing.assert_allclose(got[3], ref[3], rtol=tol, atol=tol)


@pytest.mark.parametrize(("dtype", "tol"), DTYPES)
def test_holonomic_move_is_the_kernels_holonomic_step(dtype, tol) -> None:
    rng = np.random.default_rng(3)
    x, y, th, _, ux, uy, vp = _robots(rng)
    veh = np.stack(vp).astype(dtype)
    got = np.empty((4, N), dtype)
    args = [a.astype(dtype) for a in (x, y, th, ux, uy)]
    _holonomic_loop(_core.holonomic, *args, veh, dtype(0.05), got)
    ref = vehicle.holonomic_move(x, y, th, ux, uy, vp.gain, vp.max_speed, vp.stop_speed, 0.05)
    _check_step(got, ref, tol)
    assert np.all(ref[3] <= vp.max_speed * (1 + 1e-15))


@pytest.mark.parametrize(("dtype", "tol"), DTYPES)
def test_heading_control_and_unicycle_move(dtype, tol) -> None:
    rng = np.random.default_rng(4)
    x, y, th, v, ux, uy, vp = _robots(rng)
    veh = np.stack(vp).astype(dtype)
    err = rng.uniform(-np.pi, np.pi, N)
    o1, o2 = np.empty(N, dtype), np.empty(N, dtype)
    _heading_loop(lift(vehicle.heading_control), v.astype(dtype), err.astype(dtype), veh, o1, o2)
    v_c, omega = vehicle.heading_control(v, err, vp)
    np.testing.assert_allclose(o1, v_c, rtol=tol, atol=tol)
    np.testing.assert_allclose(o2, omega, rtol=tol, atol=tol)
    assert np.all(np.abs(omega) <= vp.max_turn) and np.all(v_c >= 0.0)
    got = np.empty((4, N), dtype)
    args = [a.astype(dtype) for a in (x, y, th, v, ux, uy)]
    _unicycle_loop(_core.unicycle, *args, veh, dtype(0.05), got)
    _check_step(got, vehicle.unicycle_move(x, y, th, v, ux, uy, vp, 0.05), tol)
    assert _core.unicycle is lift(vehicle.unicycle_move)


@numba.njit
def _window_loop(f, g, total, w, na, nb, a_1, b_1, cap, wa, wb, out):
    for r in range(total.shape[0]):
        out[r] = g(f(total[r], w[r], na[r], nb[r], a_1[r], b_1[r], cap[r]), wa[r], wb[r], cap[r])


def test_the_spacing_window_terms() -> None:
    """Delta from a window's sum, one-sided windows and walls included (the compiled
    correction, kernels.spacing, takes it from the same terms)."""
    rng = np.random.default_rng(5)
    n = N
    na, nb = rng.integers(0, 4, (2, n))
    w = np.minimum(na, nb)
    total = rng.normal(0.0, 3.0, n) * (w > 0)
    a_1, b_1 = rng.uniform(0.0, 8.0, (2, n))
    cap = rng.uniform(1.0, 6.0, n)
    wa, wb = rng.uniform(-1.0, 10.0, (2, n))
    out = np.empty(n)
    _window_loop(lift(window_middle), lift(beyond_walls), total, w, na, nb, a_1, b_1, cap, wa,
                 wb, out)  # fmt: skip
    ref = beyond_walls(window_middle(total, w, na, nb, a_1, b_1, cap), wa, wb, cap)
    # the same operations; the kernels' blend, reassociated (fastmath), may round once more
    np.testing.assert_allclose(out, ref, rtol=1e-15, atol=1e-15)
    only_b = (w == 0) & (nb > 0) & (wa >= 0) & (wb >= 0)
    np.testing.assert_array_equal(ref[only_b], 0.5 * np.maximum(cap - b_1, 0.0)[only_b])
    np.testing.assert_array_equal(ref[wa < 0], -cap[wa < 0])
