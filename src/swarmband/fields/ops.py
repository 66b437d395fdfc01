"""The primitives the physics terms are written in, as NumPy evaluates them.

Each term of the paper (S_in, S_out, N_perp, SGN, S_avoid, the fields (23), (28), (30), ...)
is written once, in ``swarmband.fields``, as a plain function of numbers that calls only
Python's arithmetic and the primitives below by their bare names. NumPy evaluates it over
arrays with the primitives as they are here; the compiled kernels compile the very same
function with the primitives rebound to their scalar, vectorisable forms
(``swarmband.kernels._lift.lift``). A term function therefore:

- calls ``exp``, ``sigmoid``, ``sqrt``, ``select``, ``const``, ... from this module (imported
  by name, never as ``np.exp``), Python's ``abs``, ``min``, ``max`` only on scalars, and other
  term functions;
- writes every constant as ``const(value, like)`` where the kernels' float32 mode must not
  promote to float64;
- converts nothing (``np.asarray`` and the input checks stay in the public functions that
  call it) and allocates nothing but its result.
"""

from __future__ import annotations

from typing import Any

import numpy as np

exp = np.exp
sqrt = np.sqrt
hypot = np.hypot
tanh = np.tanh
cos = np.cos
sin = np.sin
maximum = np.maximum
minimum = np.minimum
absolute = np.abs


def sigmoid(z: Any) -> Any:
    """The logistic function ``1 / (1 + exp(-z))``, without overflow for any finite z."""
    # Imported here: scipy.special costs 0.4 s, which the light commands (swarmband list,
    # params) need not pay; after the first call this is a dictionary look-up.
    from scipy.special import expit

    return expit(z)


def sigmoid_ratio(z: Any, num: Any, den: Any) -> Any:
    """``num sigmoid(z) / den``; the kernels compute it with one division,
    ``num / ((1 + exp(-z)) den)`` (a weight and a distance it is divided by, per pair)."""
    return num * sigmoid(z) / den


def select(cond: Any, a: Any, b: Any) -> Any:
    """``a`` where ``cond`` holds, else ``b`` (elementwise; the kernels blend, branch-free)."""
    return np.where(cond, a, b)


def const(value: float, like: Any) -> Any:
    """``value`` in ``like``'s float type (NumPy keeps a Python float's array's dtype)."""
    return value


def to_uint64(x: Any) -> Any:
    """Integers as uint64, modulo 2^64 (two's complement: -1 is 2^64 - 1), for hashing."""
    return np.asarray(x).astype(np.uint64)


def to_float64(x: Any) -> Any:
    """Integers (uint64) as the nearest float64."""
    return np.asarray(x).astype(np.float64)


# The vehicle terms' primitives (swarmband.fields.vehicle).
arctan2 = np.arctan2
arctan = np.arctan
tan = np.tan
clip = np.clip
magnitude = np.hypot
"""The length of ``(x, y)``: NumPy's ``hypot``; the kernels' ``sqrt(x^2 + y^2)`` (vectorisable:
for speeds and field vectors, far from overflow)."""


def sincos(a: Any) -> tuple[Any, Any]:
    """``(sin a, cos a)`` (the kernels compute both in one vectorisable pass)."""
    return np.sin(a), np.cos(a)


def remainder(x: Any, y: Any) -> Any:
    """``x mod y`` in ``[0, y)`` for ``y > 0``: NumPy's floating remainder; the kernels'
    ``x - y floor(x / y)``, equal to a few ulp of ``x`` (branch-free)."""
    return x % y
