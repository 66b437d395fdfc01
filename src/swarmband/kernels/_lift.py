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


@inline
def _const(value: float, like: Any) -> Any:
    return c(value, like)


# The kernels' forms of the primitives of swarmband.fields.ops, by name.
PRIMITIVES: dict[str, Any] = {
    "exp": fexp,
    "sigmoid": sigmoid,
    "sigmoid_ratio": sigmoid_ratio,
    "select": blend,
    "const": _const,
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

_LIFTED: dict[tuple[Any, bool], Any] = {}


def _is_term(obj: Any) -> bool:
    """A plain Python function (not yet compiled): a term function the caller calls, which
    Numba could not call as it is, so it is lifted with its caller."""
    return isinstance(obj, types.FunctionType)


def lift(fn: F, exact: bool = False) -> F:
    """``fn`` (a term function) compiled for the kernels with their primitives, inlined.

    The function keeps its code, name and defaults; only the global names its code reads
    are rebound: a primitive of ``fields.ops`` to :data:`PRIMITIVES` (:data:`EXACT` with
    ``exact``), any plain Python function (another term) to its own lifted form. Lifting the
    same function twice returns the same dispatcher.
    """
    key = (fn, exact)
    if key in _LIFTED:
        return cast(F, _LIFTED[key])
    primitives = EXACT if exact else PRIMITIVES
    env = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        if name in primitives:
            env[name] = primitives[name]
        elif _is_term(env.get(name)):
            env[name] = lift(env[name], exact)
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


# (and "arctan2", the kernels' fatan2, registered by kernels._core, where it is defined)
PRIMITIVES.update(
    {
        "clip": _clip,
        "magnitude": _magnitude,
        "sincos": _sincos,
        "remainder": _remainder,
    }
)
