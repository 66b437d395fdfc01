"""The checks of the control layer's inputs.

The public functions of :mod:`swarmband.control` take positions from users and robots; a
wrong shape is never guessed at (no reshaping of ``[4, 3]`` into six robots) and a NaN never
passes silently. Each check returns the input converted (float64 positions, a bool mask) or
raises a ``ValueError`` of one line that names the argument, what it got and what is allowed.
The engine calls the layer-0 functions of :mod:`swarmband.fields` directly and pays for none
of this.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields._types import FloatArray
from swarmband.formations import Formation
from swarmband.formations.formation import MAX_LENGTH

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

MAX_COORDINATE = MAX_LENGTH
"""Largest allowed |coordinate| of a position, in metres (1e9, as a formation's centre): far
beyond any swarm, and small enough that no difference, square or exponent inside overflows."""


def _short(x: Any) -> str:
    """``repr(x)`` cut to one short line, for messages."""
    s = " ".join(repr(x).split())
    return s if len(s) <= 60 else s[:57] + "..."


def _real_array(x: Any, name: str, want: str) -> npt.NDArray[Any]:
    """``x`` as an array of real numbers (integers or floats; no bools, strings, objects)."""
    try:
        a = np.asarray(x)
    except (ValueError, TypeError):  # ragged lists, objects NumPy cannot hold
        raise InvalidInput(f"{name} must be {want}, got {_short(x)}") from None
    if a.dtype.kind not in "iuf":
        raise InvalidInput(f"{name} must be {want} of real numbers, got dtype {a.dtype}")
    return a


def _finite_coordinates(a: FloatArray, name: str) -> FloatArray:
    """Check that every coordinate is finite and at most MAX_COORDINATE in magnitude."""
    bad = np.flatnonzero(~(np.abs(a) <= MAX_COORDINATE))  # NaN, inf and too large alike
    if bad.size:
        k = int(bad[0])
        value = float(a.reshape(-1)[k])
        where = f" (row {k // 2})" if a.ndim == 2 else ""
        what = "finite" if not math.isfinite(value) else f"at most {MAX_COORDINATE:g} m in size"
        raise InvalidInput(f"{name} must be {what}, got {value!r}{where}")
    return a


def positions(x: Any, name: str = "positions") -> FloatArray:
    """Positions ``[n, 2]`` (n may be 0), finite, in metres."""
    a = _real_array(x, name, "an array of shape [n, 2]")
    if a.ndim != 2 or a.shape[1] != 2:
        raise InvalidInput(f"{name} must have shape [n, 2], got {a.shape}")
    return _finite_coordinates(a.astype(np.float64), name)


def position(x: Any, name: str = "position") -> FloatArray:
    """One position ``[2]``, finite, in metres."""
    a = _real_array(x, name, "a point [x, y]")
    if a.shape != (2,):
        raise InvalidInput(f"{name} must have shape [2], got {a.shape}")
    return _finite_coordinates(a.astype(np.float64), name)


def points(x: Any, name: str) -> FloatArray:
    """Other members' or obstacles' positions ``[m, 2]``; an empty list means none."""
    a = _real_array(x, name, "an array of shape [m, 2] (or [] for none)")
    if a.shape == (0,):  # [] : nobody
        return np.zeros((0, 2))
    if a.ndim != 2 or a.shape[1] != 2:
        raise InvalidInput(f"{name} must have shape [m, 2] (or [] for none), got {a.shape}")
    return _finite_coordinates(a.astype(np.float64), name)


def radius(x: Any, name: str = "sensing_radius") -> float:
    """A sensing radius: a real number > 0 (metres); ``inf`` senses every member."""
    if isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Real | np.ndarray):
        raise InvalidInput(f"{name} must be a number > 0 (metres; inf: every member), got "
                         f"{_short(x)}")
    a = np.asarray(x)
    if a.shape != () or a.dtype.kind not in "iuf":
        raise InvalidInput(f"{name} must be a number > 0 (metres; inf: every member), got "
                         f"{_short(x)}")
    r = float(a)
    if not r > 0.0:  # NaN too
        raise InvalidInput(f"{name} must be > 0 (metres; inf: every member), got {r!r}")
    return r


def booleans(x: Any, n: int, name: str = "active") -> BoolArray:
    """A per-robot switch ``[n]``: booleans (or integers 0 and 1)."""
    try:
        a = np.asarray(x)
    except (ValueError, TypeError):
        raise InvalidInput(f"{name} must be [n] = [{n}] booleans, got {_short(x)}") from None
    if a.shape != (n,):
        raise InvalidInput(f"{name} must have shape [n] = [{n}] (one per robot), got {a.shape}")
    if a.dtype.kind == "b":
        return a
    if a.dtype.kind in "iu" and np.all((a == 0) | (a == 1)):
        return a.astype(bool)
    raise InvalidInput(f"{name} must be booleans (True / False), got dtype {a.dtype}")


def perp(x: Any, n: int | None, name: str = "perp") -> float | FloatArray:
    """The N_perp switch: a bool or a weight in [0, 1], or (where ``n`` is given) ``[n]``."""
    want = "a bool or a number in [0, 1]" + ("" if n is None else f", or [n] = [{n}] of them")
    try:
        a = np.asarray(x)
    except (ValueError, TypeError):
        raise InvalidInput(f"{name} must be {want}, got {_short(x)}") from None
    if a.dtype.kind not in "biuf":
        raise InvalidInput(f"{name} must be {want}, got dtype {a.dtype}")
    if a.shape != () and (n is None or a.shape != (n,)):
        raise InvalidInput(f"{name} must be {want}, got shape {a.shape}")
    w = a.astype(np.float64)
    bad = ~((w >= 0.0) & (w <= 1.0))
    if np.any(bad):
        raise InvalidInput(f"{name} must be {want}, got {w.reshape(-1)[np.argmax(bad)]!r}")
    return float(w) if w.shape == () else w


def formation(x: Any) -> Formation:
    """A :class:`swarmband.Formation`."""
    if not isinstance(x, Formation):
        raise InvalidInput(f"formation must be a swarmband.Formation, got {type(x).__name__}")
    return x


def robot_ids(robot_id: Any, neighbour_ids: Any, m: int) -> tuple[int | None, IntArray | None]:
    """The robot's id and its m neighbours' ids (non-negative integers), both or neither."""
    if robot_id is None:
        if neighbour_ids is not None:
            raise InvalidInput("neighbour_ids needs robot_id (the tie-break of E23 uses both)")
        return None, None
    if isinstance(robot_id, bool | np.bool_) or not isinstance(robot_id, numbers.Integral):
        raise InvalidInput(f"robot_id must be a non-negative integer, got {_short(robot_id)}")
    rid = int(robot_id)
    if not 0 <= rid < 2**62:
        raise InvalidInput(f"robot_id must be a non-negative integer below 2^62, got {rid}")
    if neighbour_ids is None:
        if m:
            raise InvalidInput(
                f"robot_id needs neighbour_ids, one per neighbour ([m] = [{m}] integers)"
            )
        return rid, np.zeros(0, dtype=np.int64)
    if np.size(neighbour_ids) == 0 and np.ndim(neighbour_ids) == 1:
        a = np.zeros(0, dtype=np.int64)
    else:
        try:
            a = np.asarray(neighbour_ids)
        except (ValueError, TypeError):
            raise InvalidInput(
                f"neighbour_ids must be [m] = [{m}] integers, got {_short(neighbour_ids)}"
            ) from None
        if a.dtype.kind not in "iu":
            raise InvalidInput(f"neighbour_ids must be integers, got dtype {a.dtype}")
    if a.shape != (m,):
        raise InvalidInput(
            f"neighbour_ids must have shape [m] = [{m}] (one per neighbour), got {a.shape}"
        )
    if a.size and not (np.all(a >= 0) and np.all(a < 2**62)):
        raise InvalidInput("neighbour_ids must be non-negative integers below 2^62, got "
                         f"{int(a[np.argmax((a < 0) | (a >= 2**62))])}")
    return rid, a.astype(np.int64)

