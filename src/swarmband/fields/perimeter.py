"""The ellipse perimeter and the dispersion bound of (29), corrected."""

from __future__ import annotations

import math

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray


def ellipse_perimeter(a: float, b: float) -> float:
    """The perimeter approximation ``pi sqrt(2 (a^2 + b^2) - (a - b)^2 / 2)``, the intent of (29).

    As printed, (29) is ``pi sqrt(2 (R*^2 + gamma R*^2) - (R*^2 - gamma R*^2)^2 / 2)``, which
    mixes areas with lengths and is the square root of a negative number for Table II's
    ellipse (erratum E9). With ``a = R*`` and ``b = gamma R*`` it is within 0.1 % of the exact
    perimeter for b/a >= 0.5, 1 % for b/a >= 0.2 and 3 % for b/a >= 0.05 (it errs low).

    Args:
        a, b: semi-axes in metres.
    """
    d = a - b  # d * d, not d ** 2: a float power raises OverflowError where a product is inf
    return math.pi * math.sqrt(2.0 * (a * a + b * b) - d * d / 2.0)


def ellipse_perimeter_exact(a: float, b: float) -> float:
    """The exact perimeter ``4 a E(1 - b^2 / a^2)`` (complete elliptic integral, a >= b)."""
    return float(ellipse_perimeters(a, b))


def ellipse_perimeters(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """:func:`ellipse_perimeter_exact` elementwise: ``4 max(a, b) E(1 - (min/max)^2)``."""
    from scipy.special import ellipe  # SciPy's special functions cost 0.4 s to import

    a_, b_ = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    hi, lo = np.maximum(a_, b_), np.minimum(a_, b_)
    return np.asarray(4.0 * hi * ellipe(1.0 - (lo / hi) ** 2), dtype=np.float64)


def avoid_bound(R_star: float, gamma: float, n_robots: int) -> float:
    """The upper bound (29) on dR_avoid for even dispersion: perimeter / N.

    Args:
        R_star: semi-axis A along the formation's x-axis.
        gamma: B / A.
        n_robots: N, the number of members sharing the ellipse.
    """
    return ellipse_perimeter(R_star, gamma * R_star) / n_robots


def ellipse_arc_length(theta: ArrayLike, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Arc length of the ellipse ``(a cos t, b sin t)`` from ``t = 0`` to ``t = theta``.

    ``s(theta) = integral_0^theta sqrt(a^2 sin^2 t + b^2 cos^2 t) dt``, for any real theta
    (increasing, ``s(theta + 2 pi) = s(theta) + P``). With ``m = 1 - (min/max)^2`` it is
    ``b E(theta | m)`` when ``b >= a`` and ``a [E(theta - pi/2 | m) + E(m)]`` when ``a > b``.

    Args:
        theta: elliptic angles in radians, ``[...]``.
        a: semi-axis along x (metres, > 0), scalar or broadcastable to ``theta``.
        b: semi-axis along y (metres, > 0), the same.

    Returns:
        ``[...]`` arc lengths in metres.
    """
    from scipy.special import ellipe, ellipeinc

    th = np.asarray(theta, dtype=np.float64)
    a_, b_ = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    tall = b_ >= a_
    m = 1.0 - np.where(tall, a_ / b_, b_ / a_) ** 2
    # One branch where every ellipse is tall or every one wide (the usual case): the same
    # values as both branches selected, at half the cost.
    if not np.any(tall):
        return np.asarray(a_ * (ellipeinc(th - np.pi / 2.0, m) + ellipe(m)), dtype=np.float64)
    if np.all(tall):
        return np.asarray(b_ * ellipeinc(th, m), dtype=np.float64)
    s_tall = b_ * ellipeinc(th, m)
    s_wide = a_ * (ellipeinc(th - np.pi / 2.0, m) + ellipe(m))
    return np.asarray(np.where(tall, s_tall, s_wide), dtype=np.float64)


def arc_positions_of(pf: ArrayLike, R_star: float, gamma: float) -> tuple[FloatArray, float]:
    """``(s, P)``: points ``pf`` ``[m, 2]`` (formation frame) projected on the R* ellipse by
    their elliptic angle ``atan2(y / gamma, x)``, as arc-length parameters ``s`` ``[m]``
    (metres from the front point ``(R*, 0)`` counter-clockwise, in ``[0, P)``, unsorted), and
    the perimeter P (exact)."""
    p = np.asarray(pf, dtype=np.float64).reshape(-1, 2)
    theta = np.mod(np.arctan2(p[:, 1] / gamma, p[:, 0]), 2.0 * np.pi)
    a, b = R_star, gamma * R_star
    P = ellipse_perimeter_exact(a, b) if R_star > 0.0 else 0.0
    s = ellipse_arc_length(theta, a, b)
    return (np.clip(s, 0.0, np.nextafter(P, 0.0)) if P > 0 else s), P


def arc_gaps(s: ArrayLike, P: float) -> FloatArray:
    """``[m]`` gaps (metres) between consecutive arc-length parameters ``s`` ``[m]`` around
    an ellipse of perimeter P: ``s_(2) - s_(1), ..., s_(m) - s_(m-1)`` of the sorted ones and
    the wrap-around gap ``P - s_(m) + s_(1)``, summing to P. Empty for fewer than two."""
    ss = np.sort(np.asarray(s, dtype=np.float64).ravel())
    if ss.size < 2:
        return np.zeros(0)
    return np.asarray(np.append(np.diff(ss), P - ss[-1] + ss[0]), dtype=np.float64)
