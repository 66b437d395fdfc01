"""Band membership over time: band fraction and time to band.

The band of step k is ``R_in(k) <= r <= R_out(k)`` with ``R_in = R* - dR_in``,
``R_out = R* + dR_out`` (erratum E10) and r the elliptic distance of (16) to that step's
recorded formation (``Trajectory.elliptic_distance``). Only active robots count; the robot
count of a step is the number of ``True`` entries of ``traj.active`` at that step, not the
formation's ``n_active`` (which is what the controllers believed).
"""

from __future__ import annotations

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.fields import elliptic_distance
from swarmband.metrics._common import NAN, BoolArray, FloatArray, active_counts, frame_at
from swarmband.sim.trajectory import Trajectory

#: Default fraction of active robots that must stay in the band for :func:`time_to_band`.
DEFAULT_THRESHOLD = 0.95


def in_band(traj: Trajectory) -> BoolArray:
    """``[T, n]``: robot i is active at step k and ``R_in(k) <= r_ik <= R_out(k)``.

    A robot whose position is not finite (NaN) is never in the band. With several surfaces
    (5), each robot is measured against the band of its own surface.
    """
    sf = traj.surfaces()
    if sf is not None:
        out = np.zeros((traj.n_steps, traj.n_robots), dtype=np.bool_)
        for k in range(sf.k):
            out[:, sf.members(k)] = in_band(traj.on_surface(k))
        return out
    r = traj.elliptic_distance()
    r_in, r_out = traj.band()
    inside = (r >= r_in[:, None]) & (r <= r_out[:, None])
    return np.asarray(inside & np.asarray(traj.active, dtype=np.bool_), dtype=np.bool_)


def band_fraction(traj: Trajectory) -> FloatArray:
    """``[T]`` fraction of the active robots that are in the band at each recorded step.

    ``band_fraction[k] = #(active and R_in <= r <= R_out at k) / #(active at k)``; NaN at a
    step with no active robot.
    """
    n_act = active_counts(traj)
    n_in = in_band(traj).sum(axis=1)
    out = np.full(traj.n_steps, NAN)
    has = n_act > 0
    out[has] = n_in[has] / n_act[has]
    return out


def band_fraction_final(traj: Trajectory) -> float:
    """``band_fraction_final``: the band fraction at the last recorded step.

    The fraction of the robots active at the last recorded step with ``R_in <= r <= R_out``
    there. NaN for an empty trajectory or when no robot is active at the end.
    """
    if traj.n_steps == 0:
        return NAN
    k = traj.n_steps - 1
    act = np.asarray(traj.active[k], dtype=np.bool_)
    if not act.any():
        return NAN
    if traj.surfaces() is not None:
        return float(np.count_nonzero(in_band(traj)[k]) / np.count_nonzero(act))
    f = traj.formation
    r = elliptic_distance(frame_at(traj, k), float(f["gamma"][k]))
    r_in = float(f["R_star"][k] - f["dR_in"][k])
    r_out = float(f["R_star"][k] + f["dR_out"][k])
    return float(np.count_nonzero(act & (r >= r_in) & (r <= r_out)) / np.count_nonzero(act))


def settled_steps(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> BoolArray:
    """``[T]`` ``ok[k]``: at least ``threshold`` of the active robots are in the band at step k.

    ``ok[k] = (#active(k) >= 1) and #in_band(k) >= threshold * #active(k)`` (compared with a
    1e-9 tolerance on the count, so 19 of 20 robots meet 0.95). A step without active robots
    is not ok.
    """
    if not 0.0 <= threshold <= 1.0:
        raise InvalidInput(f"threshold must lie in [0, 1], got {threshold}")
    n_act = active_counts(traj)
    n_in = in_band(traj).sum(axis=1)
    return np.asarray((n_act > 0) & (n_in >= threshold * n_act - 1e-9), dtype=np.bool_)


def settle_index(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> int | None:
    """The smallest step index k such that every step ``j >= k`` is ok (see
    :func:`settled_steps`); ``None`` if the last recorded step is not ok (or T = 0)."""
    ok = settled_steps(traj, threshold)
    if ok.size == 0 or not ok[-1]:
        return None
    # suffix[k] = all(ok[k:])
    suffix = np.logical_and.accumulate(ok[::-1])[::-1]
    return int(np.argmax(suffix))


def time_to_band_all(traj: Trajectory) -> float:
    """``time_to_band_all``: the first time after which every active robot stays in the band
    until the end of the run (:func:`time_to_band` with a threshold of 100 %). NaN when one
    robot is out of the band at the last recorded step ("never")."""
    k = settle_index(traj, 1.0)
    return NAN if k is None else float(traj.t[k])


def time_to_band(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> float:
    """``time_to_band``: the first time after which at least ``threshold`` of the active robots
    stay in the band until the end of the run.

    ``t[k*]`` with k* the smallest recorded step index such that at every recorded step
    ``j >= k*`` at least ``threshold`` (default 95 %) of the robots active at j are in the
    band (:func:`settled_steps`). It is ``t[0]`` when the swarm starts settled, and NaN when
    the condition does not hold at the last recorded step ("never"), for an empty trajectory,
    or when no robot is active at the end. The resolution is that of the recorded steps.
    """
    k = settle_index(traj, threshold)
    return NAN if k is None else float(traj.t[k])
