"""One picture of an environment's swarm, for ``render_mode = "rgb_array"``."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from swarmband.envs.layout import Frames
from swarmband.plot._common import ellipse_xy
from swarmband.sim.backends import Snapshot


def frame(
    state: npt.NDArray[np.float64], snap: Snapshot, vehicle_radius: object, size: int = 400
) -> npt.NDArray[np.uint8]:
    """``[size, size, 3]`` uint8: the robots (red, grey when inactive) and the R* ellipse
    and band edges of the formation most robots steer to, at time ``snap.t``."""
    fig = Figure(figsize=(size / 100, size / 100), dpi=100)
    canvas: Any = FigureCanvasAgg(fig)  # its drawing API is untyped
    ax = fig.add_axes((0.08, 0.08, 0.88, 0.86))
    fr = Frames.of(snap)
    f = snap.targets.record
    (xc, yc), h = snap.targets.record_center, float(snap.targets.record_heading)
    for R, style in ((f.R_star, "-"), (f.R_star - f.dR_in, "--"), (f.R_star + f.dR_out, "--")):
        w = ellipse_xy(xc, yc, h, R, f.gamma * R, n=181)
        ax.plot(w[:, 0], w[:, 1], style, color="tab:blue", lw=1.0)
    p, a = state[:, :2], snap.active
    ax.scatter(p[a, 0], p[a, 1], s=18, c="tab:red", edgecolors="k", linewidths=0.4)
    ax.scatter(p[~a, 0], p[~a, 1], s=12, c="0.6")
    ax.plot(*fr.center.mean(axis=0), "k+", ms=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"t = {snap.t:.1f} s", fontsize=9)
    ax.tick_params(labelsize=7)
    canvas.draw()
    rgb: npt.NDArray[np.uint8] = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    return rgb
