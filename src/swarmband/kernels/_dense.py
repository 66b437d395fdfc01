"""All-pairs kernels: small swarms, one robot's controller call, and integration alone.

A robot's repulsion is a loop over every other robot, vectorised with selects; the few pairs
the fast form cannot decide (squared distance within a few ulp of the sensing radius, or so
small that it underflows) are flagged and redone exactly by :func:`_core.exact_pair`. A zero
offset is flagged too: every robot meets its own entry once, so a count above that means a
robot at its very position, pushed by the tie-break of E23 (:func:`coincident_term`).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels._core import (
    AvoidTerms,
    exact_pair,
    formation_params,
    formation_velocity,
    holonomic,
    pair_factor,
    s_avoid_zero,
    steering,
    tie_unit,
    unicycle,
    vehicle_params,
)
from swarmband.kernels._fastmath import c
from swarmband.kernels._jit import block, inline, kernel, twins
from swarmband.kernels._pack import (
    A_AVOID,
    BAND64,
    CUT2_HI,
    CUT2_LO,
    DR_AVOID,
    KAPPA,
    MODEL_HOLONOMIC,
    RADIUS,
)
from swarmband.kernels._records import Drive, State

Arr = Any

# Below this squared distance d^2 has lost precision to underflow: such pairs go the exact way.
SMALL64 = 1e-250
SMALL32 = 1e-30

NO_IDS = np.zeros(0, dtype=np.int64)  # ids unknown: a coincident entry contributes nothing


@inline
def small_d2(like: Any) -> Any:
    """The squared distance below which a pair is treated exactly (see :data:`SMALL64`)."""
    tiny64 = c(SMALL64, like)  # 0 in float32
    return tiny64 if tiny64 != c(0.0, like) else c(SMALL32, like)


@inline
def is_rare(d2: Any, lo: Any, hi: Any, small: Any) -> Any:
    """Whether a pair leaves the fast form: at the sensing radius, or a tiny offset (then
    :func:`exact_pair`), or a zero one (the robot itself, or a robot at its very position:
    :func:`coincident_term`)."""
    return ((d2 > lo) & (d2 <= hi)) | (d2 <= small)


@inline
def radius_band(r: float) -> tuple[float, float]:
    """``(lo, hi)`` for :func:`within`: the squared distances below which a pair is within
    ``r`` and above which it is not (float64; as ``_pack``'s ``CUT2_LO``, ``CUT2_HI``)."""
    r2 = r * r
    return r2 * (1.0 - BAND64), r2 * (1.0 + BAND64)


@inline
def within(dx: float, dy: float, d2: float, lo: float, hi: float, r: float) -> bool:
    """Whether an offset ``(dx, dy)`` (squared length ``d2``) is within ``r`` as
    :func:`swarmband.control.sense` decides it (``hypot <= r``): by ``d2`` except inside
    :func:`radius_band`'s band, where ``hypot`` does."""
    return d2 <= lo or (d2 <= hi and math.hypot(dx, dy) <= r)


SenseTerms = namedtuple("SenseTerms", "cut2_lo cut2_hi radius kappa alpha dR_avoid")


@inline
def sense_params(pk: Arr, b: int) -> Any:
    """The :data:`SenseTerms` of column b: the pair test of :func:`is_rare` (``cut2_lo``,
    ``cut2_hi``) and the inputs of :func:`exact_term`."""
    return SenseTerms(pk[CUT2_LO, b], pk[CUT2_HI, b], pk[RADIUS, b], pk[KAPPA, b],
                      pk[A_AVOID, b], pk[DR_AVOID, b])


@inline
def avoid_of(sp: Any) -> Any:
    """The :data:`~swarmband.kernels._core.AvoidTerms` of :data:`SenseTerms`."""
    return AvoidTerms(sp.kappa, sp.alpha, sp.dR_avoid)


@block  # (called, not inlined, as coincident_term: the rare path, compiled once)
def exact_term(xi: Any, yi: Any, xj: Any, yj: Any, sp: Any) -> tuple[float, float]:
    """:func:`exact_pair` in float64 for inputs of any float type (``sp`` from
    :func:`sense_params`)."""
    return exact_pair(np.float64(xi), np.float64(yi), np.float64(xj), np.float64(yj),
                      np.float64(sp.radius), np.float64(sp.alpha), np.float64(sp.dR_avoid),
                      np.float64(sp.kappa))


@block
def coincident_term(me: Any, other: Any, sp: Any) -> tuple[float, float]:
    """The push on robot ``me`` from robot ``other`` at its very position (E23), float64:
    ``S_avoid(0) tie_direction(me, other)``, as ``fields.pairwise_avoidance`` with ids
    (``sp`` from :func:`sense_params`)."""
    w = s_avoid_zero(np.float64(sp.alpha), np.float64(sp.dR_avoid), np.float64(sp.kappa))
    ux, uy = tie_unit(me, other)
    return w * ux, w * uy


@inline
def rare_term(xi: Any, yi: Any, xj: Any, yj: Any, me: Any, other: Any,
              sp: Any) -> tuple[float, float]:
    """The exact push on robot ``me`` at ``(xi, yi)`` from robot ``other`` at ``(xj, yj)``,
    a pair that :func:`is_rare` flags: the tie-break of E23 (:func:`coincident_term`) where
    the two are at one point, else :func:`exact_term`; float64."""
    if (xi == xj) & (yi == yj):
        return coincident_term(me, other, sp)
    return exact_term(xi, yi, xj, yj, sp)


@inline
def dense_repulsion(xi: Any, yi: Any, xs: Arr, ys: Arr, sp: Any, me: Any,
                    ids: Arr, listed: int) -> tuple[Any, Any]:
    """``sum_j S_avoid(r_ij) unit(p_i - p_j)`` over the sensed ``(xs[j], ys[j])``.

    A pair is sensed where ``hypot(p_i - p_j) <= radius``, as in ``control.sense`` and
    ``fields.pairwise_avoidance``. An entry at the robot's very position pushes it by
    :func:`coincident_term` where its id ``ids[j]`` differs from the robot's own ``me``, and
    contributes nothing where the ids are the same (the robot itself) or unknown
    (``ids`` empty). ``sp`` from :func:`sense_params`; ``listed``: 1 where the robot itself
    is among the entries (its zero offset is then expected once), else 0.
    """
    zero = c(0.0, xi)
    one = c(1.0, xi)
    lo = sp.cut2_lo
    hi = sp.cut2_hi
    ap = avoid_of(sp)
    small = small_d2(xi)
    ax = zero
    ay = zero
    rare = 0
    for j in range(xs.shape[0]):
        dx = xi - xs[j]
        dy = yi - ys[j]
        d2 = dx * dx + dy * dy
        ok = (d2 <= lo) & (d2 > small)
        rare += is_rare(d2, lo, hi, small)
        # (the weight is computed for every candidate, kept by a 0/1 factor: branch-free)
        f = pair_factor(max(d2, small), ap) * (one if ok else zero)
        ax += f * dx
        ay += f * dy
    if rare > listed:
        known = ids.shape[0] > 0
        for j in range(xs.shape[0]):
            dx = xi - xs[j]
            dy = yi - ys[j]
            d2 = dx * dx + dy * dy
            if is_rare(d2, lo, hi, small):
                if (dx == zero) & (dy == zero):
                    if known and ids[j] != me:
                        ex, ey = coincident_term(me, ids[j], sp)
                        ax += c(ex, xi)
                        ay += c(ey, xi)
                else:
                    ex, ey = exact_term(xi, yi, xs[j], ys[j], sp)
                    ax += c(ex, xi)
                    ay += c(ey, xi)
    return ax, ay


@kernel
def dense_step(state: State, tid: Arr, pk: Arr, veh: Arr, drive: Drive, out: State) -> None:
    """One synchronous step of a swarm, all pairs, serial.

    Args:
        state: the columns ``[n]`` (float64 or float32, one type for all).
        tid: ``[n]`` int64 the robots' ids, for the tie-break of coincident robots (E23).
        pk: ``[N_PARAMS, 1]`` packed formation; veh: ``[N_VEHICLE]`` vehicle parameters.
        drive: the model (-1: ``out.x, out.y`` = the field vectors), dt and feedforward.
        out: ``[n]`` the new state, distinct from the inputs.
    """
    x, y, th, v = state
    ox, oy, oth, ov = out  # (once: a read of a named tuple in a loop takes a reference count)
    model, dt, ffx, ffy = drive
    zero = c(0.0, ffx)
    n = x.shape[0]
    fp = formation_params(pk, 0)
    sp = sense_params(pk, 0)
    vp = vehicle_params(veh)
    for i in range(n):
        fx, fy = formation_velocity(x[i], y[i], fp)
        ax, ay = dense_repulsion(x[i], y[i], x, y, sp, tid[i], tid, 1)
        ux = steering(fx, ax, zero, ffx)  # (28): no obstacles in the kernels
        uy = steering(fy, ay, zero, ffy)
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
    ``swarmband.control.robot_velocity`` computes it without ids; neighbours beyond the
    sensing radius, and any at the robot's own position, are ignored.
    """
    return robot_kernel_ids(px, py, nb, pk, -1, NO_IDS)


@kernel
def robot_kernel_ids(px: float, py: float, nb: Arr, pk: Arr, me: int,
                     ids: Arr) -> tuple[float, float]:
    """:func:`robot_kernel` with the robot's id ``me`` and its neighbours' ``ids`` ``[m]``
    (int64): a neighbour at the robot's very position pushes it by the tie-break of E23
    (``control.robot_velocity`` with ``robot_id``, ``neighbour_ids``)."""
    p2 = pk.reshape((pk.shape[0], 1))
    fx, fy = formation_velocity(px, py, formation_params(p2, 0))
    ax, ay = dense_repulsion(px, py, nb[:, 0], nb[:, 1], sense_params(p2, 0), me, ids, 0)
    return fx + ax, fy + ay


def integrate(x: Arr, y: Arr, th: Arr, v: Arr, ux: Arr, uy: Arr, veh: Arr, model: int,
              dt: Any, ox: Arr, oy: Arr, oth: Arr, ov: Arr) -> None:
    """Only the vehicle step: ``(x, y, th, v)`` moved by the field vectors ``(ux, uy)``
    into ``(ox, oy, oth, ov)``, all ``[n]``."""
    vp = vehicle_params(veh)
    for i in prange(x.shape[0]):
        if model == MODEL_HOLONOMIC:
            ox[i], oy[i], oth[i], ov[i] = holonomic(x[i], y[i], th[i], ux[i], uy[i], vp, dt)
        else:
            ox[i], oy[i], oth[i], ov[i] = unicycle(x[i], y[i], th[i], v[i], ux[i], uy[i],
                                                   vp, dt)


integrate, integrate_serial = twins(integrate)


def table_repulsion(px: Arr, py: Arr, qx: Arr, qy: Arr, mask: Arr, alpha: Arr, dR: Arr,
                    kappa: Arr, ox: Arr, oy: Arr) -> None:
    """``fields.pairwise_avoidance(p, q, mask, alpha, dR, kappa)`` where each robot has its
    own picture of the others (what it last heard), float64; ``table_repulsion`` on Numba's
    thread pool, ``table_repulsion_serial`` on the calling thread (small swarms).

    Args:
        px, py: ``[n]`` the robots' own positions.
        qx, qy: ``[n, m]`` entry j as robot i believes it; mask: ``[n, m]`` booleans, True
            where robot i senses entry j (never itself).
        alpha, dR, kappa: ``[n]`` each robot's S_avoid constants.
        ox, oy: ``[n]`` the repulsion on each robot (written).

    A sensed entry at the robot's very position pushes it by ``S_avoid(0)
    tie_direction(i, j)`` (E23, the row and column indices as ids, as the reference).
    """
    for i in prange(px.shape[0]):
        ax = 0.0
        ay = 0.0
        for j in range(qx.shape[1]):
            if mask[i, j]:
                dx = px[i] - qx[i, j]
                dy = py[i] - qy[i, j]
                if (dx == 0.0) & (dy == 0.0):
                    w0 = s_avoid_zero(alpha[i], dR[i], kappa[i])
                    tx, ty = tie_unit(i, j)
                    ax += w0 * tx
                    ay += w0 * ty
                else:
                    # the exact pair with an infinite radius: the mask has decided who is sensed
                    ex, ey = exact_pair(px[i], py[i], qx[i, j], qy[i, j], np.inf, alpha[i],
                                        dR[i], kappa[i])
                    ax += ex
                    ay += ey
        ox[i] = ax
        oy[i] = ay


table_repulsion, table_repulsion_serial = twins(table_repulsion)
