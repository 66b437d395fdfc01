"""The lifting of term functions into the kernels (kernels/_lift.py)."""

from __future__ import annotations

import math

import numba
import numpy as np

from swarmband.fields.ops import const, exp, select, sigmoid, sigmoid_ratio
from swarmband.kernels._lift import lift


def _pull(d, alpha, dR, kappa):  # a term in the style of fields.ops
    return kappa * sigmoid(alpha * (dR - d))


def _piecewise(d):  # calls another term and every primitive kind
    return select(d > const(1.0, d), _pull(d, 2.0, 1.0, 1.0), exp(-d))


@numba.njit
def _loop(f, a, out):
    for i in range(a.shape[0]):
        out[i] = f(a[i])


def test_a_lifted_term_computes_what_numpy_computes_float64_and_float32():
    a = np.linspace(0.0, 3.0, 301)
    out = np.empty_like(a)
    _loop(lift(_piecewise), a, out)
    np.testing.assert_allclose(out, _piecewise(a), rtol=0, atol=2e-15)  # fexp: a few ulp
    a32, out32 = a.astype(np.float32), np.empty(a.shape, np.float32)
    _loop(lift(_piecewise), a32, out32)  # const keeps float32 float32
    np.testing.assert_allclose(out32, _piecewise(a), rtol=0, atol=1e-6)


def test_lifting_twice_gives_one_dispatcher_and_leaves_the_numpy_function_alone():
    assert lift(_piecewise) is lift(_piecewise)
    assert isinstance(lift(_piecewise), numba.core.registry.CPUDispatcher)
    assert _piecewise.__globals__["select"] is select  # the original still calls NumPy's


def _strength(d, kappa):  # a weight over a distance, as fields.avoid.avoid_strength
    return sigmoid_ratio(-(2.0 * (d - 1.0)), kappa, d)


def test_exact_lifting_takes_libm_exp_and_sigmoid_ratio_divides_once():
    d = np.linspace(0.1, 3.0, 291)
    fast, exact = np.empty_like(d), np.empty_like(d)

    @numba.njit
    def loop2(f, a, out):
        for i in range(a.shape[0]):
            out[i] = f(a[i], 1.5)

    loop2(lift(_strength), d, fast)
    loop2(lift(_strength, exact=True), d, exact)
    assert lift(_strength, exact=True) is not lift(_strength)
    # the kernels' form, one division: num / ((1 + exp(-z)) den), libm's exp where exact
    want = np.array([1.5 / ((1.0 + math.exp(2.0 * (x - 1.0))) * x) for x in d])
    np.testing.assert_array_equal(exact, want)
    np.testing.assert_allclose(fast, want, rtol=4e-15, atol=0)
    np.testing.assert_allclose(_strength(d, 1.5), want, rtol=4e-16, atol=0)
