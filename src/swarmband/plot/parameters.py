"""The formation's parameters over time, the paper's Fig. 15."""

from __future__ import annotations

import math
import textwrap
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from swarmband.errors import InvalidInput
from swarmband.formations import Surfaces
from swarmband.plot._common import AVOID, BAND, CENTER, FloatArray, log_events, new_figure, title
from swarmband.sim.trajectory import Trajectory, surface_avoid_column

#: At most this many log events are listed under the panels (all are marked).
MAX_EVENTS_LISTED = 8


def _limits(
    ax: Any, values: list[FloatArray], *, zero: bool = False, top: float | None = None
) -> None:
    """y-limits around the finite values, with room for a constant; from 0 if ``zero``."""
    v = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in values])
    v = v[np.isfinite(v)]
    if not v.size:
        return
    lo, hi = float(v.min()), float(v.max())
    if top is not None:
        hi = max(hi, top)
    span = hi - lo
    pad = 0.12 * span if span > 1e-9 * max(1.0, abs(hi)) else max(0.1 * abs(hi), 0.5)
    lo_lim = 0.0 if zero and lo >= 0.0 else lo - pad
    ax.set_ylim(lo_lim, hi + pad)


def _formation_panels(axes: Any, t: FloatArray, f: dict[str, FloatArray], kw: Any) -> None:
    """Panels 0-2 for one formation: semi-axes, gamma, dR_avoid with the band widths."""
    A, B = f["R_star"], f["gamma"] * f["R_star"]
    ax = axes[0]
    ax.plot(t, A, color=BAND, lw=1.8, label="A = R* (along the heading)", **kw)
    ax.plot(t, B, color="tab:orange", lw=1.8, ls="--", label="B = γ R* (across)", **kw)
    ax.set_ylabel("semi-axes (m)")
    _limits(ax, [A, B], zero=True)
    ax.legend(loc="best", fontsize="small")

    ax = axes[1]
    ax.plot(t, f["gamma"], color="tab:purple", lw=1.8, **kw)
    ax.set_ylabel("γ = B / A")
    _limits(ax, [f["gamma"]], zero=True, top=1.0)

    ax = axes[2]
    ax.plot(t, f["dR_avoid"], color=AVOID, lw=1.8, label="ΔR_avoid (spacing)", **kw)
    if np.allclose(f["dR_in"], f["dR_out"], equal_nan=True):
        ax.plot(t, f["dR_in"], color=BAND, lw=1.2, ls="--", label="ΔR_in = ΔR_out (band)", **kw)
    else:
        ax.plot(t, f["dR_in"], color=BAND, lw=1.2, ls="--", label="ΔR_in (band, inside)", **kw)
        ax.plot(t, f["dR_out"], color="tab:cyan", lw=1.2, ls=":", label="ΔR_out (band, outside)",
                **kw)
    ax.set_ylabel("distances (m)")
    _limits(ax, [f["dR_avoid"], f["dR_in"], f["dR_out"]], zero=True)
    ax.legend(loc="best", fontsize="small", ncols=3)


def _surface_panels(
    axes: Any, t: FloatArray, f: dict[str, FloatArray], surfaces: Surfaces, kw: Any
) -> None:
    """Panels 0-2 for several surfaces, (5), one colour each: their semi-axes and gamma
    (fixed), each one's dR_avoid as recorded (the even mode re-chooses it; a run folder
    without it: the surface's own) and band widths."""
    ones = np.ones_like(t)
    ab, gam, dist = [], [], []
    for k, s in enumerate(surfaces.formations):
        col = f"C{k % 10}"
        A, B = s.R_star * ones, s.gamma * s.R_star * ones
        axes[0].plot(t, A, color=col, lw=1.8, label=f"surface {k}: A = R*", **kw)
        axes[0].plot(t, B, color=col, lw=1.2, ls="--", label=f"surface {k}: B = γ R*", **kw)
        axes[1].plot(t, s.gamma * ones, color=col, lw=1.8, label=f"surface {k}", **kw)
        avoid = f.get(surface_avoid_column(k), s.dR_avoid * ones)
        axes[2].plot(t, avoid, color=col, lw=1.8, label=f"surface {k}: ΔR_avoid", **kw)
        axes[2].plot(t, s.dR_in * ones, color=col, lw=1.0, ls="--", **kw)
        axes[2].plot(t, s.dR_out * ones, color=col, lw=1.0, ls=":", **kw)
        ab += [A, B]
        gam.append(s.gamma * ones)
        dist += [avoid, s.dR_in * ones, s.dR_out * ones]
    axes[0].set_ylabel("semi-axes (m)")
    _limits(axes[0], ab, zero=True)
    axes[0].legend(loc="best", fontsize="small", ncols=2)
    axes[1].set_ylabel("γ = B / A")
    _limits(axes[1], gam, zero=True, top=1.0)
    axes[1].legend(loc="best", fontsize="small")
    axes[2].set_ylabel("distances (m)")
    _limits(axes[2], dist, zero=True)
    axes[2].plot([], [], color="0.3", lw=1.0, ls="--", label="ΔR_in (band, inside)")
    axes[2].plot([], [], color="0.3", lw=1.0, ls=":", label="ΔR_out (band, outside)")
    axes[2].legend(loc="best", fontsize="small", ncols=2)


