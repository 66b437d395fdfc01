"""The physics terms of ``swarmband.fields`` compiled for the kernels: written once, lifted.

:func:`lift` takes a term function (see ``swarmband.fields.ops`` for how one is written) and
returns it compiled by Numba, inlined into every kernel that calls it, with the primitives it
names rebound to the kernels' own: ``exp`` to the vectorisable :func:`fexp`, ``select`` to the
branch-free :func:`blend`, ``const`` to :func:`c` (float32 stays float32), ``sigmoid`` to
``1 / (1 + fexp(-z))``, ``sigmoid_ratio`` to one division, ``tanh`` to :func:`tanh`
(through fexp). The term functions it calls
are lifted the same way, so a kernel inlines exactly the source the NumPy reference
evaluates. ``lift(term, exact=True)`` is the float64 form of the rare exact paths: ``exp``
and the sigmoids through ``math.exp``.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from swarmband.kernels._fastmath import c, fexp, fsincos
from swarmband.kernels._jit import inline

F = TypeVar("F", bound=Callable[..., Any])


@inline
def blend(cond: Any, a: Any, b: Any) -> Any:
    """``a if cond else b`` as arithmetic (exact for finite a, b).

    A Python conditional expression becomes a branch in Numba's IR; where its arms hold real
    work LLVM keeps the branch and the loop around it is not vectorised. Blending with a 0/1
    weight is branch-free.
    """
    one = c(1.0, a)
    m = one if cond else c(0.0, a)
    return m * a + (one - m) * b


@inline
def sigmoid(z: Any) -> Any:
    """``1 / (1 + exp(-z))`` in ``z``'s float type."""
    one = c(1.0, z)
    return one / (one + fexp(-z))


@inline
def sigmoid_exact(z: float) -> float:
    """``1 / (1 + exp(-z))`` through ``math.exp``, float64 (the exact paths)."""
    return 1.0 / (1.0 + math.exp(-z))


@inline
def sigmoid_ratio(z: Any, num: Any, den: Any) -> Any:
    """``num / ((1 + exp(-z)) den)`` in ``z``'s float type: one division."""
    return num / ((c(1.0, z) + fexp(-z)) * den)


@inline
def sigmoid_ratio_exact(z: float, num: float, den: float) -> float:
    """``num / ((1 + exp(-z)) den)`` through ``math.exp``, float64 (the exact paths)."""
    return num / ((1.0 + math.exp(-z)) * den)


@inline
def tanh(x: Any) -> Any:
    """``tanh(x)`` in ``x``'s float type as ``sign(x) (1 - e) / (1 + e)``, ``e = exp(-2|x|)``:
    vectorisable (``math.tanh`` is a libm call)."""
    one = c(1.0, x)
    e = fexp(-abs(x + x))
    th = (one - e) / (one + e)
    return th if x >= c(0.0, x) else -th


# The kernels' forms of the primitives of swarmband.fields.ops, by name.
PRIMITIVES: dict[str, Any] = {
    "exp": fexp,
    "sigmoid": sigmoid,
    "sigmoid_ratio": sigmoid_ratio,
    "select": blend,
    "const": c,
    "sqrt": math.sqrt,
    "hypot": math.hypot,
    "tanh": tanh,
    "cos": math.cos,
    "sin": math.sin,
    "maximum": max,
    "minimum": min,
    "absolute": abs,
    "to_uint64": np.uint64,
    "to_float64": np.float64,
}

# The exact paths' forms, float64 (libm's exp where the fast paths take fexp).
EXACT: dict[str, Any] = {
    **PRIMITIVES,
    "exp": math.exp,
    "sigmoid": sigmoid_exact,
    "sigmoid_ratio": sigmoid_ratio_exact,
}

_LIFTED: dict[tuple[Any, bool, bool], Any] = {}


def _is_term(obj: Any) -> bool:
    """A plain Python function (not yet compiled): a term function the caller calls, which
    Numba could not call as it is, so it is lifted with its caller."""
    return isinstance(obj, types.FunctionType)


def lift(fn: F, exact: bool = False, lanes: bool = False) -> F:
    """``fn`` (a term function) compiled for the kernels with their primitives, inlined.

    The function keeps its code, name and defaults; only the global names its code reads
    are rebound: a primitive of ``fields.ops`` to :data:`PRIMITIVES` (:data:`EXACT` with
    ``exact``, :data:`LANES` with ``lanes``), any plain Python function (another term) to its
    own lifted form. Lifting the same function twice returns the same dispatcher.
    """
    key = (fn, exact, lanes)
    if key in _LIFTED:
        return cast(F, _LIFTED[key])
    primitives = EXACT if exact else (LANES if lanes else PRIMITIVES)
    env = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        if name in primitives:
            env[name] = primitives[name]
        elif _is_term(env.get(name)):
            env[name] = lift(env[name], exact, lanes)
    clone = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__doc__ = fn.__doc__
    lifted = inline(clone)
    _LIFTED[key] = lifted
    return cast(F, lifted)


