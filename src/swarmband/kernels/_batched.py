"""B independent small swarms stepped together, vectorised across swarms.

The state is held robot-major across swarms, ``x[i, b]`` (``[n, B]`` per column), and the
packed parameters ``[N_PARAMS, B]``, so that every inner loop runs over consecutive swarms
with unit stride: one SIMD lane per swarm, each with its own formation, centre, heading and
sensing radius. A swarm's pairs are visited once each (i < j): the repulsion of a pair is
the same on both robots with opposite signs (same distance, same parameters), exactly as the
reference computes it for each robot separately; two robots at the very same point are
pushed apart by the tie-break of E23, robot i's id in its swarm being i.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels._core import (
    avoid_params,
    car,
    car_params_of,
    formation_params,
    formation_velocity,
    holonomic,
    pair_factor,
    steering,
    unicycle,
    vehicle_params_of,
)
from swarmband.kernels._dense import is_rare, rare_term, sense_params, small_d2
from swarmband.kernels._even import even_lanes, even_lanes_work
from swarmband.kernels._fastmath import c
from swarmband.kernels._jit import block, inline, twins
from swarmband.kernels._observe import observe_swarms
from swarmband.kernels._pack import CUT2_HI, CUT2_LO, MODEL_ACKERMANN, MODEL_HOLONOMIC
from swarmband.kernels._records import EnvMode, Look, State

Arr = Any

SWARMS_PER_TASK = 128


@inline
def _formation_terms(ub0: Any, s: State, pk: Arr, ux: Arr, uy: Arr) -> None:
    """``ux, uy`` ``[n, m]`` = the formation terms of (28)/(30) of swarms ``ub0 + q``."""
    x, y = s.x, s.y  # (once: a read of the named tuple in a loop takes a reference count)
    for i in range(ux.shape[0]):
        for q in range(ux.shape[1]):
            b = ub0 + np.uint64(q)
            ux[i, q], uy[i, q] = formation_velocity(x[i, b], y[i, b], formation_params(pk, b))


@inline
def _pair_sums(ub0: Any, s: State, pk: Arr, ux: Arr, uy: Arr) -> Arr:
    """Adds the repulsion of every pair (i < j) in the fast form, masked, to ``ux, uy``
    ``[n, m]``; returns ``[m]`` how many pairs of each swarm need :func:`_rare_pairs`."""
    x, y = s.x, s.y
    n = ux.shape[0]
    m = ux.shape[1]
    zero = c(0.0, x[0, ub0])
    one = c(1.0, zero)
    small = small_d2(zero)
    rare = np.zeros(m, dtype=np.int64)
    for i in range(n):
        for j in range(i + 1, n):
            for q in range(m):
                b = ub0 + np.uint64(q)
                dx = x[i, b] - x[j, b]
                dy = y[i, b] - y[j, b]
                d2 = dx * dx + dy * dy
                lo = pk[CUT2_LO, b]
                ok = (d2 <= lo) & (d2 > small)
                rare[q] += is_rare(d2, lo, pk[CUT2_HI, b], small)
                f = pair_factor(max(d2, small), avoid_params(pk, b)) * (one if ok else zero)
                ux[i, q] += f * dx
                uy[i, q] += f * dy
                ux[j, q] -= f * dx
                uy[j, q] -= f * dy
    return rare


@inline
def _rare_pairs(b: Any, q: int, s: State, pk: Arr, ux: Arr, uy: Arr) -> None:
    """Adds the exact terms of swarm b's pairs that :func:`is_rare` flags (at the sensing
    radius, tiny offsets, and coincident robots: the tie-break of E23) to column q."""
    x, y = s.x, s.y
    zero = c(0.0, x[0, b])
    small = small_d2(zero)
    sp = sense_params(pk, b)
    for i in range(ux.shape[0]):
        for j in range(i + 1, ux.shape[0]):
            dx = x[i, b] - x[j, b]
            dy = y[i, b] - y[j, b]
            d2 = dx * dx + dy * dy
            if is_rare(d2, sp.cut2_lo, sp.cut2_hi, small):
                ex, ey = rare_term(x[i, b], y[i, b], x[j, b], y[j, b], i, j, sp)
                ux[i, q] += c(ex, zero)
                uy[i, q] += c(ey, zero)
                ux[j, q] -= c(ex, zero)
                uy[j, q] -= c(ey, zero)


@inline
def _vehicle_step(ub0: Any, s: State, ux: Arr, uy: Arr, veh: Arr, ff: Arr, model: int, dt: Any,
                  out: State) -> None:
    """``out`` = the robots of swarms ``ub0 + q`` moved by the field vectors plus the
    feedforward (model -1: ``out.x, out.y`` = the field vectors)."""
    x, y, th, v = s
    ox, oy, oth, ov = out
    for i in range(ux.shape[0]):
        for q in range(ux.shape[1]):
            b = ub0 + np.uint64(q)
            zero = c(0.0, ff[0, b])
            fx = steering(ux[i, q], zero, zero, ff[0, b])  # (28)
            fy = steering(uy[i, q], zero, zero, ff[1, b])
            if model < 0:
                ox[i, b] = fx
                oy[i, b] = fy
            elif model == MODEL_HOLONOMIC:
                ox[i, b], oy[i, b], oth[i, b], ov[i, b] = holonomic(
                    x[i, b], y[i, b], th[i, b], fx, fy, vehicle_params_of(veh, b), dt)
            else:
                ox[i, b], oy[i, b], oth[i, b], ov[i, b] = unicycle(
                    x[i, b], y[i, b], th[i, b], v[i, b], fx, fy, vehicle_params_of(veh, b), dt)


@inline
def _span(task: Any, state: State) -> tuple[Any, int]:
    """``(ub0, m)``: the first swarm of task ``task`` and how many it has. Swarm b = ub0 + q
    as an unsigned index: b0 + q in int64, with task an argument that LLVM cannot prove >= 0,
    kept Numba's negative-index select on every access, and the loops over q gathered
    instead of loading consecutive swarms."""
    b0 = task * SWARMS_PER_TASK
    return np.uint64(b0), min(state.x.shape[1], b0 + SWARMS_PER_TASK) - b0


@inline
def _field_and_repulsion(ub0: Any, state: State, pk: Arr, ux: Arr, uy: Arr, field: bool) -> None:
    """Adds to ``ux, uy`` ``[n, m]`` the formation terms of (28)/(30) (with ``field``) and
    the repulsion of every pair of swarms ``ub0 + q``."""
    if field:
        _formation_terms(ub0, state, pk, ux, uy)
    rare = _pair_sums(ub0, state, pk, ux, uy)
    for q in range(ux.shape[1]):
        if rare[q] != 0:
            _rare_pairs(ub0 + np.uint64(q), q, state, pk, ux, uy)


@block
def _batched_task(task: Any, state: State, pk: Arr, veh: Arr, ff: Arr, model: int, dt: Any,
                  out: State) -> None:
    """Task ``task`` (the swarms from ``task * SWARMS_PER_TASK`` on) of one synchronous step
    of B swarms of n robots; both step kernels call it (one compiled body serves both, and
    Numba's parallel passes are not run over it).

    Args:
        task: int64, ``0 <= task < ceil(B / SWARMS_PER_TASK)``.
        state: the columns ``[n, B]`` (float64 or float32).
        pk: ``[N_PARAMS, B]`` packed formations; veh: ``[N_VEHICLE, B]``.
        ff: ``[2, B]`` a velocity added to the field vectors of each swarm (feedforward).
        model: -1 field only (``out.x, out.y`` = field vectors), 0 holonomic, 1 unicycle.
        dt: seconds.
        out: ``[n, B]`` the new state.
    """
    n = state.x.shape[0]
    ub0, m = _span(task, state)
    ux = np.empty((n, m), dtype=state.x.dtype)
    uy = np.empty((n, m), dtype=state.x.dtype)
    _field_and_repulsion(ub0, state, pk, ux, uy, True)
    _vehicle_step(ub0, state, ux, uy, veh, ff, model, dt, out)


def batched_step(state: State, pk: Arr, veh: Arr, ff: Arr, model: int, dt: Any,
                 out: State) -> None:
    """One step of B swarms (:func:`_batched_task`, the same arguments), a task each."""
    for task in prange((state.x.shape[1] + SWARMS_PER_TASK - 1) // SWARMS_PER_TASK):
        # (task as int64: prange's index is unsigned, and a second integer type would
        # compile the task again)
        _batched_task(np.int64(task), state, pk, veh, ff, model, dt, out)


batched_step, batched_step_serial = twins(batched_step)


@inline
def _car_step(ub0: Any, s: State, ux: Arr, uy: Arr, veh: Arr, ff: Arr, dt: Any,
              out: State) -> None:
    """``out`` = the Ackermann cars of swarms ``ub0 + q`` moved by the field vectors plus the
    feedforward (as :func:`_vehicle_step`)."""
    x, y, th, v = s
    ox, oy, oth, ov = out
    for i in range(ux.shape[0]):
        for q in range(ux.shape[1]):
            b = ub0 + np.uint64(q)
            cp = car_params_of(veh, b)
            # (28) with the feedforward: steering(u, 0, 0, ff), whose zeros add nothing
            fx, fy = ux[i, q] + ff[0, b], uy[i, q] + ff[1, b]
            ox[i, b], oy[i, b], oth[i, b], ov[i, b] = car(x[i, b], y[i, b], th[i, b], v[i, b],
                                                          fx, fy, cp, dt)  # fmt: skip


@block
def _env_task(task: Any, state: State, pk: Arr, ev: Arr, veh: Arr, ff: Arr, res: Arr,
              mode: EnvMode, look: Look, out: State) -> None:
    """Task ``task`` of one step of B swarms driven as learning environments: the paper's
    field (28)/(30) or, with ``mode.even``, the even mode's command
    (``swarmband.kernels._even``: its packed terms ``ev`` ``[N_EVEN, B]``, ``mode.m``
    neighbours per side, closed ellipses or arcs), plus each robot's residual ``res``
    ``[2, n, B]`` (field units), then the vehicle models (:func:`_batched_task`'s other
    arguments), then, with ``look.on``, the observations of the new state
    (:class:`~._records.Look`: one pass of the thread pool where two took a launch each).
    float64."""
    model, even, m, closed, dt = mode
    n = state.x.shape[0]
    ub0, mm = _span(task, state)
    ux = np.zeros((n, mm), dtype=state.x.dtype)
    uy = np.zeros((n, mm), dtype=state.x.dtype)
    _field_and_repulsion(ub0, state, pk, ux, uy, not even)
    if even:
        even_lanes(ub0, state, pk, ev, closed, ux, uy, even_lanes_work(n, m, mm))
    for i in range(n):
        for q in range(mm):
            b = ub0 + np.uint64(q)
            ux[i, q] += res[0, i, b]
            uy[i, q] += res[1, i, b]
    if model == MODEL_ACKERMANN:
        _car_step(ub0, state, ux, uy, veh, ff, dt, out)
    else:
        _vehicle_step(ub0, state, ux, uy, veh, ff, model, dt, out)
    if look.on:
        observe_swarms(ub0, mm, out, look.pk, look.shape, look.K, look.radius, look.touch,
                       look.obs, look.terms)  # fmt: skip


def env_step(state: State, pk: Arr, ev: Arr, veh: Arr, ff: Arr, res: Arr, mode: EnvMode,
             look: Look, out: State) -> None:
    """One step of B environments' swarms (:func:`_env_task`, the same arguments)."""
    for task in prange((state.x.shape[1] + SWARMS_PER_TASK - 1) // SWARMS_PER_TASK):
        _env_task(np.int64(task), state, pk, ev, veh, ff, res, mode, look, out)


env_step, env_step_serial = twins(env_step)
