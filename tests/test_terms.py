"""Each physics term, written once in swarmband.fields: NumPy's evaluation of it against the
kernels' (kernels._lift.lift), over random inputs, float64 and float32."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from swarmband.fields import s_avoid, tie_direction
from swarmband.fields.avoid import avoid_strength, avoid_strength_sqrt, tie_unit
from swarmband.fields.combined import band_field, feedforward, line_pull, steering
from swarmband.fields.limiting import (
    band_weight,
    inner_limit,
    outer_limit,
    perp_weight,
    side_sign,
)
from swarmband.fields.params import BandTerms
from swarmband.kernels._core import pair_factor, s_avoid_zero
from swarmband.kernels._core import tie_unit as kernel_tie_unit
from swarmband.kernels._lift import lift

N = 4000
# float64: fexp is a few ulp from NumPy's exp; float32: float32's resolution (against NumPy
# on the same float32 inputs).
ATOL = {np.float64: 1e-14, np.float32: 1e-5}
RTOL = {np.float64: 1e-14, np.float32: 1e-5}
DTYPES = [np.float64, np.float32]


@numba.njit
def _map2(f, a, b, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i], b[i])


@numba.njit
def _map3(f, a, b, c, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i], b[i], c[i])


@numba.njit
def _map4(f, a, b, c, d, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i], b[i], c[i], d[i])


@numba.njit
def _map5(f, a, b, c, d, e, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i], b[i], c[i], d[i], e[i])


@numba.njit
def _field(f, r, y, nx, ny, t, ox, oy):
    for i in range(r.shape[0]):
        ox[i], oy[i] = f(r[i], y[i], nx[i], ny[i], t)


@numba.njit
def _line(f, r, nx, ny, t, ox, oy):
    for i in range(r.shape[0]):
        ox[i], oy[i] = f(r[i], nx[i], ny[i], t)


_MAPS = {2: _map2, 3: _map3, 4: _map4, 5: _map5}  # by the term's number of arguments


def _kernel(term, *args, dtype=np.float64):
    """The lifted term over the arrays ``args`` (cast to dtype), elementwise."""
    a = [np.ascontiguousarray(x, dtype=dtype) for x in args]
    out = np.empty(a[0].shape, dtype=dtype)
    _MAPS[len(a)](lift(term), *a, out)
    return out


def _check(term, *args, dtype):
    """NumPy's evaluation (float64) against the kernels' (dtype), and the term must not be
    constant over the inputs (a test that could not fail)."""
    ref = term(*[np.asarray(x, dtype=dtype).astype(np.float64) for x in args])
    assert np.ptp(ref) > 0.1
    np.testing.assert_allclose(_kernel(term, *args, dtype=dtype), ref, rtol=0,
                               atol=ATOL[dtype])


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _band_inputs(rng, n=N):
    """Random limiting-function inputs: r across the band and far from it."""
    R = rng.uniform(2.0, 40.0, n)
    dr_in, dr_out = rng.uniform(0.3, 5.0, n), rng.uniform(0.3, 5.0, n)
    r = np.abs(R + rng.normal(0.0, 3.0, n) * (dr_in + dr_out))
    a_in, a_out = 4.6 / dr_in, 4.6 / dr_out
    return r, R, dr_in, dr_out, a_in, a_out


@pytest.mark.parametrize("dtype", DTYPES)
def test_inner_limit_S_in_12(dtype):
    r, R, dr_in, _, a_in, _ = _band_inputs(_rng(1))
    _check(inner_limit, r, a_in, R - dr_in, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_outer_limit_S_out_13(dtype):
    r, R, _, dr_out, _, a_out = _band_inputs(_rng(2))
    _check(outer_limit, r, a_out, R + dr_out, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_band_weight_W_14_17(dtype):
    r, R, dr_in, dr_out, a_in, a_out = _band_inputs(_rng(3))
    _check(band_weight, r, a_in, R - dr_in, a_out, R + dr_out, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_perp_weight_N_perp_20(dtype):
    r, R, dr_in, dr_out, _, _ = _band_inputs(_rng(4))
    with np.errstate(over="ignore"):
        _check(perp_weight, r, R, 3.0 / dr_in**2, 3.0 / dr_out**2, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_side_sign_SGN_21(dtype):
    rng = _rng(5)
    y = rng.normal(0.0, 10.0, N)
    y[:10] = 0.0  # SGN(0) = 0 on both sides
    _check(side_sign, y, rng.uniform(0.05, 5.0, N), dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("term", [avoid_strength, avoid_strength_sqrt], ids=["distance", "sqrt"])
def test_avoid_strength_S_avoid_25_every_reading(term, dtype):
    rng = _rng(6)
    dR = rng.uniform(0.5, 4.0, N)
    kappa = rng.uniform(0.5, 3.0, N)
    r = rng.uniform(0.0, 3.0, N) * dR * (dR if term is avoid_strength_sqrt else 1.0)
    alpha = np.log((kappa - 0.01) / 0.01) / dR
    # the "uncentred" reading is the distance one with dR_avoid = 0
    dR[: N // 4] = 0.0
    per = np.where(rng.random(N) < 0.5, 1.0, rng.uniform(0.5, 2.0, N))  # 1: S_avoid itself
    _check(term, r, alpha, dR, kappa, per, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_pair_factor_is_S_avoid_over_the_distance(dtype):
    """The kernels' per-pair factor, a thin wrapper of the lifted S_avoid term."""
    rng = _rng(7)
    d = rng.uniform(0.05, 8.0, N)

    @numba.njit
    def run(d2, out, kappa, alpha, dR):
        for i in range(d2.shape[0]):
            out[i] = pair_factor(d2[i], (kappa, alpha, dR))

    out = np.empty(N, dtype=dtype)
    one = dtype(1.0)
    d2 = (d * d).astype(dtype)
    run(d2, out, one, dtype(2.9), dtype(2.0))
    dd = np.sqrt(d2.astype(np.float64))
    ref = s_avoid(dd, float(dtype(2.9)), 2.0, 1.0) / dd
    np.testing.assert_allclose(out, ref, rtol=RTOL[dtype], atol=0)


