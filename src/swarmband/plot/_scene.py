"""One step of a run drawn on an axes: band, R* ellipse, centre and its path, robots, convoy.

The artists are made once and updated per step, so the animation redraws quickly and the
snapshot panels look exactly like its frames.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.patches import Circle, PathPatch
from matplotlib.path import Path as MplPath
from matplotlib.patheffects import withStroke

from swarmband.plot._common import (
    BAND,
    BAND_FILL,
    CENTER,
    INACTIVE,
    OBSTACLE,
    ROBOT,
    FloatArray,
    center_path,
    obstacles_at,
    robots_at,
    step_formation,
    step_formations,
)
from swarmband.sim.trajectory import Trajectory

_EMPTY = np.zeros((0, 2))


def _band_path(outer: FloatArray, inner: FloatArray) -> MplPath:
    """The ring between two closed outlines (the inner one reversed, so it is a hole)."""
    if not len(outer):
        return MplPath(np.zeros((1, 2)), [MplPath.MOVETO])
    verts = np.concatenate([outer, inner[::-1]])
    codes = np.full(len(verts), MplPath.LINETO, dtype=np.uint8)
    codes[0] = MplPath.MOVETO
    if len(inner):
        codes[len(outer)] = MplPath.MOVETO
    return MplPath(verts, codes)


class Scene:
    """The artists of one step on ``ax``; :meth:`update` moves them to another step.

    Args:
        ax: the axes to draw on.
        traj: the run.
        markersize: robot marker size in points.
    """

    def __init__(self, ax: Any, traj: Trajectory, markersize: float = 6.0) -> None:
        self.ax = ax
        self.traj = traj
        self._center = center_path(traj)
        self.band = PathPatch(_band_path(_EMPTY, _EMPTY), facecolor=BAND_FILL, edgecolor="none",
                              alpha=0.45, zorder=1, label=r"band $R_{in} \leq r \leq R_{out}$")
        ax.add_patch(self.band)
        (self.edges,) = ax.plot([], [], ls="--", lw=0.9, color=BAND, zorder=2,
                                label=r"band edges $R_{in}$, $R_{out}$")
        (self.rstar,) = ax.plot([], [], ls="-", lw=1.6, color=BAND, zorder=3,
                                label=r"$R^*$ ellipse (target)")
        (self.path,) = ax.plot([], [], ls="-", lw=0.9, color=CENTER, alpha=0.55, zorder=2,
                               label="centre path so far")
        (self.center,) = ax.plot([], [], ls="none", marker="+", ms=11, mew=2.0, color=CENTER,
                                 zorder=6, label="formation centre",
                                 path_effects=[withStroke(linewidth=4.0, foreground="white")])
        (self.obstacles,) = ax.plot([], [], ls="none", marker="s", ms=markersize * 1.5,
                                    color=OBSTACLE, mec="black", zorder=4,
                                    label="convoy vehicle")
        # Discs (``[[obstacles]]`` with a radius) drawn to scale.
        radii = [float(r) for r in traj.meta.get("obstacle_radii", [])]
        self.discs = {j: Circle((np.nan, np.nan), r, facecolor=OBSTACLE, edgecolor="black",
                                alpha=0.4, zorder=4, label="obstacle")
                      for j, r in enumerate(radii) if r > 0}  # fmt: skip
        for disc in self.discs.values():
            ax.add_patch(disc)
        (self.inactive,) = ax.plot([], [], ls="none", marker="o", ms=markersize, mfc="none",
                                   mec=INACTIVE, mew=1.3, zorder=4,
                                   label="robot, inactive (not joined / failed)")
        (self.robots,) = ax.plot([], [], ls="none", marker="o", ms=markersize, color=ROBOT,
                                 mec="black", mew=0.5, zorder=5, label="robot")

    def update(self, k: int) -> list[Any]:
        """Show step ``k``; returns the changed artists."""
        here = step_formation(self.traj, k)
        shown = [sf for sf in step_formations(self.traj, k) if sf.ok]
        if here.ok and shown:
            # Several surfaces (5): every band, one path of rings; the centre is the swarm's.
            gap = np.array([[np.nan, np.nan]])
            bands, edges, rstar = [], [], []
            for sf in shown:
                r_in, r_out = sf.band
                outer, inner = sf.ellipse(r_out), sf.ellipse(max(r_in, 0.0))
                bands.append(_band_path(outer, inner))
                edges += [outer, gap, inner, gap]
                rstar += [sf.ellipse(sf.R_star), gap]
            self.band.set_path(MplPath.make_compound_path(*bands))
            e, rs = np.concatenate(edges), np.concatenate(rstar)
            self.edges.set_data(e[:, 0], e[:, 1])
            self.rstar.set_data(rs[:, 0], rs[:, 1])
            self.center.set_data([here.xc], [here.yc])
        else:
            self.band.set_path(_band_path(_EMPTY, _EMPTY))
            for line in (self.edges, self.rstar, self.center):
                line.set_data([], [])
        c = self._center[: k + 1]
        self.path.set_data(c[:, 0], c[:, 1])
        act, ina = robots_at(self.traj, k)
        self.robots.set_data(act[:, 0], act[:, 1])
        self.inactive.set_data(ina[:, 0], ina[:, 1])
        obs = obstacles_at(self.traj, k)
        points = np.array([j not in self.discs for j in range(obs.shape[0])], dtype=bool)
        self.obstacles.set_data(obs[points, 0], obs[points, 1])
        for j, disc in self.discs.items():
            if j < obs.shape[0]:
                disc.center = (float(obs[j, 0]), float(obs[j, 1]))
        return [self.band, self.edges, self.rstar, self.path, self.center, self.obstacles,
                *self.discs.values(), self.inactive, self.robots]

    def legend_handles(self, *, inactive: bool, obstacles: bool, path: bool) -> list[Any]:
        """The handles worth a legend entry (marks that appear somewhere in the figure)."""
        handles: list[Any] = [self.robots]
        if inactive:
            handles.append(self.inactive)
        if obstacles and len(self.discs) < np.asarray(self.traj.obstacles).shape[1]:
            handles.append(self.obstacles)
        if obstacles and self.discs:
            handles.append(next(iter(self.discs.values())))
        handles += [self.rstar, self.band, self.edges, self.center]
        if path:
            handles.append(self.path)
        return handles

