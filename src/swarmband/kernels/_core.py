"""The per-robot mathematics of the kernels, inlined into every loop that uses it.

Each function here is the scalar form of the NumPy reference it names, written branch-free
(selects instead of ``if``) so that LLVM vectorises the loops over robots or pairs:

- :func:`formation_velocity`: ``swarmband.fields.formation_field`` (23) and ``line_field``
  (30), world frame;
- :func:`pair_factor`: ``swarmband.fields.s_avoid`` divided by the distance, so that
  ``pair_factor * (dx, dy)`` is one term of ``pairwise_avoidance``;
- :func:`exact_pair`: the same term through ``hypot`` and the scaled unit vector, for the rare
  pairs the fast form cannot decide or represent (at the sensing radius, subnormal offsets);
- :func:`tie_unit` and :func:`s_avoid_zero`: ``swarmband.fields.tie_direction`` and
  ``s_avoid(0)``, the push between two robots at the very same point (E23);
- :func:`holonomic` and :func:`unicycle`: ``swarmband.dynamics.holonomic.step`` and
  ``unicycle.step`` for one robot.

Parameters come as a packed ``[N_PARAMS, B]`` array and a column ``b`` (see ``_pack``).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from swarmband.kernels._jit import c, fexp, inline
from swarmband.kernels._pack import (
    A_AVOID,
    A_IN,
    A_OUT,
    AP_IN,
    AP_OUT,
    COS,
    CX,
    CY,
    DR_AVOID,
    FLOW_PERP,
    FORM_W,
    INV_G,
    INV_G2,
    KAPPA,
    LINE,
    R_IN,
    R_OUT,
    R_STAR,
    SIN,
    V_GAIN,
    V_K_HEADING,
    V_MAX_ACCEL,
    V_MAX_SPEED,
    V_MAX_TURN,
    V_STOP,
)

Arr = Any  # a Numba array inside the kernels

_TINY64 = float(np.finfo(np.float64).tiny)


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
def norm_floor(like: Any) -> Any:
    """A tiny normal number of ``like``'s type (1e-300, float32: 1e-37): dividing by it
    stays finite, and no unit vector's scaled length is below it."""
    t = c(1e-300, like)
    return t if t > c(0.0, like) else c(1e-37, like)


# Named parameter records (Numba compiles named tuples like tuples: no cost, and no
# positional unpacking of a dozen values whose order must be remembered).
FormationTerms = namedtuple(
    "FormationTerms",
    "cx cy cos sin inv_g inv_g2 a_out r_out a_in r_in r_star ap_in ap_out flow_perp line weight",
)
AvoidTerms = namedtuple("AvoidTerms", "kappa alpha dR_avoid")
VehicleTerms = namedtuple("VehicleTerms", "gain max_speed max_turn k_heading max_accel stop_speed")


@inline
def formation_params(pk: Arr, b: int) -> Any:
    """Column b of a packed formation as the :data:`FormationTerms` that
    :func:`formation_velocity` takes.

    Kernels load it once, outside their loops over robots: loads from the parameter array
    inside a loop that stores to other arrays cannot be hoisted (the arrays might alias),
    and they stop LLVM from vectorising the loop.
    """
    return FormationTerms(pk[CX, b], pk[CY, b], pk[COS, b], pk[SIN, b], pk[INV_G, b],
                          pk[INV_G2, b], pk[A_OUT, b], pk[R_OUT, b], pk[A_IN, b], pk[R_IN, b],
                          pk[R_STAR, b], pk[AP_IN, b], pk[AP_OUT, b], pk[FLOW_PERP, b],
                          pk[LINE, b], pk[FORM_W, b])


@inline
def avoid_params(pk: Arr, b: int) -> Any:
    """The :data:`AvoidTerms` ``(kappa, alpha, dR_avoid)`` of column b, for
    :func:`pair_factor`."""
    return AvoidTerms(pk[KAPPA, b], pk[A_AVOID, b], pk[DR_AVOID, b])


