"""Distances between robots: separation, collisions, member distances.

Pairwise quantities are computed one recorded step at a time with a k-d tree of that step's
active robots (:class:`scipy.spatial.cKDTree`): the nearest-neighbour distances give the
separation, and only the pairs within contact reach are listed, so time is O(n log n) and
memory O(n) per step whatever T is (a million robots included).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from swarmband.metrics._common import NAN, FloatArray, IntArray
from swarmband.metrics.band import DEFAULT_THRESHOLD, settle_index
from swarmband.sim.trajectory import Trajectory


class _Step(NamedTuple):
    k: int  # step index
    idx: IntArray  # [m] robots taking part (active, finite position), ascending
    a: IntArray  # [P] first robot of each close pair, index into idx (a < b)
    b: IntArray  # [P] second robot of each close pair
    d2: FloatArray  # [P] squared distances of the close pairs
    sep: float  # the smallest distance between two of the robots (NaN for fewer than two)


def _steps(traj: Trajectory, start: int = 0, reach: float = 0.0) -> Iterator[_Step]:
    """Yield every recorded step from ``start`` on: its separation and the pairs of active
    robots within ``reach`` metres of each other (none for ``reach = 0``)."""
    pos = np.asarray(traj.pos, dtype=np.float64)
    usable = np.asarray(traj.active, dtype=np.bool_) & np.isfinite(pos).all(axis=-1)
    none = np.zeros(0, dtype=np.intp)
    for k in range(start, traj.n_steps):
        idx = np.flatnonzero(usable[k])
        if idx.size < 2:
            yield _Step(k, idx, none, none, np.zeros(0), NAN)
            continue
        pts = pos[k, idx]
        tree = cKDTree(pts)
        nearest, _ = tree.query(pts, k=2)
        a, b = none, none
        if reach > 0.0:
            pairs = tree.query_pairs(reach, output_type="ndarray")
            a = np.asarray(pairs[:, 0], dtype=np.intp)
            b = np.asarray(pairs[:, 1], dtype=np.intp)
        d = pts[a] - pts[b]
        d2 = np.asarray(d[:, 0] ** 2 + d[:, 1] ** 2, dtype=np.float64)
        yield _Step(k, idx, a, b, d2, float(np.min(nearest[:, 1])))


def _radii(traj: Trajectory) -> FloatArray:
    """``[n]`` vehicle radii (a scalar radius is broadcast)."""
    rho = np.asarray(traj.vehicle_radius, dtype=np.float64).reshape(-1)
    return np.asarray(np.broadcast_to(rho, (traj.n_robots,)), dtype=np.float64)


def _contacts(s: _Step, rho: FloatArray, uniform: bool) -> IntArray:
    """Pair positions (into ``s.a``/``s.b``) of the pairs in contact at step ``s``."""
    if uniform:
        reach2: FloatArray | float = float(2.0 * rho[0]) ** 2 if rho.size else 0.0
    else:
        r = rho[s.idx]
        reach2 = (r[s.a] + r[s.b]) ** 2
    return np.flatnonzero(s.d2 < reach2)


def _pair_ids(traj: Trajectory, s: _Step, hits: IntArray) -> IntArray:
    """Global ids ``i n + j`` (i < j robot indices) of the pairs ``hits`` of step ``s``."""
    return np.asarray(s.idx[s.a[hits]] * traj.n_robots + s.idx[s.b[hits]], dtype=np.intp)


def _scan(traj: Trajectory, start: int = 0, *, contacts: bool = True) -> tuple[FloatArray, int]:
    """One pass over the steps from ``start``: ``([T] separation per step, contact count)``.

    The separation is NaN before ``start`` and at steps with fewer than two active robots;
    the count is 0 when ``contacts`` is False.
    """
    sep = np.full(traj.n_steps, NAN)
    rho = _radii(traj)
    uniform = bool(rho.size == 0 or np.all(rho == rho[0]))
    prev = np.zeros(0, dtype=np.intp)
    count = 0
    reach = 2.0 * float(rho.max()) if (contacts and rho.size) else 0.0
    for s in _steps(traj, start, reach):
        sep[s.k] = s.sep
        if contacts:
            ids = _pair_ids(traj, s, _contacts(s, rho, uniform))
            if ids.size:
                count += int(np.count_nonzero(~np.isin(ids, prev, assume_unique=True)))
            prev = ids
    return sep, count


def separation_per_step(traj: Trajectory) -> FloatArray:
    """``[T]`` the smallest distance (metres) between two robots active at each recorded step;
    NaN at a step with fewer than two active robots. Robots with a non-finite position are
    left out."""
    return _scan(traj, contacts=False)[0]


def _nanmin(x: FloatArray) -> float:
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else NAN


def min_separation_all(traj: Trajectory) -> float:
    """``min_separation_all``: the smallest distance (metres) between two robots that are both
    active at the same recorded step, over the whole run: ``min_k separation_per_step[k]``.
    NaN if no step has two active robots."""
    return _nanmin(separation_per_step(traj))


def min_separation(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> float:
    """``min_separation``: as :func:`min_separation_all`, over the recorded steps with
    ``t >= time_to_band`` only (the step at ``time_to_band`` included).

    NaN when ``time_to_band`` is NaN (the swarm never settles in the band) or when no such
    step has two active robots.
    """
    k = settle_index(traj, threshold)
    if k is None:
        return NAN
    return _nanmin(_scan(traj, k, contacts=False)[0])


def collisions(traj: Trajectory) -> int:
    """``collisions``: the number of contacts between pairs of active robots.

    Robots i and j are in contact at a recorded step when both are active there and
    ``|p_i - p_j| < vehicle_radius_i + vehicle_radius_j`` (strictly). A contact is a maximal
    run of consecutive recorded steps with the pair in contact; the result counts the runs'
    starts, so one long contact counts once, and a pair that touches, separates (or one of
    them is inactive at a step between) and touches again counts twice. Contacts with
    obstacles are not counted.
    """
    return _scan(traj)[1]


class Contact(NamedTuple):
    """One contact of :func:`contact_events`: robots ``i < j``, in contact at every recorded
    step from index ``start`` to ``stop`` (inclusive), the closest distance ``min_distance``
    reached during it (metres)."""

    i: int
    j: int
    start: int
    stop: int
    min_distance: float


def contact_events(traj: Trajectory) -> list[Contact]:
    """Every contact counted by :func:`collisions`, ordered by start step then pair:
    ``len(contact_events(traj)) == collisions(traj)``."""
    n = traj.n_robots
    rho = _radii(traj)
    uniform = bool(rho.size == 0 or np.all(rho == rho[0]))
    open_: dict[int, tuple[int, float]] = {}
    done: list[Contact] = []
    for s in _steps(traj, reach=2.0 * float(rho.max()) if rho.size else 0.0):
        hits = _contacts(s, rho, uniform)
        ids = _pair_ids(traj, s, hits)
        dist = np.sqrt(s.d2[hits])
        now = set(ids.tolist())
        for pid in [p for p in open_ if p not in now]:
            start, dmin = open_.pop(pid)
            done.append(Contact(pid // n, pid % n, start, s.k - 1, dmin))
        for pid, d in zip(ids.tolist(), dist.tolist(), strict=True):
            start, dmin = open_.get(pid, (s.k, d))
            open_[pid] = (start, min(dmin, d))
    last = traj.n_steps - 1
    done.extend(Contact(p // n, p % n, st, last, dm) for p, (st, dm) in open_.items())
    done.sort(key=lambda e: (e.start, e.i, e.j))
    return done


def member_distances(traj: Trajectory, members: Sequence[int] | None = None) -> FloatArray:
    """``[T, m, m]`` distances (metres) between the chosen robots at every recorded step,
    the quantity of the paper's Fig. 18.

    ``D[k, a, b] = |p_{members[a]}(k) - p_{members[b]}(k)|``, NaN where either robot is
    inactive at step k (the diagonal is 0 where the robot is active). ``members`` defaults
    to all n robots; this array is ``T m^2`` floats, so pick a few robots for long runs of
    large swarms (the other functions of this module work in bounded memory).
    """
    idx = np.arange(traj.n_robots) if members is None else np.asarray(members, dtype=np.intp)
    p = np.asarray(traj.pos, dtype=np.float64)[:, idx]
    a = np.asarray(traj.active, dtype=np.bool_)[:, idx]
    d = np.hypot(p[:, :, None, 0] - p[:, None, :, 0], p[:, :, None, 1] - p[:, None, :, 1])
    return np.where(a[:, :, None] & a[:, None, :], d, NAN)
