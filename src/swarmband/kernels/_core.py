"""The per-robot mathematics of the kernels, inlined into every loop that uses it.

The physics terms are those of ``swarmband.fields``, lifted (``kernels._lift.lift``): the
very source the NumPy reference evaluates, compiled with the kernels' primitives. Here are
the kernel sides of them, written branch-free (selects instead of ``if``) so that LLVM
vectorises the loops over robots or pairs:

- :func:`formation_velocity`: ``fields.combined.band_field`` (23) or ``line_pull`` (30) at a
  world position, with the formation frame, elliptic distance and normal computed for the
  kernels (reciprocals, no ``hypot``);
- :func:`pair_factor`: ``fields.avoid.avoid_strength`` (25) divided by the distance, so that
  ``pair_factor * (dx, dy)`` is one term of ``pairwise_avoidance``;
- :func:`exact_pair`: the same term through ``hypot`` and the scaled unit vector, for the rare
  pairs the fast form cannot decide or represent (at the sensing radius, subnormal offsets);
- :func:`tie_unit` and :func:`s_avoid_zero`: ``fields.avoid.tie_unit`` and S_avoid(0), the
  push between two robots at the very same point (E23);
- ``steering``: ``fields.combined.steering``, the sum (28) with the feedforward term;
- :func:`holonomic` and :func:`unicycle`: ``swarmband.dynamics.holonomic.step`` and
  ``unicycle.step`` for one robot.

Parameters come as a packed ``[N_PARAMS, B]`` array and a column ``b`` (see ``_pack``).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from swarmband.fields import vehicle as _vehicle
from swarmband.fields.avoid import avoid_strength
from swarmband.fields.avoid import tie_unit as tie_term
from swarmband.fields.combined import band_field, line_pull
from swarmband.fields.combined import steering as steering_term
from swarmband.kernels._fastmath import c
from swarmband.kernels._jit import inline
from swarmband.kernels._lift import lift, norm_floor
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
    V_K_SPEED,
    V_MAX_ACCEL,
    V_MAX_REVERSE,
    V_MAX_SPEED,
    V_MAX_STEER,
    V_MAX_TURN,
    V_STOP,
    V_V_MIN,
    V_WHEELBASE,
)

Arr = Any  # a Numba array inside the kernels

# Named parameter records (Numba compiles named tuples like tuples: no cost, and no
# positional unpacking of a dozen values whose order must be remembered).
FormationTerms = namedtuple(
    "FormationTerms",
    "cx cy cos sin inv_g inv_g2 alpha_out r_out alpha_in r_in R_star alpha_perp_in alpha_perp_out "
    "flow_perp line weight",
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


_band_field = lift(band_field)
_line_pull = lift(line_pull)
_avoid_strength = lift(avoid_strength)
_avoid_strength_exact = lift(avoid_strength, exact=True)
_tie_term = lift(tie_term)
# The sum (28) with the feedforward, one component: ``steering(fx, ax, ox, ffx)``.
steering = lift(steering_term)


@inline
def formation_velocity(px: Any, py: Any, fp: Any) -> tuple[Any, Any]:
    """The formation field at world position (px, py): (23), or (30) where ``LINE`` is 1.

    The operations of ``swarmband.fields.formation_field``: formation frame ``R(-phi)(p - c)``,
    ``r = |(x, y / gamma)|``, outward normal ``unit(x, y / gamma^2)`` (scaled by its larger
    component, as ``fields.frame.unit``), then the lifted terms ``band_field`` (23) and
    ``line_pull`` (30), blended by ``LINE`` (exact for 0/1), all of it times ``FORM_W`` (1; 0
    where the caller adds formation terms of its own). Branch-free. ``fp`` from
    :func:`formation_params` (it carries the names the terms read).
    """
    cx, cy, cs, sn = fp.cx, fp.cy, fp.cos, fp.sin
    inv_g, inv_g2, lf, fw = fp.inv_g, fp.inv_g2, fp.line, fp.weight
    one = c(1.0, px)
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
    bx, by = _band_field(r, y, nx, ny, fp)
    lx, ly = _line_pull(r, nx, ny, fp)
    # (30) where LINE = 1, (23) where 0: a blend, exact for 0/1.
    keep = one - lf
    vfx = fw * (keep * bx + lf * lx)
    vfy = fw * (keep * by + lf * ly)
    return cs * vfx - sn * vfy, sn * vfx + cs * vfy


@inline
def pair_factor(d2: Any, ap: Any) -> Any:
    """``S_avoid(d) / d`` for squared distance ``d2``: ``(dx, dy) * factor`` is the repulsion
    (the lifted ``avoid_strength`` with ``per = d``: one division).

    ``ap``: ``(kappa, alpha, dR_avoid)``, the :data:`AvoidTerms` of :func:`avoid_params`.
    """
    kappa, alpha, dR_avoid = ap
    dist = math.sqrt(d2)
    return _avoid_strength(dist, alpha, dR_avoid, kappa, dist)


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
    w = _avoid_strength_exact(dist, alpha, dR_avoid, kappa, 1.0)
    m = max(abs(dx), abs(dy))
    sx = dx / m
    sy = dy / m
    nrm = math.hypot(sx, sy)
    return w * (sx / nrm), w * (sy / nrm)


@inline
def tie_unit(i: Any, j: Any) -> tuple[float, float]:
    """``swarmband.fields.tie_direction(i, j)`` for two integer ids, float64: the lifted
    ``fields.avoid.tie_unit`` on the ids as int64 (the same wrapping uint64 hash, bit for bit
    the NumPy one)."""
    return _tie_term(np.int64(i), np.int64(j))


@inline
def s_avoid_zero(alpha: float, dR_avoid: float, kappa: float) -> float:
    """``swarmband.fields.s_avoid(0)``: ``kappa / (1 + exp(-alpha_avoid dR_avoid))``, float64."""
    return _avoid_strength_exact(0.0, alpha, dR_avoid, kappa, 1.0)  # type: ignore[no-any-return]


# The vehicle models, written once in swarmband.fields.vehicle and lifted (kernels._lift).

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

car = lift(_vehicle.car_move)
"""``dynamics.ackermann.step`` for one car, ``(px, py, th, v, ux, uy, cp, dt)`` with ``cp``
from :func:`car_params_of` (:func:`swarmband.fields.vehicle.car_move`)."""


@inline
def car_params_of(veh: Arr, b: Any) -> Any:
    """The :class:`~swarmband.fields.vehicle.CarLimits` of column b of packed vehicles."""
    return _vehicle.CarLimits(veh[V_GAIN, b], veh[V_MAX_SPEED, b], veh[V_STOP, b],
                              veh[V_WHEELBASE, b], veh[V_MAX_STEER, b], veh[V_MAX_ACCEL, b],
                              veh[V_K_HEADING, b], veh[V_K_SPEED, b], veh[V_V_MIN, b],
                              veh[V_MAX_REVERSE, b])  # fmt: skip