@inline
def formation_velocity(px: Any, py: Any, fp: Any) -> tuple[Any, Any]:
    """The formation field at world position (px, py): (23), or (30) where ``LINE`` is 1.

    Exactly the operations of ``swarmband.fields.formation_field``: formation frame
    ``R(-phi)(p - c)``, ``r = hypot(x, y / gamma)``, outward normal ``unit(x, y / gamma^2)``
    (scaled by its larger component, as ``fields.frame.unit``), ``W = S_in - S_out``,
    N_perp per side, ``SGN = -tanh(alpha_perp_out y / 2)`` (through exp), tangent = normal
    turned by +90 degrees; the line field is ``-S_out(r) n``; all of it times ``FORM_W``
    (1; 0 where the caller adds formation terms of its own). Branch-free.
    """
    cx, cy, cs, sn = fp.cx, fp.cy, fp.cos, fp.sin
    inv_g, inv_g2, r_star, fpp, lf, fw = fp.inv_g, fp.inv_g2, fp.r_star, fp.flow_perp, fp.line, \
        fp.weight
    a_out, r_out, a_in, r_in, ap_in, ap_out = fp.a_out, fp.r_out, fp.a_in, fp.r_in, fp.ap_in, \
        fp.ap_out
    one = c(1.0, px)
    zero = c(0.0, px)
    half = c(0.5, px)
    dx = px - cx
    dy = py - cy
    x = cs * dx + sn * dy
    y = -sn * dx + cs * dy
    yg = y * inv_g
    r = math.sqrt(x * x + yg * yg)
    # Outward normal unit(x, y / gamma^2), scaled by the larger component first (no
    # underflow for tiny offsets); the zero vector at the centre stays zero.
    n1 = y * inv_g2
    floor = norm_floor(px)
    inv_m = one / max(max(abs(x), abs(n1)), floor)
    a1 = x * inv_m
    b1 = n1 * inv_m
    inv_n = one / math.sqrt(max(a1 * a1 + b1 * b1, floor))
    nx = a1 * inv_n
    ny = b1 * inv_n
    s_out = one / (one + fexp(-a_out * (r - r_out)))
    s_in = one / (one + fexp(a_in * (r - r_in)))
    w = s_in - s_out
    dr = r - r_star
    n_perp = fexp(-blend(dr < zero, ap_in, ap_out) * dr * dr)
    h = half * ap_out * y
    e = fexp(-abs(h + h))
    th = (one - e) / (one + e)  # tanh(|h|)
    sgn = -th if h >= zero else th
    along = fpp * sgn * n_perp
    # (30) where LINE = 1, (23) where 0: a blend, exact for 0/1.
    keep = one - lf
    vfx = fw * (keep * (w * nx - along * ny) - lf * (s_out * nx))
    vfy = fw * (keep * (w * ny + along * nx) - lf * (s_out * ny))
    return cs * vfx - sn * vfy, sn * vfx + cs * vfy


@inline
def pair_factor(d2: Any, ap: Any) -> Any:
    """``S_avoid(d) / d`` for squared distance ``d2``: ``(dx, dy) * factor`` is the repulsion.

    ``ap``: ``(kappa, alpha, dR_avoid)``, the :data:`AvoidTerms` of :func:`avoid_params`.
    """
    kappa, alpha, dR_avoid = ap
    one = c(1.0, d2)
    dist = math.sqrt(d2)
    return kappa / ((one + fexp(alpha * (dist - dR_avoid))) * dist)


@inline
def exact_pair(xi: float, yi: float, xj: float, yj: float, radius: float,
               alpha: float, dR_avoid: float, kappa: float) -> tuple[float, float]:
    """One repulsion term as ``fields.avoid.pairwise_avoidance`` computes it, in float64.

    Used where the fast form is not exact enough: squared distances within a few ulp of the
    sensing radius (``hypot(d) <= radius`` decides, as ``control.sense``), and offsets so
    small that ``d^2`` underflows. Returns (0, 0) for a pair that is not sensed.
    """
    dx = xi - xj
    dy = yi - yj
    dist = math.hypot(dx, dy)
    if not (dist <= radius) or dist == 0.0:
        return 0.0, 0.0
    w = kappa / (1.0 + math.exp(alpha * (dist - dR_avoid)))
    m = max(abs(dx), abs(dy))
    sx = dx / m
    sy = dy / m
    nrm = math.hypot(sx, sy)
    return w * (sx / nrm), w * (sy / nrm)


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # floor(2^64 / phi), as fields.avoid.GOLDEN
_ANGLE = 2.0 * math.pi * 2.0**-53


