"""The learning environments' observations and reward terms compiled, for batched swarms:
:func:`swarmband.envs.layout.observe` and :func:`~swarmband.envs.layout.score` with every
robot active and heard at once, one formation per swarm (tests/test_envs_vector.py holds
them equal).

A robot's K nearest sensed neighbours are kept by insertion in ascending squared distance,
ties in the order of their ids (as the reference's stable sort of the distances).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels._dense import radius_band, within
from swarmband.kernels._jit import block, twins
from swarmband.kernels._pack import COS, CX, CY, HEADING, SIN
from swarmband.kernels._records import State

Arr = Any

#: Swarms per task of the thread pool.
SWARMS_PER_TASK = 64


@block
def _observe_task(task: Any, s: State, pk: Arr, shape: Arr, K: int, radius: float,
                  touch: float, obs: Arr, terms: Arr) -> None:
    """Swarms ``task * SWARMS_PER_TASK`` on: ``obs`` ``[B, n, 10 + 3 K]`` (float32) and the
    reward terms ``terms`` ``[3, B, n]`` (band, gap, contact) of the state ``s`` (``[n, B]``
    columns), ``pk`` ``[N_PARAMS, B]`` each swarm's formation pose, ``shape`` ``[5, B]``
    (R*, gamma, dR_in, dR_out, dR_avoid), the sensing radius and ``touch`` (two robots'
    radii: closer is a contact)."""
    x, y, th, v = s
    n = x.shape[0]
    B = x.shape[1]
    sense_lo, sense_hi = radius_band(radius)
    touch_lo, touch_hi = radius_band(touch)
    near_d = np.empty(max(K, 1))
    near_j = np.empty(max(K, 1), dtype=np.int64)
    for b in range(task * SWARMS_PER_TASK, min(B, (task + 1) * SWARMS_PER_TASK)):
        cx, cy, cs, sn, hd = pk[CX, b], pk[CY, b], pk[COS, b], pk[SIN, b], pk[HEADING, b]
        R, g, dR_in, dR_out = shape[0, b], shape[1, b], shape[2, b], shape[3, b]
        bb = g * R
        dd = R - bb
        target = math.pi * math.sqrt(2.0 * (R * R + bb * bb) - dd * dd / 2.0) / max(n, 1)
        for i in range(n):
            o = obs[b, i]
            dx, dy = x[i, b] - cx, y[i, b] - cy
            fx, fy = cs * dx + sn * dy, -sn * dx + cs * dy
            rel = th[i, b] - hd
            o[0], o[1], o[2], o[3], o[4] = fx, fy, math.cos(rel), math.sin(rel), v[i, b]
            for k in range(5):
                o[5 + k] = shape[k, b]
            # the K nearest sensed neighbours (insertion by squared distance, ties by id),
            # the nearest, and contacts; squared distances decide except within a few ulp of
            # the radius (or of touching), where hypot does, as the reference (_dense.within)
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
            nearest = math.sqrt(nearest2)
            for k in range(K):
                base = 10 + 3 * k
                if k < m:
                    j = near_j[k]
                    ox, oy = x[j, b] - x[i, b], y[j, b] - y[i, b]
                    o[base], o[base + 1], o[base + 2] = cs * ox + sn * oy, -sn * ox + cs * oy, 1.0
                else:
                    o[base], o[base + 1], o[base + 2] = 0.0, 0.0, 0.0
            r = math.hypot(fx, fy / g)
            terms[0, b, i] = 1.0 if (r >= R - dR_in and r <= R + dR_out) else 0.0
            terms[1, b, i] = min(abs(nearest - target) / target, 1.0) if nearest < math.inf else 1.0
            terms[2, b, i] = contact


def env_observe(s: State, pk: Arr, shape: Arr, K: int, radius: float, touch: float, obs: Arr,
                terms: Arr) -> None:
    """:func:`_observe_task` for every swarm, a task each."""
    for task in prange((s.x.shape[1] + SWARMS_PER_TASK - 1) // SWARMS_PER_TASK):
        _observe_task(np.int64(task), s, pk, shape, K, radius, touch, obs, terms)


env_observe, env_observe_serial = twins(env_observe)
