"""Distances between members over time, the paper's Fig. 18."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from scipy.spatial import cKDTree

from swarmband.errors import InvalidInput
from swarmband.metrics import member_distances
from swarmband.plot._common import (
    ROBOT,
    FloatArray,
    decimate,
    new_figure,
    title,
)
from swarmband.sim.trajectory import Trajectory

#: Up to this many robots every pair is drawn; above it, nearest-neighbour statistics.
PAIRS_LIMIT = 6
#: At most this many time samples are drawn.
MAX_SAMPLES = 3000


def nearest_neighbour_distances(traj: Trajectory, steps: np.ndarray | None = None) -> FloatArray:
    """``[S, n]`` each active robot's distance (m) to its nearest active neighbour, per step.

    NaN for inactive robots and at steps with fewer than two active robots.

    Args:
        traj: the run.
        steps: the recorded steps to evaluate (default: all).
    """
    ks = np.arange(traj.n_steps) if steps is None else np.asarray(steps, dtype=np.intp)
    out = np.full((ks.size, traj.n_robots), np.nan)
    pos = np.asarray(traj.pos, dtype=np.float64)
    for row, k in enumerate(ks):
        p = pos[k]
        use = np.asarray(traj.active[k], dtype=bool) & np.isfinite(p).all(axis=-1)
        idx = np.flatnonzero(use)
        if idx.size < 2:
            continue
        d, _ = cKDTree(p[idx]).query(p[idx], k=2)
        out[row, idx] = d[:, 1]
    return out


def _collision_distance(traj: Trajectory) -> tuple[float, str]:
    rho = np.asarray(traj.vehicle_radius, dtype=np.float64).reshape(-1)
    rho = rho[np.isfinite(rho)]
    if not rho.size:
        return float("nan"), ""
    if np.allclose(rho, rho[0]):
        return float(2.0 * rho[0]), f"collision distance 2ρ = {2.0 * rho[0]:.2g} m"
    two = np.sort(rho)[:2]
    return float(two.sum()), f"collision distance (smallest ρ_i + ρ_j = {two.sum():.2g} m)"


def distances_figure(traj: Trajectory) -> Figure:
    """Distances between swarm members against time.

    Up to :data:`PAIRS_LIMIT` robots: the distance of every pair. More: the smallest and the
    median nearest-neighbour distance over the active robots, with the range shaded. Both
    with the formation's dR_avoid (the spacing the repulsion aims at) and the collision
    distance (the sum of two vehicle radii) as reference lines.
    """
    if traj.n_steps == 0:
        raise InvalidInput("the trajectory has no recorded steps to draw")
    ks = decimate(traj.n_steps, MAX_SAMPLES)
    t = np.asarray(traj.t, dtype=np.float64)[ks]
    fig = new_figure((9.0, 5.2))
    ax = fig.add_subplot(1, 1, 1)
    n = traj.n_robots
    if n <= PAIRS_LIMIT:
        d = member_distances(traj)[ks]
        colors = [f"C{i % 10}" for i in range(n * (n - 1) // 2)]
        c = 0
        for i in range(n):
            for j in range(i + 1, n):
                ax.plot(t, d[:, i, j], color=colors[c], lw=1.4, label=f"robots {i}–{j}")
                c += 1
        what = "distances between members (every pair)"
    else:
        nn = nearest_neighbour_distances(traj, ks)
        ok = np.isfinite(nn).any(axis=1)
        lo = np.full(t.shape, np.nan)
        med = np.full(t.shape, np.nan)
        hi = np.full(t.shape, np.nan)
        lo[ok] = np.nanmin(nn[ok], axis=1)
        med[ok] = np.nanmedian(nn[ok], axis=1)
        hi[ok] = np.nanmax(nn[ok], axis=1)
        ax.fill_between(t, lo, hi, color=ROBOT, alpha=0.15, lw=0,
                        label="nearest-neighbour distance: range over robots")
        ax.plot(t, med, color=ROBOT, lw=1.8, label="nearest-neighbour distance: median")
        ax.plot(t, lo, color="darkred", lw=1.0, label="nearest-neighbour distance: smallest")
        what = f"nearest-neighbour distances ({n} robots)"
    dra = np.asarray(traj.formation["dR_avoid"], dtype=np.float64)[ks]
    # Reference lines in black and grey: the pair colours use the whole colour cycle.
    ax.plot(t, dra, color="black", lw=1.4, ls="--", drawstyle="steps-post",
            label="ΔR_avoid (formation spacing)")
    coll, label = _collision_distance(traj)
    if np.isfinite(coll):
        ax.axhline(coll, color="0.35", lw=1.6, ls=":", label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance (m)")
    ax.set_ylim(bottom=0.0)
    if t.size > 1 and t[-1] > t[0]:
        ax.set_xlim(float(t[0]), float(t[-1]))
    ax.grid(True, lw=0.4, alpha=0.4)
    n_entries = len(ax.get_legend_handles_labels()[0])
    ax.legend(loc="upper right", fontsize="small", ncols=1 if n_entries <= 6 else 3)
    fig.suptitle(title(traj, what))
    return fig
