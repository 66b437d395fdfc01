"""All-pairs kernels: small swarms, one robot's controller call, and integration alone.

A robot's repulsion is a loop over every other robot, vectorised with selects; the few pairs
the fast form cannot decide (squared distance within a few ulp of the sensing radius, or so
small that it underflows) are flagged and redone exactly by :func:`_core.exact_pair`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels._core import (
    exact_pair,
    formation_params,
    formation_velocity,
    holonomic,
    pair_factor,
    unicycle,
    vehicle_params,
)
from swarmband.kernels._jit import c, inline, kernel, parallel_kernel
from swarmband.kernels._pack import (
    A_AVOID,
    CUT2_HI,
    CUT2_LO,
    DR_AVOID,
    KAPPA,
    MODEL_HOLONOMIC,
    RADIUS,
)

Arr = Any

# Below this squared distance d^2 has lost precision to underflow: such pairs go the exact way.
SMALL64 = 1e-250
SMALL32 = 1e-30


@inline
def small_d2(like: Any) -> Any:
    """The squared distance below which a pair is treated exactly (see :data:`SMALL64`)."""
    tiny64 = c(SMALL64, like)  # 0 in float32
    return tiny64 if tiny64 != c(0.0, like) else c(SMALL32, like)


@inline
def is_rare(d2: Any, dx: Any, dy: Any, lo: Any, hi: Any, small: Any) -> Any:
    """Whether a pair needs :func:`exact_pair`: at the sensing radius, or a tiny offset."""
    zero = c(0.0, d2)
    return ((d2 > lo) & (d2 <= hi)) | ((d2 <= small) & ((dx != zero) | (dy != zero)))


@inline
def sense_params(pk: Arr, b: int) -> tuple[Any, Any, Any, Any, Any, Any]:
    """``(cut2_lo, cut2_hi, radius, kappa, alpha_avoid, dR_avoid)`` of column b: the pair
    test of :func:`is_rare` and the inputs of :func:`exact_term`."""
    return pk[CUT2_LO, b], pk[CUT2_HI, b], pk[RADIUS, b], pk[KAPPA, b], pk[A_AVOID, b], \
        pk[DR_AVOID, b]


@inline
def exact_term(xi: Any, yi: Any, xj: Any, yj: Any, sp: tuple[Any, ...]) -> tuple[float, float]:
    """:func:`exact_pair` in float64 for inputs of any float type (``sp`` from
    :func:`sense_params`)."""
    return exact_pair(np.float64(xi), np.float64(yi), np.float64(xj), np.float64(yj),
                      np.float64(sp[2]), np.float64(sp[4]), np.float64(sp[5]),
                      np.float64(sp[3]))


@inline
def dense_repulsion(xi: Any, yi: Any, xs: Arr, ys: Arr, sp: tuple[Any, ...]) -> tuple[Any, Any]:
    """``sum_j S_avoid(r_ij) unit(p_i - p_j)`` over the sensed ``(xs[j], ys[j])``.

    A pair is sensed where ``hypot(p_i - p_j) <= radius`` and ``p_i != p_j`` (so the robot
    itself, if listed, contributes nothing), as in ``control.sense`` and
    ``fields.pairwise_avoidance``. ``sp`` from :func:`sense_params`.
    """
    zero = c(0.0, xi)
    one = c(1.0, xi)
    lo = sp[0]
    hi = sp[1]
    ap = (sp[3], sp[4], sp[5])
    small = small_d2(xi)
    ax = zero
    ay = zero
    rare = 0
    for j in range(xs.shape[0]):
        dx = xi - xs[j]
        dy = yi - ys[j]
        d2 = dx * dx + dy * dy
        ok = (d2 <= lo) & (d2 > small)
        rare += is_rare(d2, dx, dy, lo, hi, small)
        # (the weight is computed for every candidate, kept by a 0/1 factor: branch-free)
        f = pair_factor(max(d2, small), ap) * (one if ok else zero)
        ax += f * dx
        ay += f * dy
    if rare > 0:
        for j in range(xs.shape[0]):
            dx = xi - xs[j]
            dy = yi - ys[j]
            d2 = dx * dx + dy * dy
            if is_rare(d2, dx, dy, lo, hi, small):
                ex, ey = exact_term(xi, yi, xs[j], ys[j], sp)
                ax += c(ex, xi)
                ay += c(ey, xi)
    return ax, ay


@kernel
def dense_step(x: Arr, y: Arr, th: Arr, v: Arr, pk: Arr, veh: Arr, model: int, dt: Any,
               ffx: Any, ffy: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr) -> None:
    """One synchronous step of a swarm, all pairs, serial.

    Args:
        x, y, th, v: ``[n]`` state columns (float64 or float32, one type for all).
        pk: ``[N_PARAMS, 1]`` packed formation; veh: ``[N_VEHICLE]`` vehicle parameters.
        model: -1 field only (``ox, oy`` = the field vectors), 0 holonomic, 1 unicycle.
        dt: seconds; ffx, ffy: a velocity added to every robot's field vector (feedforward).
        ox, oy, oth, ov: ``[n]`` outputs (the new state), distinct from the inputs.
    """
    n = x.shape[0]
    fp = formation_params(pk, 0)
    sp = sense_params(pk, 0)
    vp = vehicle_params(veh)
    for i in range(n):
        fx, fy = formation_velocity(x[i], y[i], fp)
        ax, ay = dense_repulsion(x[i], y[i], x, y, sp)
        ux = fx + ax + ffx
        uy = fy + ay + ffy
        if model < 0:
            ox[i] = ux
            oy[i] = uy
        elif model == MODEL_HOLONOMIC:
            ox[i], oy[i], oth[i], ov[i] = holonomic(x[i], y[i], th[i], ux, uy, vp, dt)
        else:
            ox[i], oy[i], oth[i], ov[i] = unicycle(x[i], y[i], th[i], v[i], ux, uy, vp, dt)


@kernel
def robot_kernel(px: float, py: float, nb: Arr, pk: Arr) -> tuple[float, float]:
    """One robot's field vector (28)/(30) from its position and its neighbours ``[m, 2]``.

    ``pk`` is a packed formation ``[N_PARAMS]`` (float64): the robot's own controller, as
    ``swarmband.control.robot_velocity`` computes it; neighbours beyond the sensing radius,
    and any at the robot's own position, are ignored.
    """
    p2 = pk.reshape((pk.shape[0], 1))
    fx, fy = formation_velocity(px, py, formation_params(p2, 0))
    ax, ay = dense_repulsion(px, py, nb[:, 0], nb[:, 1], sense_params(p2, 0))
    return fx + ax, fy + ay


@inline
def _integrate(x: Arr, y: Arr, th: Arr, v: Arr, ux: Arr, uy: Arr, veh: Arr, model: int,
              dt: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr) -> None:
    """Only the vehicle step: ``(x, y, th, v)`` moved by the field vectors ``(ux, uy)``."""
    vp = vehicle_params(veh)
    for i in prange(x.shape[0]):
        if model == MODEL_HOLONOMIC:
            ox[i], oy[i], oth[i], ov[i] = holonomic(x[i], y[i], th[i], ux[i], uy[i], vp, dt)
        else:
            ox[i], oy[i], oth[i], ov[i] = unicycle(x[i], y[i], th[i], v[i], ux[i], uy[i],
                                                   vp, dt)


@parallel_kernel
def integrate(x: Arr, y: Arr, th: Arr, v: Arr, ux: Arr, uy: Arr, veh: Arr, model: int,
              dt: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr) -> None:
    """:func:`_integrate` on Numba's thread pool (``prange`` loops in parallel)."""
    _integrate(x, y, th, v, ux, uy, veh, model, dt, ox, oy, oth, ov)


@kernel
def integrate_serial(x: Arr, y: Arr, th: Arr, v: Arr, ux: Arr, uy: Arr, veh: Arr, model: int,
                     dt: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr) -> None:
    """:func:`_integrate` on the calling thread (no thread-pool launch: small problems)."""
    _integrate(x, y, th, v, ux, uy, veh, model, dt, ox, oy, oth, ov)