def test_s_avoid_zero_is_S_avoid_at_contact():
    rng = _rng(8)
    alpha, dR, kappa = rng.uniform(0.5, 5, 50), rng.uniform(0.5, 4, 50), rng.uniform(0.5, 3, 50)

    @numba.njit
    def run(a, d, k, out):
        for i in range(a.shape[0]):
            out[i] = s_avoid_zero(a[i], d[i], k[i])

    out = np.empty(50)
    run(alpha, dR, kappa, out)
    np.testing.assert_allclose(out, s_avoid(0.0, alpha, dR, kappa), rtol=1e-15, atol=0)


def _terms(rng, n, dtype):
    """A BandTerms record of scalars (as the kernels load one per formation) and matching
    ``[n]`` inputs."""
    R, dr_in, dr_out = 12.0, 1.5, 2.5
    t = BandTerms(*(dtype(v) for v in (4.6 / dr_in, R - dr_in, 4.6 / dr_out, R + dr_out, R,
                                       3.0 / dr_in**2, 3.0 / dr_out**2, -1.0)))
    ang = rng.uniform(-np.pi, np.pi, n)
    r = np.abs(R + rng.normal(0.0, 4.0, n))
    return t, r, r * np.sin(ang) * 0.7, np.cos(ang), np.sin(ang)


@pytest.mark.parametrize("dtype", DTYPES)
def test_band_field_formation_field_23(dtype):
    t, r, y, nx, ny = _terms(_rng(9), N, dtype)
    r, y, nx, ny = (v.astype(dtype).astype(np.float64) for v in (r, y, nx, ny))
    t64 = BandTerms(*(float(v) for v in t))
    with np.errstate(over="ignore"):
        ref = band_field(r, y, nx, ny, t64)
    assert np.ptp(ref[0]) > 0.1 and np.ptp(ref[1]) > 0.1
    a = [np.ascontiguousarray(v, dtype=dtype) for v in (r, y, nx, ny)]
    ox, oy = np.empty(N, dtype), np.empty(N, dtype)
    _field(lift(band_field), *a, t, ox, oy)
    np.testing.assert_allclose(ox, ref[0], rtol=0, atol=ATOL[dtype])
    np.testing.assert_allclose(oy, ref[1], rtol=0, atol=ATOL[dtype])


@pytest.mark.parametrize("dtype", DTYPES)
def test_line_pull_line_field_30(dtype):
    t, r, _, nx, ny = _terms(_rng(10), N, dtype)
    r, nx, ny = (v.astype(dtype).astype(np.float64) for v in (r, nx, ny))
    ref = line_pull(r, nx, ny, BandTerms(*(float(v) for v in t)))
    assert np.ptp(ref[0]) > 0.1
    a = [np.ascontiguousarray(v, dtype=dtype) for v in (r, nx, ny)]
    ox, oy = np.empty(N, dtype), np.empty(N, dtype)
    _line(lift(line_pull), *a, t, ox, oy)
    np.testing.assert_allclose(ox, ref[0], rtol=0, atol=ATOL[dtype])
    np.testing.assert_allclose(oy, ref[1], rtol=0, atol=ATOL[dtype])


@pytest.mark.parametrize("dtype", DTYPES)
def test_steering_sum_28_with_feedforward(dtype):
    rng = _rng(11)
    f, a, o, v = (rng.normal(size=N) for _ in range(4))
    gain = rng.uniform(0.5, 2.0, N)
    _check(feedforward, v, gain, dtype=dtype)
    # exact: additions in one order on both sides (float32: of float32 inputs)
    args = [x.astype(dtype) for x in (f, a, o, feedforward(v, gain))]
    np.testing.assert_array_equal(_kernel(steering, *args, dtype=dtype), steering(*args))
    # in the order (28) names them: the field, the members, the obstacles, the feedforward
    np.testing.assert_array_equal(steering(*args), ((args[0] + args[1]) + args[2]) + args[3])


def test_tie_unit_tie_break_E23():
    rng = _rng(12)
    i = rng.integers(-(2**62), 2**62, N)
    j = rng.integers(-(2**62), 2**62, N)
    i[:100] = rng.integers(-5, 50, 100)
    j[:100] = rng.integers(-5, 50, 100)
    j[100:110] = i[100:110]  # i == j: the sign +1

    @numba.njit
    def run(f, a, b, ox, oy):
        for k in range(a.shape[0]):
            ox[k], oy[k] = f(a[k], b[k])

    ox, oy = np.empty(N), np.empty(N)
    run(lift(tie_unit), i, j, ox, oy)
    ref = tie_direction(i, j)
    # the hash is bit for bit; libm's cos, sin against NumPy's: an ulp
    np.testing.assert_allclose(np.stack([ox, oy], -1), ref, rtol=0, atol=1e-15)
    kx, ky = np.empty(N), np.empty(N)
    run(kernel_tie_unit, i, j, kx, ky)  # the kernels' wrapper (ids as int64)
    np.testing.assert_allclose(np.stack([kx, ky], -1), ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.hypot(ref[:, 0], ref[:, 1]), 1.0, rtol=1e-15)
    other = i != j
    np.testing.assert_array_equal(tie_direction(j, i)[other], -ref[other])
