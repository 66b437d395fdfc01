"""Robot paths against time in 3-D, the paper's Fig. 19."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from swarmband.errors import InvalidInput
from swarmband.plot._common import CENTER, center_path, decimate, new_figure, title
from swarmband.sim.trajectory import Trajectory

#: At most this many time samples per path.
MAX_SAMPLES = 1500
#: Up to this many robots each gets its own legend entry.
LEGEND_LIMIT = 10


def paths3d_figure(traj: Trajectory) -> Figure:
    """Every robot's path (x, y) with time t on the vertical axis, and the centre's path.

    Each robot is one coloured line, drawn only while it is active; the formation centre
    is the thick black line.
    """
    if traj.n_steps == 0:
        raise InvalidInput("the trajectory has no recorded steps to draw")
    ks = decimate(traj.n_steps, MAX_SAMPLES)
    t = np.asarray(traj.t, dtype=np.float64)[ks]
    pos = np.asarray(traj.pos, dtype=np.float64)[ks]
    act = np.asarray(traj.active, dtype=bool)[ks]
    fig = new_figure((9.5, 7.0))
    # mpl_toolkits carries no type information: the 3-D axes are used untyped.
    ax = cast(Any, fig.add_subplot(1, 1, 1, projection="3d"))
    n = traj.n_robots
    many = n > LEGEND_LIMIT
    for i in range(n):
        xy = np.where(act[:, i, None], pos[:, i], np.nan)
        label = f"robot {i}" if not many else (f"robots ({n})" if i == 0 else None)
        color = f"C{i % 10}"
        ax.plot(xy[:, 0], xy[:, 1], t, color=color, lw=1.0 if many else 1.3,
                alpha=0.7 if many else 0.95, label=label)
    c = center_path(traj)[ks]
    ax.plot(c[:, 0], c[:, 1], t, color=CENTER, lw=3.2, label="formation centre")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("t (s)")
    fin = pos[act]
    fin = np.concatenate([fin[np.isfinite(fin).all(axis=-1)], c[np.isfinite(c).all(axis=-1)]])
    if fin.size:
        dx, dy = (float(v) for v in np.ptp(fin, axis=0))
        big = max(dx, dy, 1e-9)
        # x and y nearly to scale; the shorter of the two drawn at least 0.55 of the longer
        ax.set_box_aspect((max(dx / big, 0.55), max(dy / big, 0.55), 0.85), zoom=0.92)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(6))
    ax.view_init(elev=22.0, azim=-58.0)
    fig.legend(loc="outside right upper", fontsize="small", frameon=False)
    fig.suptitle(title(traj, "robot paths against time"))
    fig.text(0.01, 0.01, "Each robot's line is drawn only while it is active; time runs upwards.",
             fontsize="small", color="0.3")
    return fig
