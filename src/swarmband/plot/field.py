"""A formation's vector field and its weighting functions, the paper's Figs. 4-8.

Left: the formation field (23) (the N_perp band flow on), or the line field (30) for a line,
as arrows on a grid covering the R_out ellipse, coloured by their outward component W(r).
Right: S_in, S_out and N_perp against the elliptic distance r (Fig. 6), and W = S_in - S_out
(Fig. 7).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, cast

import numpy as np
from matplotlib.colors import LinearSegmentedColormap, Normalize
from matplotlib.figure import Figure

from swarmband.errors import InvalidInput
from swarmband.fields import (
    elliptic_distance,
    formation_field,
    line_field,
    n_perp,
    outward_normal,
    s_in,
    s_out,
    tangent,
    to_formation_frame,
    to_world_frame,
    weight,
)
from swarmband.formations import Formation
from swarmband.plot._common import BAND, CENTER, FloatArray, ellipse_xy, new_figure

#: Blue (pulls in), grey (along the band), red (pushes out): every arrow stays visible.
RADIAL_CMAP = LinearSegmentedColormap.from_list(
    "swarmband_radial", ["#2166ac", "#8c8c8c", "#b2182b"]
)

#: Arrows along the longer side of the grid.
GRID_N = 29


class FieldGrid(NamedTuple):
    """The arrows of the field figure, each ``[ny, nx]``, world frame, metres.

    ``radial`` is the component of (u, v) along the outward normal of the ellipse through
    the point: W(r) for (23), -S_out(r) for the line field; positive means "pushes out".
    """

    x: FloatArray
    y: FloatArray
    u: FloatArray
    v: FloatArray
    r: FloatArray
    radial: FloatArray


def _half_extent(formation: Formation, radius: float) -> tuple[float, float]:
    """Half-width and half-height of the world box around the rotated ellipse of ``radius``."""
    a, b = radius, formation.gamma * radius
    c, s = math.cos(formation.heading), math.sin(formation.heading)
    return math.hypot(a * c, b * s), math.hypot(a * s, b * c)


def field_grid(formation: Formation, n: int = GRID_N, margin: float = 0.25) -> FieldGrid:
    """The field on a grid covering the R_out ellipse with ``margin`` (a fraction) around it.

    Args:
        formation: the formation (its centre and heading place the grid).
        n: arrows along the longer side (the other side in proportion, at least 9).
        margin: extra room on each side, as a fraction of the larger half-extent.
    """
    hx, hy = _half_extent(formation, formation.R_out)
    m = margin * max(hx, hy)
    hx, hy = hx + m, hy + m
    step = 2.0 * max(hx, hy) / (n - 1)
    nx = max(round(2.0 * hx / step) + 1, 9)
    ny = max(round(2.0 * hy / step) + 1, 9)
    cx, cy = formation.center
    xs = cx + np.linspace(-hx, hx, nx)
    ys = cy + np.linspace(-hy, hy, ny)
    X, Y = np.meshgrid(xs, ys)
    p = np.stack([X.ravel(), Y.ravel()], axis=-1)
    fp = formation.field_params()
    if formation.is_line:
        vec = line_field(p, formation.center, formation.heading, fp)
    else:
        vec = formation_field(p, formation.center, formation.heading, fp, perp=1.0)
    pf = to_formation_frame(p, formation.center, formation.heading)
    r = elliptic_distance(pf, formation.gamma)
    normal = to_world_frame(outward_normal(pf, formation.gamma), formation.heading)
    radial = np.sum(vec * normal, axis=-1)
    shape = X.shape
    return FieldGrid(X, Y, vec[:, 0].reshape(shape), vec[:, 1].reshape(shape), r.reshape(shape),
                     radial.reshape(shape))


def _params_line(f: Formation) -> str:
    return (f"{f.shape}: R* = {f.R_star:g} m, γ = {f.gamma:g}, ΔR_in = {f.dR_in:g} m, "
            f"ΔR_out = {f.dR_out:g} m, ε = {f.epsilon:g}")


def field_figure(formation: Formation, name: str | None = None) -> Figure:
    """The vector field of ``formation`` with its weighting functions (Figs. 4-8).

    Args:
        formation: the formation to draw.
        name: what to call it in the title (a scenario or preset name).
    """
    f = formation
    fig = new_figure((13.0, 6.6))
    fig.get_layout_engine().set(h_pad=0.12)  # type: ignore[union-attr, call-arg]
    sub = cast(Any, fig.subfigures(1, 2, width_ratios=[1.45, 1.0]))
    _draw_field(sub[0], f, field_grid(f))
    _draw_weights(sub[1], f)
    label = name if name else "formation"
    fig.suptitle(f"{label}: vector field and weighting functions\n{_params_line(f)}")
    return fig


def gradient_fields_figure(formation: Formation, name: str | None = None) -> Figure:
    """The fields (23) is built from, each on its own (Figs. 4(a)-(c) and 5): (a) G+ towards
    the centre, (b) G- away from it, unit vectors along the normal of (8) (E11, E12); (c) the
    field perpendicular to them, the tangent t (E4), which alone circles the band; and Fig. 5,
    the in and out fields limited and combined, ``W(r) n`` ((17), the N_perp term off).

    Args:
        formation: an ellipse or circle (a line's field (30) has no such parts).
        name: what to call it in the title.
    """
    f = formation
    if f.is_line:
        raise InvalidInput("gradient_fields_figure: a line formation has no band field (23)")
    grid = field_grid(f, n=21)
    p = np.stack([grid.x.ravel(), grid.y.ravel()], axis=-1)
    pf = to_formation_frame(p, f.center, f.heading)
    n_out = to_world_frame(outward_normal(pf, f.gamma), f.heading)
    t = to_world_frame(tangent(outward_normal(pf, f.gamma)), f.heading)
    combined = formation_field(p, f.center, f.heading, f.field_params(), perp=0.0)
    panels = (
        ("Fig. 4(a): G+, towards the centre", -n_out, "tab:blue"),
        ("Fig. 4(b): G−, away from the centre", n_out, "tab:red"),
        ("Fig. 4(c): perpendicular to them (t)", t, "tab:green"),
        ("Fig. 5: in and out fields combined, W(r) n", combined, "black"),
    )
    step = float(np.diff(grid.x[0, :2])[0])
    fig = new_figure((11.0, 8.4))
    for i, (title, vec, colour) in enumerate(panels):
        ax = fig.add_subplot(2, 2, i + 1)
        ax.quiver(p[:, 0], p[:, 1], vec[:, 0], vec[:, 1], color=colour, angles="xy",
                  scale_units="xy", scale=1.0 / (0.8 * step), width=0.003, headwidth=3.5,
                  headlength=4.0, zorder=3)
        for radius, style in ((f.R_star, "-"), (f.R_in, "--"), (f.R_out, ":")):
            e = ellipse_xy(f.center[0], f.center[1], f.heading, radius, f.gamma * radius)
            ax.plot(e[:, 0], e[:, 1], ls=style, lw=1.4 if style == "-" else 1.0,
                    color=BAND if style == "-" else "0.3", zorder=4)
        ax.plot([f.center[0]], [f.center[1]], "+", ms=10, mew=2, color=CENTER, zorder=5)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(title, fontsize="medium")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    label = name if name else "formation"
    fig.suptitle(f"{label}: the fields (23) is built from\n{_params_line(f)}; "
                 "R*, R_in, R_out: solid, dashed, dotted")
    return fig


def _draw_field(panel: Any, f: Formation, grid: FieldGrid) -> None:
    """The left panel: the field's arrows on ``grid``, the band flow on R*, the three
    ellipses and the centre, with the colour bar of the outward component."""
    ax = panel.add_subplot(1, 1, 1)
    step = float(np.diff(grid.x[0, :2])[0])
    norm = Normalize(-1.0, 1.0)
    q = ax.quiver(grid.x, grid.y, grid.u, grid.v, grid.radial, cmap=RADIAL_CMAP, norm=norm,
                  angles="xy", scale_units="xy", scale=1.0 / (0.9 * step), width=0.0028,
                  headwidth=3.5, headlength=4.0, zorder=3)
    if not f.is_line:
        # The band flow: arrows on the R* ellipse itself, where N_perp is 1 and W is 0.
        e = ellipse_xy(f.center[0], f.center[1], f.heading, f.R_star, f.gamma * f.R_star, 41)[:-1]
        vb = formation_field(e, f.center, f.heading, f.field_params(), perp=1.0)
        ax.quiver(e[:, 0], e[:, 1], vb[:, 0], vb[:, 1], color="tab:green", angles="xy",
                  scale_units="xy", scale=1.0 / (0.9 * step), width=0.0042, headwidth=3.5,
                  headlength=4.0, zorder=6, label=r"flow along the band on $R^*$ ($N_\perp$)")
    cax = ax.inset_axes((1.03, 0.0, 0.035, 1.0))  # as tall as the (equal-aspect) map
    cb = panel.colorbar(q, cax=cax)
    cb.set_ticks([-1.0, -0.5, 0.0, 0.5, 1.0],
                 labels=["−1 in", "−0.5", "0 along", "0.5", "+1 out"])
    cb.set_label("outward component of the arrow")
    for radius, style, lw, label in (
        (f.R_star, "-", 2.0, "$R^*$ ellipse (target)"),
        (f.R_in, "--", 1.2, r"$R_{in}$ = R* − ΔR_in"),
        (f.R_out, ":", 1.4, r"$R_{out}$ = R* + ΔR_out"),
    ):
        e = ellipse_xy(f.center[0], f.center[1], f.heading, radius, f.gamma * radius)
        ax.plot(e[:, 0], e[:, 1], ls=style, lw=lw, color=BAND if style == "-" else "black",
                zorder=4, label=label)
    ax.plot([f.center[0]], [f.center[1]], "+", ms=11, mew=2, color=CENTER, zorder=5,
            label="centre")
    ax.set_xlim(float(grid.x.min()) - step, float(grid.x.max()) + step)
    ax.set_ylim(float(grid.y.min()) - step, float(grid.y.max()) + step)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    kind = "line field (30): −S_out n" if f.is_line else "field (23): W(r) n + SGN N⊥(r) t"
    ax.set_title(f"vector field, {kind}", fontsize="medium")
    panel.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=3,
                 fontsize="small", frameon=False)


def _draw_weights(panel: Any, f: Formation) -> None:
    """The right panel: S_in, S_out and N_perp against r (Fig. 6) above the outward weight
    W (Fig. 7; -S_out for a line), with R_in, R* and R_out marked."""
    axs = panel.subplots(2, 1, sharex=True)
    r0 = max(0.0, f.R_in - 3.0 * f.dR_in)
    r1 = f.R_out + 3.0 * f.dR_out
    r = np.linspace(r0, r1, 600)
    si = s_in(r, f.alpha_in, f.R_star, f.dR_in)
    so = s_out(r, f.alpha_out, f.R_star, f.dR_out)
    npp = n_perp(r, f.R_star, f.alpha_perp_in, f.alpha_perp_out)
    w = weight(r, f.alpha_in, f.alpha_out, f.R_star, f.dR_in, f.dR_out)
    a = axs[0]
    if not f.is_line:
        # (Fig. 6's text, after (17), names them the other way round: E15)
        a.plot(r, si, color="tab:red", lw=1.8,
               label=r"$S_{in}$ (pushes out, inside; Fig. 6's text: $S_{out}$)")
    a.plot(r, so, color="tab:blue", lw=1.8,
           label=r"$S_{out}$ (pulls in, outside; Fig. 6's text: $S_{in}$)")
    if not f.is_line:
        a.plot(r, npp, color="tab:green", lw=1.8, ls="--", label=r"$N_\perp$ (flow along band)")
    a.set_ylabel("weight")
    a.set_ylim(-0.05, 1.12)
    a.set_title("weighting functions (Fig. 6)", fontsize="medium")
    a.legend(loc="center right", fontsize="small", framealpha=0.9)
    b = axs[1]
    b.axhline(0.0, color="0.3", lw=0.8)
    if f.is_line:  # (30) keeps only the pull from outside
        w = -so
        b.plot(r, w, color="black", lw=1.8, label=r"$-S_{out}$ (line field (30))")
    else:
        b.plot(r, w, color="black", lw=1.8, label=r"$W = S_{in} - S_{out}$")
    if (w > 0).any():
        b.fill_between(r, 0.0, w, where=w > 0, color="tab:red", alpha=0.2, lw=0,
                       label="pushes out")
    b.fill_between(r, 0.0, w, where=w < 0, color="tab:blue", alpha=0.2, lw=0, label="pulls in")
    b.set_ylabel("outward weight")
    b.set_ylim(-1.1, 1.1)
    b.set_xlabel("elliptic distance r (m)")
    b.set_title("outward weight (Fig. 7)", fontsize="medium")
    b.legend(loc="upper right", fontsize="small", framealpha=0.9)
    for a in axs:
        for rv, ls in ((f.R_in, "--"), (f.R_star, "-"), (f.R_out, ":")):
            a.axvline(rv, color="0.45", lw=0.9, ls=ls, zorder=0)
        a.grid(True, lw=0.4, alpha=0.4)
        a.set_xlim(r0, r1)
    top = axs[0].secondary_xaxis("top")
    top.set_ticks([f.R_in, f.R_star, f.R_out], labels=[r"$R_{in}$", "$R^*$", r"$R_{out}$"])
    close = 0.06 * (r1 - r0)  # labels nearer than this would overlap: push them apart
    tl = top.get_xticklabels()
    if f.dR_in < close:
        tl[0].set_horizontalalignment("right")
    if f.dR_out < close:
        tl[2].set_horizontalalignment("left")
