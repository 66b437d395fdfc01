"""Fast, vectorisable arithmetic for the kernels: dtype-generic constants, exp, sin and cos.

The kernels are written once and compiled for float64 and float32 arrays. A bare literal
such as ``0.5`` is a float64 in Numba and would promote float32 arithmetic to float64, so
constants go through :func:`c`, which takes the type of its second argument.

``fexp`` is the one transcendental that dominates the step: glibc's ``exp`` is an opaque call
that stops LLVM from vectorising the loop it sits in (4.6 ns per sigmoid here), while the
polynomial below vectorises (1.0 ns) to 1.2e-15 relative (float64). It and :func:`fsincos`
are compiled with the fast-math flag ``contract`` only (the kernels add ``reassoc`` and
``nsz``): LLVM keeps fast-math flags per instruction when it inlines them, and their
``(x + 1.5 * 2^52) - 1.5 * 2^52`` rounding and Cody-Waite reduction must not be
re-associated.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic, lower_builtin, overload, type_callable

_EXACT = {"contract"}

# --- dtype-generic constants ---------------------------------------------------------------


def c(value: float, like: Any) -> Any:
    """``value`` as a scalar of ``like``'s float type (float32 or float64), inside kernels."""
    return type(like)(value)


@type_callable(c)
def _type_c(context: Any) -> Any:
    def typer(value: Any, like: Any) -> Any:
        if isinstance(like, types.Float) and like.bitwidth == 32:
            return types.float32
        return types.float64

    return typer


@lower_builtin(c, types.Number, types.Number)  # type: ignore[untyped-decorator,no-untyped-call]
def _lower_c(context: Any, builder: Any, sig: Any, args: Any) -> Any:
    # A cast lowered in place, like a built-in (an ``inline="always"`` overload copied its IR
    # at every one of the kernels' hundreds of constants, a good part of their compile time).
    return context.cast(builder, args[0], sig.args[0], sig.return_type)


# --- bit casts (2**k, sort keys) ----------------------------------------------------------------