def parameters_figure(traj: Trajectory) -> Figure:
    """The formation each robot steered to, against time (stacked panels sharing t).

    Panels: the semi-axes A = R* and B = gamma R*; gamma = B / A; the spacing dR_avoid with
    the band widths dR_in, dR_out (several surfaces: each one's, in a colour of its own); the
    heading phi; the number of active members. Events of
    the run's log (joins, failures, parameter changes) are marked by faint vertical lines.
    """
    if traj.n_steps == 0:
        raise InvalidInput("the trajectory has no recorded steps to draw")
    f = {k: np.asarray(v, dtype=np.float64) for k, v in traj.formation.items()}
    t = np.asarray(traj.t, dtype=np.float64)
    fig = new_figure((8.0, 9.5))
    axes = fig.subplots(5, 1, sharex=True)
    kw: dict[str, Any] = {"drawstyle": "steps-post"}

    surfaces = traj.surfaces()
    if surfaces is not None:
        _surface_panels(axes, t, f, surfaces, kw)
    else:
        _formation_panels(axes, t, f, kw)

    ax = axes[3]
    phi = np.degrees(np.unwrap(np.nan_to_num(f["phi"])))
    phi[~np.isfinite(f["phi"])] = np.nan
    ax.plot(t, phi, color=CENTER, lw=1.5)
    ax.set_ylabel("heading φ (deg)")
    _limits(ax, [phi])

    ax = axes[4]
    ax.plot(t, f["n_active"], color="tab:red", lw=1.8, **kw)
    ax.set_ylabel("active members")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    _limits(ax, [f["n_active"]], zero=True)
    ax.set_xlabel("t (s)")

    events = log_events(traj)
    t0, t1 = (float(t[0]), float(t[-1])) if t.size else (0.0, 1.0)
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.4)
        for te, _ in events:
            if math.isfinite(te) and t0 <= te <= t1:
                ax.axvline(te, color="0.4", lw=0.8, ls=(0, (1, 2)), zorder=0)
    if events:
        # The log's lines as a list under the panels: the dotted lines mark their times.
        handles: list[Any] = [Line2D([], [], color="0.4", lw=0.8, ls=(0, (1, 2)))]
        labels = ["events in the run's log:"]
        for te, msg in events[:MAX_EVENTS_LISTED]:
            handles.append(Line2D([], [], ls="none"))
            labels.append(f"t = {te:.1f} s: {textwrap.shorten(msg, 90, placeholder='…')}")
        if len(events) > MAX_EVENTS_LISTED:
            handles.append(Line2D([], [], ls="none"))
            labels.append(f"… and {len(events) - MAX_EVENTS_LISTED} more")
        fig.legend(handles, labels, loc="outside lower left", ncols=1, fontsize="small",
                   frameon=False, handlelength=1.5, borderaxespad=0.2)
        fig.set_size_inches(8.0, 9.5 + 0.2 * len(labels))
    if t1 > t0:
        axes[4].set_xlim(t0, t1)
    fig.suptitle(title(traj, "formation parameters over time"))
    return fig