# --- the vehicle terms' primitives (swarmband.fields.vehicle) --------------------------


@inline
def _magnitude(x: Any, y: Any) -> Any:
    return math.sqrt(x * x + y * y)


@inline
def _sincos(a: Any) -> tuple[Any, Any]:
    s, co = fsincos(a)  # float64 for any float type: back to a's
    return c(s, a), c(co, a)


@inline
def _clip(x: Any, lo: Any, hi: Any) -> Any:
    return min(max(x, lo), hi)


@inline
def _remainder(x: Any, y: Any) -> Any:
    return x - y * np.floor(x * (c(1.0, x) / y))


@inline
def norm_floor(like: Any) -> Any:
    """A tiny normal number of ``like``'s type (1e-300, float32: 1e-37): dividing by it
    stays finite, and no unit vector's scaled length is below it."""
    t = c(1e-300, like)
    return t if t > c(0.0, like) else c(1e-37, like)


_ATAN_C1 = 0.41421356237309503  # tan(pi / 8)
_ATAN_OFF1 = math.atan(_ATAN_C1)
_ATAN_T1 = 0.19891236737965800  # tan(pi / 16): bounds of the three reduction intervals
_ATAN_T2 = 0.66817863791929890  # tan(3 pi / 16)
# atan(t) = t (1 - z/3 + z^2/5 - ...), z = t^2, |t| <= tan(pi/16): 12 terms reach 1e-17.
_ATAN_P = tuple((-1.0) ** k / (2 * k + 1) for k in range(12))


@inline
def fatan2(y: Any, x: Any) -> Any:
    """atan2(y, x) in ``x``'s float type, branch-free (vectorisable), for (x, y) != (0, 0).

    Octant reduction to t = min / max in [0, 1], then to |t'| <= tan(pi/16) by
    atan(t) = atan(c) + atan((t - c) / (1 + t c)) with c = 0 or tan(pi/8) or 1, and a Taylor
    polynomial: error below 4e-16 rad (float64). t' is formed from min and max directly,
    ``(min - c max) / (max + c min)``: one division where t and t' took three (the heading
    of every robot is computed each step). Returns a value in [-pi, pi]; y = -0 gives
    +0 or +pi (wrapped to -pi by :func:`wrap`, as the reference's wrap of atan2).
    """
    one = c(1.0, x)
    zero = c(0.0, x)
    ax = abs(x)
    ay = abs(y)
    num = min(ax, ay)
    den = max(max(ax, ay), norm_floor(x))
    hi_ = num > c(_ATAN_T2, x) * den
    mid = (num > c(_ATAN_T1, x) * den) & (num <= c(_ATAN_T2, x) * den)
    cc = blend(hi_, one, blend(mid, c(_ATAN_C1, x), zero))
    tr = (num - cc * den) / (den + cc * num)
    off = blend(hi_, c(math.pi / 4.0, x), blend(mid, c(_ATAN_OFF1, x), zero))
    z = tr * tr
    p = c(_ATAN_P[11], x)
    p = p * z + c(_ATAN_P[10], x)
    p = p * z + c(_ATAN_P[9], x)
    p = p * z + c(_ATAN_P[8], x)
    p = p * z + c(_ATAN_P[7], x)
    p = p * z + c(_ATAN_P[6], x)
    p = p * z + c(_ATAN_P[5], x)
    p = p * z + c(_ATAN_P[4], x)
    p = p * z + c(_ATAN_P[3], x)
    p = p * z + c(_ATAN_P[2], x)
    p = p * z + c(_ATAN_P[1], x)
    p = p * z + one
    r = off + tr * p
    r = blend(ay > ax, c(math.pi / 2.0, x) - r, r)
    r = blend(x < zero, c(math.pi, x) - r, r)
    return -r if y < zero else r


_VEHICLE_PRIMITIVES = {
    "arctan2": fatan2,
    "arctan": math.atan,
    "tan": math.tan,
    "clip": _clip,
    "magnitude": _magnitude,
    "sincos": _sincos,
    "remainder": _remainder,
}
PRIMITIVES.update(_VEHICLE_PRIMITIVES)
EXACT.update(_VEHICLE_PRIMITIVES)

# The lane kernels' forms (``_even``: one SIMD lane per swarm): hypot as sqrt(x^2 + y^2),
# libm's hypot being an opaque call that keeps LLVM from vectorising the loop around it (the
# vectors these terms take are of order one: nothing to overflow).
LANES: dict[str, Any] = {**PRIMITIVES, "hypot": _magnitude}
