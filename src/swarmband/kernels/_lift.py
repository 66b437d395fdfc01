"""The physics terms of ``swarmband.fields`` compiled for the kernels: written once, lifted.

:func:`lift` takes a term function (see ``swarmband.fields.ops`` for how one is written) and
returns it compiled by Numba, inlined into every kernel that calls it, with the primitives it
names rebound to the kernels' own: ``exp`` to the vectorisable :func:`fexp`, ``select`` to the
branch-free :func:`blend`, ``const`` to :func:`c` (float32 stays float32), ``sigmoid`` to
``1 / (1 + fexp(-z))``. The term functions it calls are lifted the same way, so a kernel
inlines exactly the source the NumPy reference evaluates.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

from swarmband.kernels._jit import c, fexp, inline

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
def _const(value: float, like: Any) -> Any:
    return c(value, like)


# The kernels' forms of the primitives of swarmband.fields.ops, by name.
PRIMITIVES: dict[str, Any] = {
    "exp": fexp,
    "sigmoid": sigmoid,
    "select": blend,
    "const": _const,
    "sqrt": math.sqrt,
    "hypot": math.hypot,
    "tanh": math.tanh,
    "maximum": max,
    "minimum": min,
    "absolute": abs,
}

_LIFTED: dict[Any, Any] = {}


def _is_term(obj: Any) -> bool:
    """A plain Python function (not yet compiled): a term function the caller calls, which
    Numba could not call as it is, so it is lifted with its caller."""
    return isinstance(obj, types.FunctionType)


def lift(fn: F) -> F:
    """``fn`` (a term function) compiled for the kernels with their primitives, inlined.

    The function keeps its code, name and defaults; only the global names its code reads
    are rebound: a primitive of ``fields.ops`` to :data:`PRIMITIVES`, any plain Python
    function (another term) to its own lifted form. Lifting the same function twice returns
    the same dispatcher.
    """
    if fn in _LIFTED:
        return cast(F, _LIFTED[fn])
    env = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        if name in PRIMITIVES:
            env[name] = PRIMITIVES[name]
        elif _is_term(env.get(name)):
            env[name] = lift(env[name])
    clone = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__doc__ = fn.__doc__
    lifted = inline(clone)
    _LIFTED[fn] = lifted
    return cast(F, lifted)


# --- the vehicle terms' primitives (swarmband.fields.vehicle) --------------------------

import numpy as np  # noqa: E402

from swarmband.kernels._jit import fsincos  # noqa: E402


@inline
def _magnitude(x: Any, y: Any) -> Any:
    return math.sqrt(x * x + y * y)


@inline
def _sincos(a: Any) -> tuple[Any, Any]:
    s, co = fsincos(a)  # float64 for any float type: back to a's
    return c(s, a), c(co, a)


@inline
def _cos(a: Any) -> Any:
    return c(fsincos(a)[1], a)


@inline
def _clip(x: Any, lo: Any, hi: Any) -> Any:
    return min(max(x, lo), hi)


@inline
def _remainder(x: Any, y: Any) -> Any:
    return x - y * np.floor(x * (c(1.0, x) / y))


# (and "arctan2", the kernels' fatan2, registered by kernels._core, where it is defined)
PRIMITIVES.update(
    {
        "cos": _cos,
        "clip": _clip,
        "magnitude": _magnitude,
        "sincos": _sincos,
        "remainder": _remainder,
    }
)