def _bit_cast(to: Any, frm: Any) -> Any:
    """An intrinsic that reads the bits of a ``frm`` number as a ``to`` number."""

    @intrinsic
    def cast(typingctx: Any, x: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.bitcast(args[0], context.get_value_type(to))

        return to(frm), codegen

    return cast


# (typed for mypy as plain callables: inside kernels an intrinsic takes only its operand)
_AS_F64: Any = _bit_cast(types.float64, types.int64)
_AS_F32: Any = _bit_cast(types.float32, types.int32)
_AS_I64: Any = _bit_cast(types.int64, types.float64)

# --- exp -----------------------------------------------------------------------------------

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_SHIFT64 = 6755399441055744.0  # 1.5 * 2^52: adding and subtracting it rounds to an integer
_SHIFT32 = 12582912.0  # 1.5 * 2^23


@numba.njit(error_model="numpy", fastmath=_EXACT)
def fexp64(x: float) -> float:
    """exp(x) for float64: Cody-Waite reduction by ln 2 and a degree-10 polynomial.

    The polynomial is ``1 + r + r^2 q(r)``, q of degree 8 fitted to ``(e^r - 1 - r) / r^2``
    on Chebyshev nodes of |r| <= ln(2) / 2 (near-minimax): two multiply-adds fewer than the
    degree-12 Taylor polynomial it replaced (3e-16), which with atan2's single division took
    about 5 % off a step of a large swarm. |error| <= 2e-15 relative (measured 1.2e-15;
    tests/test_kernels.py). The argument is clamped to [-460, 460]: exp(-460) = 1e-200
    stands in for anything smaller, which never matters in the sigmoids and weights it feeds
    (they are summed with terms of order one), and it keeps every product of the field far
    from the subnormal range, where x86 arithmetic is a hundred times slower (a step of
    robots far from the band was 10x slower without it).
    """
    x = min(max(x, -460.0), 460.0)
    kf = (x * _LOG2E + _SHIFT64) - _SHIFT64
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    p = 2.761878719243541e-07
    p = p * r + 2.7625163501256544e-06
    p = p * r + 2.4801524427566598e-05
    p = p * r + 0.00019841208640987093
    p = p * r + 0.0013888888914769942
    p = p * r + 0.00833333335377954
    p = p * r + 0.04166666666663029
    p = p * r + 0.16666666666648228
    p = p * r + 0.5000000000000001
    p = p * r + 1.0
    p = p * r + 1.0
    k = np.int64(kf)
    return p * _AS_F64((k + 1023) << 52)  # type: ignore[no-any-return]


@numba.njit(error_model="numpy", fastmath=_EXACT)
def fexp32(x: np.float32) -> np.float32:
    """exp(x) for float32: the same scheme with a degree-7 polynomial (<= 2 ulp).

    The argument is clamped to [-50, 50] (exp(-50) = 2e-22, far below what float32 resolves
    in a sum of order one, and far from float32's subnormals).
    """
    x = min(max(x, np.float32(-50.0)), np.float32(50.0))
    kf = (x * np.float32(_LOG2E) + np.float32(_SHIFT32)) - np.float32(_SHIFT32)
    r = (x - kf * np.float32(0.693145751953125)) - kf * np.float32(1.428606765330187e-06)
    p = np.float32(1.9841270e-04)
    p = p * r + np.float32(1.3888889e-03)
    p = p * r + np.float32(8.3333333e-03)
    p = p * r + np.float32(4.1666667e-02)
    p = p * r + np.float32(1.6666667e-01)
    p = p * r + np.float32(0.5)
    p = p * r + np.float32(1.0)
    p = p * r + np.float32(1.0)
    k = np.int32(kf)
    return p * _AS_F32((k + np.int32(127)) << np.int32(23))  # type: ignore[no-any-return]


# sin and cos on |r| <= pi / 4 (the polynomials of fdlibm's __kernel_sin and __kernel_cos)
_SIN_P = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
          2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS_P = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
          -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
# pi / 2 in three parts of 33 bits (products with k below 2^20 are exact)
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21


@numba.njit(inline="always", error_model="numpy", fastmath=_EXACT)
def _horner(z: float, p: tuple[float, ...]) -> float:
    """``p[0] + p[1] z + ... + p[-1] z^(len - 1)`` by Horner's rule (a constant-length loop:
    LLVM unrolls it)."""
    acc = p[len(p) - 1]
    for k in range(len(p) - 2, -1, -1):
        acc = acc * z + p[k]
    return acc


@numba.njit(error_model="numpy", fastmath=_EXACT)
def fsincos(a: float) -> tuple[float, float]:
    """``(sin a, cos a)`` in float64 for an angle of any float type, branch-free
    (vectorisable); compiled with ``contract`` only, as :func:`fexp64` (its rounding by
    ``1.5 * 2^52`` must not be re-associated away).

    libm's ``sin`` and ``cos`` are opaque calls that keep LLVM from vectorising the loop
    around them (the unicycle's step makes three). Reduction ``r = a - k pi / 2`` with pi / 2
    in three parts (exact for |a| < 1e6; headings are wrapped to [-pi, pi)), fdlibm's
    polynomials on |r| <= pi / 4, and the quadrant ``k mod 4`` picked by 0/1 blends: within
    2e-16 of NumPy's for |a| <= 1e3 (tests/test_kernels.py).
    """
    x = np.float64(a)
    kf = (x * (2.0 / math.pi) + _SHIFT64) - _SHIFT64
    r = ((x - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
    z = r * r
    sr = r + r * z * _horner(z, _SIN_P)
    cr = (1.0 - 0.5 * z) + z * z * _horner(z, _COS_P)
    q = np.int64(kf) & 3
    odd = (q & 1) == 1
    m = 1.0 if odd else 0.0  # (a blend: the arms are plain values)
    s1 = m * cr + (1.0 - m) * sr
    c1 = m * sr + (1.0 - m) * cr
    s_sign = 1.0 - 2.0 * np.float64((q >> 1) & 1)  # quadrants 2, 3: -sin
    c_sign = 1.0 - 2.0 * np.float64(((q + 1) >> 1) & 1)  # quadrants 1, 2: -cos
    return s_sign * s1, c_sign * c1


def fexp(x: Any) -> Any:
    """exp(x) in ``x``'s own float type, vectorisable (:func:`fexp64`, :func:`fexp32`)."""
    return np.exp(x)


@overload(fexp, inline="always")
def _fexp_impl(x: Any) -> Any:
    if isinstance(x, types.Float) and x.bitwidth == 32:

        def exp32(x: Any) -> Any:
            return fexp32(x)

        return exp32

    def exp64(x: Any) -> Any:
        return fexp64(x)

    return exp64


def tiny_for(dtype: Any) -> float:
    """The weight below which a repulsion term is dropped: far below the rounding of the sum.

    float64: 1e-17 (the field vectors are O(1); 1e-17 is a tenth of their last bit);
    float32: 1e-9 (a hundredth of float32's).
    """
    return 1e-9 if np.dtype(dtype) == np.float32 else 1e-17