@inline
def tie_unit(i: Any, j: Any) -> tuple[float, float]:
    """``swarmband.fields.tie_direction(i, j)`` for two integer ids, float64.

    The same integer hash ``((min G + max) G) mod 2^64`` (wrapping uint64 arithmetic, bit for
    bit the NumPy one), its top 53 bits as the angle, the sign +1 for ``i <= j``.
    """
    a = np.uint64(min(np.int64(i), np.int64(j)))
    b = np.uint64(max(np.int64(i), np.int64(j)))
    h = (a * _GOLDEN + b) * _GOLDEN
    angle = np.float64(h >> np.uint64(11)) * _ANGLE
    s = 1.0 if np.int64(i) <= np.int64(j) else -1.0
    return s * math.cos(angle), s * math.sin(angle)


@inline
def s_avoid_zero(alpha: float, dR_avoid: float, kappa: float) -> float:
    """``swarmband.fields.s_avoid(0)``: ``kappa / (1 + exp(-alpha_avoid dR_avoid))``, float64."""
    return kappa / (1.0 + math.exp(-alpha * dR_avoid))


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


# The vehicle models, written once in swarmband.fields.vehicle and lifted (kernels._lift).
from swarmband.fields import vehicle as _vehicle  # noqa: E402
from swarmband.kernels._lift import PRIMITIVES, lift  # noqa: E402

# The kernels' atan2 is defined here, above; _lift cannot import it (this module imports _lift).
PRIMITIVES["arctan2"] = fatan2

wrap = lift(_vehicle.wrap)
"""``swarmband.dynamics.wrap_angle`` for one angle (:func:`swarmband.fields.vehicle.wrap`,
the remainder in its floor form, branch-free; equal to NumPy's to a few ulp of ``a``)."""


@inline
def vehicle_params(veh: Arr) -> Any:
    """The :data:`VehicleTerms` of a packed vehicle (load outside loops)."""
    return VehicleTerms(veh[V_GAIN], veh[V_MAX_SPEED], veh[V_MAX_TURN], veh[V_K_HEADING],
                        veh[V_MAX_ACCEL], veh[V_STOP])


@inline
def vehicle_params_of(veh: Arr, b: Any) -> Any:
    """The :data:`VehicleTerms` of column b of packed vehicles ``[N_VEHICLE, B]``, read as
    ``veh[K, b]`` (a column view ``veh[:, b]`` is strided: a loop over b gathers it)."""
    return VehicleTerms(veh[V_GAIN, b], veh[V_MAX_SPEED, b], veh[V_MAX_TURN, b],
                        veh[V_K_HEADING, b], veh[V_MAX_ACCEL, b], veh[V_STOP, b])


_holonomic_move = lift(_vehicle.holonomic_move)


@inline
def holonomic(px: Any, py: Any, th: Any, ux: Any, uy: Any, vp: Any,
              dt: Any) -> tuple[Any, Any, Any, Any]:
    """``dynamics.holonomic.step`` for one robot: ``(x, y, theta, v)`` after dt
    (:func:`swarmband.fields.vehicle.holonomic_move`); ``vp`` from :func:`vehicle_params`.
    Branch-free."""
    return _holonomic_move(px, py, th, ux, uy, vp.gain, vp.max_speed, vp.stop_speed, dt)


unicycle = lift(_vehicle.unicycle_move)
"""``dynamics.unicycle.step`` for one robot, ``(px, py, th, v, ux, uy, vp, dt)`` with ``vp``
from :func:`vehicle_params` (:func:`swarmband.fields.vehicle.unicycle_move`)."""
