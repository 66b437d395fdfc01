"""The learning environments' observations and reward terms compiled, for batched swarms:
:func:`swarmband.envs.layout.observe` and :func:`~swarmband.envs.layout.score` with every
robot active and heard at once, one formation per swarm (tests/test_envs_vector.py holds
them equal).

A robot's K nearest sensed neighbours are kept by insertion in ascending squared distance,
ties in the order of their ids (as the reference's stable sort of the distances): the key
is the squared distance with the id in its last bits, so that distances within a relative
``2^-52 n`` of each other order by id.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import prange

from swarmband.kernels._dense import radius_band, within
from swarmband.kernels._fastmath import _AS_F64, _AS_I64, fsincos
from swarmband.kernels._jit import block, inline, twins
from swarmband.kernels._pack import COS, CX, CY, HEADING, SIN
from swarmband.kernels._records import State

Arr = Any

#: Swarms per task of the thread pool.
SWARMS_PER_TASK = 64


@block
def _one_robot(b: Any, i: int, s: State, pk: Arr, shape: Arr, K: int, radius: float,
               touch: float, obs: Arr, terms: Arr) -> None:
    """Robot i of swarm b, one at a time: ``obs[b, i]`` and ``terms[:, b, i]`` (see
    :func:`_observe_task`), exact where a distance is within a few ulp of the radius or of
    touching (``hypot`` decides there, as the reference: :func:`~._dense.within`)."""
    x, y, th, v = s
    n = x.shape[0]
    sense_lo, sense_hi = radius_band(radius)
    touch_lo, touch_hi = radius_band(touch)
    near_d = np.empty(max(K, 1))
    near_j = np.empty(max(K, 1), dtype=np.int64)
    cx, cy, cs, sn, hd = pk[CX, b], pk[CY, b], pk[COS, b], pk[SIN, b], pk[HEADING, b]
    R, g, dR_in, dR_out = shape[0, b], shape[1, b], shape[2, b], shape[3, b]
    o = obs[b, i]
    dx, dy = x[i, b] - cx, y[i, b] - cy
    fx, fy = cs * dx + sn * dy, -sn * dx + cs * dy
    rel = th[i, b] - hd
    o[0], o[1], o[2], o[3], o[4] = fx, fy, math.cos(rel), math.sin(rel), v[i, b]
    for k in range(5):
        o[5 + k] = shape[k, b]
    # the K nearest sensed neighbours (insertion by squared distance, ties by id), the
    # nearest, and contacts
    m = 0
    nearest2 = math.inf
    contact = 0.0
    for j in range(n):
        if j == i:
            continue
        ox, oy = x[j, b] - x[i, b], y[j, b] - y[i, b]
        d2 = ox * ox + oy * oy
        if d2 < touch_lo or (d2 < touch_hi and math.hypot(ox, oy) < touch):
            contact = 1.0  # (closer than touching: strictly)
        if not within(ox, oy, d2, sense_lo, sense_hi, radius):
            continue
        nearest2 = min(nearest2, d2)
        if K == 0 or (m == K and d2 >= near_d[K - 1]):
            continue
        if m < K:
            m += 1
        t = m - 1
        while t > 0 and near_d[t - 1] > d2:
            near_d[t], near_j[t] = near_d[t - 1], near_j[t - 1]
            t -= 1
        near_d[t], near_j[t] = d2, j
    for k in range(K):
        base = 10 + 3 * k
        if k < m:
            j = near_j[k]
            ox, oy = x[j, b] - x[i, b], y[j, b] - y[i, b]
            o[base], o[base + 1], o[base + 2] = cs * ox + sn * oy, -sn * ox + cs * oy, 1.0
        else:
            o[base], o[base + 1], o[base + 2] = 0.0, 0.0, 0.0
    r = math.hypot(fx, fy / g)
    target = _target(R, g, n)
    terms[0, b, i] = 1.0 if (r >= R - dR_in and r <= R + dR_out) else 0.0
    terms[1, b, i] = _gap(math.sqrt(nearest2), target)
    terms[2, b, i] = contact


@inline
def _target(R: float, g: float, n: int) -> float:
    """The even gap on the R* ellipse (Ramanujan's perimeter over n)."""
    bb = g * R
    dd = R - bb
    return math.pi * math.sqrt(2.0 * (R * R + bb * bb) - dd * dd / 2.0) / max(n, 1)


@inline
def _gap(nearest: float, target: float) -> float:
    """The gap term: ``min(|nearest - target| / target, 1)``, 1 for a robot that senses
    nobody (``nearest`` inf)."""
    return min(abs(nearest - target) / target, 1.0) if nearest < math.inf else 1.0


class Near(NamedTuple):
    """A lane pass's work space (:func:`_nearest_lanes`, built by the task: views taken in the
    function that loops over them cost a reference count each, and made the loops ten times
    slower): the K nearest ``kd`` ``[K, mm]`` and the carried candidate ``cd`` ``[mm]`` as
    sort keys (:func:`_key`), and ``[mm]`` each the nearest squared distance, contact and
    whether ``hypot`` must decide (1 or 0)."""

    kd: Arr
    cd: Arr
    near: Arr
    contact: Arr
    unsure: Arr


@inline
def _id_bits(n: int) -> int:
    """The mask of the low bits that hold a robot's id in :func:`_key` (n robots)."""
    low = 1
    while low < n:
        low = 2 * low
    return low - 1


@inline
def _key(d2: float, j: int, low: int) -> float:
    """A squared distance with robot j's id in its last bits (``low`` their mask): keys
    order as the squared distances, and equal ones (to those bits: a relative 2^-52 times
    the mask) by id, as the reference's stable sort; one value to carry through the
    insertion instead of two."""
    return _AS_F64((_AS_I64(d2) & ~low) | j)  # type: ignore[no-any-return]


@block
def _nearest_lanes(i: int, ub0: Any, x: Arr, y: Arr, radius: float, touch: float,
                   w: Near) -> None:
    """Robot i of the swarms ``ub0 + q``, one SIMD lane each, into ``w``: its K nearest
    sensed neighbours' squared distances and offsets (ascending; ties in the order of their
    ids: a candidate passes only a strictly farther slot; ``inf``: none), its nearest squared
    distance, contact, and ``unsure`` where a distance is within a few ulp of the radius or
    of touching."""
    kd, cd = w.kd, w.cd
    n, mm, K = x.shape[0], cd.shape[0], kd.shape[0]
    low = _id_bits(n)
    sense_lo, sense_hi = radius_band(radius)
    touch_lo, touch_hi = radius_band(touch)
    kd[:] = np.inf
    w.near[:] = np.inf
    w.contact[:] = 0.0
    w.unsure[:] = 0.0
    for j in range(n):
        if j == i:
            continue
        for q in range(mm):
            b = ub0 + np.uint64(q)
            ox, oy = x[j, b] - x[i, b], y[j, b] - y[i, b]
            d2 = ox * ox + oy * oy
            on = d2 <= sense_lo
            band = ((d2 >= touch_lo) & (d2 < touch_hi)) | ((d2 > sense_lo) & (d2 <= sense_hi))
            w.unsure[q] = max(w.unsure[q], 1.0 if band else 0.0)
            w.contact[q] = max(w.contact[q], 1.0 if d2 < touch_lo else 0.0)
            w.near[q] = min(w.near[q], d2 if on else np.inf)
            cd[q] = _key(d2, j, low) if on else np.inf
        for k in range(K):  # the candidate bubbles up the slots (a min/max: branch-free)
            for q in range(mm):
                lo = min(cd[q], kd[k, q])
                cd[q] = max(cd[q], kd[k, q])
                kd[k, q] = lo


@block
def observe_swarms(ub0: Any, mm: int, s: State, pk: Arr, shape: Arr, K: int, radius: float,
                   touch: float, obs: Arr, terms: Arr) -> None:
    """Swarms ``ub0`` to ``ub0 + mm - 1``: ``obs`` ``[B, n, 10 + 3 K]`` (float32) and the
    reward terms ``terms`` ``[3, B, n]`` (band, gap, contact) of the state ``s`` (``[n, B]``
    columns), ``pk`` ``[N_PARAMS, B]`` each swarm's formation pose, ``shape`` ``[5, B]``
    (R*, gamma, dR_in, dR_out, dR_avoid), the sensing radius and ``touch`` (two robots'
    radii: closer is a contact). Robot by robot, the swarms are SIMD lanes
    (:func:`_nearest_lanes`); a lane with a distance within a few ulp of the radius or of
    touching is done again exactly (:func:`_one_robot`)."""
    x, y, th, v = s
    n = x.shape[0]
    rows = np.zeros((4, mm))
    w = Near(np.empty((K, mm)), rows[0], rows[1], rows[2], rows[3])
    kd, near, contact, unsure = w.kd, w.near, w.contact, w.unsure
    low = _id_bits(n)
    D = 10 + 3 * K
    out = np.empty((D + 3, mm))  # robot i of every swarm: its observation, its reward terms
    for i in range(n):
        _nearest_lanes(i, ub0, x, y, radius, touch, w)
        for q in range(mm):
            b = ub0 + np.uint64(q)
            cs, sn = pk[COS, b], pk[SIN, b]
            dx, dy = x[i, b] - pk[CX, b], y[i, b] - pk[CY, b]
            fx, fy = cs * dx + sn * dy, -sn * dx + cs * dy
            si, co = fsincos(th[i, b] - pk[HEADING, b])
            out[0, q], out[1, q], out[2, q], out[3, q], out[4, q] = fx, fy, co, si, v[i, b]
            R, g = shape[0, b], shape[1, b]
            r = math.sqrt(fx * fx + (fy / g) * (fy / g))
            inside = (r >= R - shape[2, b]) & (r <= R + shape[3, b])
            out[D, q] = 1.0 if inside else 0.0
            out[D + 1, q] = _gap(math.sqrt(near[q]), _target(R, g, n))
            out[D + 2, q] = contact[q]
        for k in range(K):
            for q in range(mm):
                b = ub0 + np.uint64(q)
                cs, sn = pk[COS, b], pk[SIN, b]
                seen = kd[k, q] < np.inf
                j = _AS_I64(kd[k, q]) & low if seen else i
                ox, oy = x[j, b] - x[i, b], y[j, b] - y[i, b]
                out[10 + 3 * k, q] = cs * ox + sn * oy
                out[11 + 3 * k, q] = -sn * ox + cs * oy
                out[12 + 3 * k, q] = 1.0 if seen else 0.0
        # written out swarm by swarm (a lane loop's stores into obs would be n robots apart:
        # it was not vectorised)
        for q in range(mm):
            b = ub0 + np.uint64(q)
            for k in range(5):
                obs[b, i, k] = out[k, q]
                obs[b, i, 5 + k] = shape[k, b]
            for k in range(10, D):
                obs[b, i, k] = out[k, q]
            for k in range(3):
                terms[k, b, i] = out[D + k, q]
            if unsure[q] > 0.0:
                _one_robot(b, i, s, pk, shape, K, radius, touch, obs, terms)


@block
def _observe_task(task: Any, s: State, pk: Arr, shape: Arr, K: int, radius: float,
                  touch: float, obs: Arr, terms: Arr) -> None:
    """Swarms ``task * SWARMS_PER_TASK`` on (:func:`observe_swarms`)."""
    b0 = task * SWARMS_PER_TASK
    mm = min(s.x.shape[1], b0 + SWARMS_PER_TASK) - b0
    observe_swarms(np.uint64(b0), mm, s, pk, shape, K, radius, touch, obs, terms)


def env_observe(s: State, pk: Arr, shape: Arr, K: int, radius: float, touch: float, obs: Arr,
                terms: Arr) -> None:
    """:func:`_observe_task` for every swarm, a task each."""
    for task in prange((s.x.shape[1] + SWARMS_PER_TASK - 1) // SWARMS_PER_TASK):
        _observe_task(np.int64(task), s, pk, shape, K, radius, touch, obs, terms)


env_observe, env_observe_serial = twins(env_observe)
