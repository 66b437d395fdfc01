"""Snapshots of the swarm at four times, the style of the paper's Figs. 10-14."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from swarmband.errors import InvalidInput
from swarmband.plot._common import apply_view as _apply_view
from swarmband.plot._common import (
    center_path,
    has_obstacles,
    new_figure,
    shared_view,
    step_box,
    title,
    view_aspect,
)
from swarmband.plot._scene import Scene
from swarmband.sim.trajectory import Trajectory

#: Where the panels fall, as fractions of the run: start, a third, two thirds, end.
FRACTIONS: tuple[float, ...] = (0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0)


def snapshot_steps(traj: Trajectory, fractions: tuple[float, ...] = FRACTIONS) -> list[int]:
    """The recorded steps nearest to ``t0 + f (t_end - t0)`` for each fraction, without repeats."""
    if traj.n_steps == 0:
        return []
    t = np.asarray(traj.t, dtype=np.float64)
    t0, t1 = float(t[0]), float(t[-1])
    steps: list[int] = []
    for f in fractions:
        k = int(np.argmin(np.abs(t - (t0 + f * (t1 - t0)))))
        if k not in steps:
            steps.append(k)
    return steps


def snapshots_figure(traj: Trajectory, steps: list[int] | None = None) -> Figure:
    """Four panels of the swarm at four times (t = 0, 1/3, 2/3 and the end of the run).

    Each panel: active robots (red dots), inactive ones (hollow grey), the R* ellipse (solid),
    the band R_in..R_out (shaded, dashed edges), the centre (+) and its path so far, convoy
    vehicles (dark squares). One view for all panels when the swarm stays in about the same
    place, else each panel fitted to its own step.

    Args:
        traj: the run.
        steps: recorded step indices to show instead of :func:`snapshot_steps`.
    """
    ks = snapshot_steps(traj) if steps is None else list(steps)
    if not ks:
        raise InvalidInput("the trajectory has no recorded steps to draw")
    ncols = 1 if len(ks) == 1 else 2
    nrows = math.ceil(len(ks) / ncols)
    boxes = [step_box(traj, k).padded() for k in ks]
    common = shared_view(boxes)
    aspect = view_aspect(boxes if common is None else [common])
    # (one panel: wider, so that the legend's two columns and the title fit)
    fig = new_figure((5.2 * ncols if ncols > 1 else 6.4, (4.6 * aspect + 0.7) * nrows + 1.0))
    scenes: list[Scene] = []
    for i, k in enumerate(ks):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        scene = Scene(ax, traj)
        scene.update(k)
        scenes.append(scene)
        _apply_view(ax, common if common is not None else boxes[i], aspect)
        ax.set_title(f"({chr(ord('a') + i)}) t = {float(traj.t[k]):.1f} s")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(True, lw=0.4, alpha=0.4)
    inactive = bool(any((~np.asarray(traj.active[k], dtype=bool)).any() for k in ks))
    c = center_path(traj)
    moved = bool(np.nanmax(np.ptp(c, axis=0)) > 1e-6) if c.size else False
    handles = scenes[0].legend_handles(inactive=inactive, obstacles=has_obstacles(traj), path=moved)
    fig.legend(handles=handles, loc="outside lower center", ncols=4 if ncols > 1 else 2,
               fontsize="small", frameon=False)
    fig.suptitle(title(traj, f"swarm snapshots ({traj.n_robots} robots)"))
    return fig
