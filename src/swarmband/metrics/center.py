"""How far the swarm's centroid trails the formation centre."""

from __future__ import annotations

import numpy as np

from swarmband.metrics._common import NAN, FloatArray
from swarmband.metrics.band import DEFAULT_THRESHOLD, settle_index
from swarmband.sim.trajectory import Trajectory


def centroid(traj: Trajectory) -> FloatArray:
    """``[T, 2]`` centroid (mean world position) of the robots active at each recorded step;
    NaN rows at steps with no active robot. Non-finite positions are left out."""
    p = np.asarray(traj.pos, dtype=np.float64)
    w = np.asarray(traj.active, dtype=np.bool_) & np.isfinite(p).all(axis=-1)
    cnt = w.sum(axis=1)
    tot = np.where(w[..., None], p, 0.0).sum(axis=1)
    out = np.full((traj.n_steps, 2), NAN)
    has = cnt > 0
    out[has] = tot[has] / cnt[has, None]
    return out


def center_offset(traj: Trajectory) -> FloatArray:
    """``[T]`` distance (metres) between the active robots' centroid and the formation centre
    ``(xc, yc)`` at each recorded step; NaN at steps with no active robot."""
    c = centroid(traj)
    f = traj.formation
    return np.asarray(np.hypot(c[:, 0] - f["xc"], c[:, 1] - f["yc"]), dtype=np.float64)


def center_lag(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> float:
    """``center_lag``: the mean of :func:`center_offset` over the recorded steps with
    ``t >= time_to_band`` (the step at ``time_to_band`` included; steps without active
    robots skipped), in metres.

    An unweighted mean over recorded steps (equal to a time average for a fixed recording
    interval). NaN when ``time_to_band`` is NaN.
    """
    k = settle_index(traj, threshold)
    if k is None:
        return NAN
    d = center_offset(traj)[k:]
    d = d[np.isfinite(d)]
    return float(d.mean()) if d.size else NAN
