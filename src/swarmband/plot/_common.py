"""What every figure shares: titles, colours, ellipse outlines, view fitting, decimation.

Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas, made without
``pyplot``: no global state, no screen, nothing to close but the figure itself.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from swarmband.fields import from_formation_frame
from swarmband.formations.formation import band_edges
from swarmband.sim.trajectory import Trajectory, surface_columns

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Resolution of the PNG figures.
DPI = 120

# One colour per kind of mark, the same in every figure.
ROBOT = "tab:red"
INACTIVE = "0.55"
BAND = "tab:blue"
BAND_FILL = "#9ecae1"
CENTER = "black"
OBSTACLE = "#2b2b2b"
AVOID = "tab:green"


def new_figure(
    figsize: tuple[float, float], *, dpi: float = DPI, constrained: bool = True
) -> Figure:
    """A figure on its own Agg canvas (no pyplot, no screen), constrained layout by default."""
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained" if constrained else None)
    FigureCanvasAgg(fig)
    return fig


def scenario_name(traj: Trajectory) -> str:
    """The scenario's name from ``traj.meta``, or ``"run"`` when it has none."""
    name = traj.meta.get("scenario")
    return str(name) if name not in (None, "") else "run"


def interrupted_note(traj: Trajectory) -> str:
    """``" (interrupted at t = 12.3 s)"`` for an interrupted run, else ``""``."""
    flag = traj.meta.get("interrupted", False)
    if isinstance(flag, str):
        flag = flag.strip().lower() in ("1", "true", "yes")
    if not flag:
        return ""
    t_end = float(traj.t[-1]) if traj.n_steps else 0.0
    return f" (interrupted at t = {t_end:.1f} s)"


def title(traj: Trajectory, what: str) -> str:
    """``"<scenario>: <what>"``, with the interruption marked."""
    return f"{scenario_name(traj)}: {what}{interrupted_note(traj)}"


def decimate(n_steps: int, max_n: int) -> npt.NDArray[np.intp]:
    """At most ``max_n`` step indices spread evenly over ``range(n_steps)``, first and last kept."""
    if n_steps <= 0:
        return np.zeros(0, dtype=np.intp)
    if n_steps <= max_n:
        return np.arange(n_steps, dtype=np.intp)
    return np.unique(np.round(np.linspace(0, n_steps - 1, max(max_n, 2))).astype(np.intp))


def ellipse_xy(xc: float, yc: float, phi: float, a: float, b: float, n: int = 241) -> FloatArray:
    """``[n, 2]`` world points of the ellipse with semi-axes a (along heading phi) and b."""
    s = np.linspace(0.0, 2.0 * math.pi, n)
    return from_formation_frame(np.stack([a * np.cos(s), b * np.sin(s)], axis=-1), (xc, yc), phi)


class StepFormation(NamedTuple):
    """The recorded formation of one step, as plain floats."""

    xc: float
    yc: float
    phi: float
    R_star: float
    gamma: float
    dR_in: float
    dR_out: float
    dR_avoid: float
    n_active: float

    @property
    def ok(self) -> bool:
        """Whether there is an ellipse to draw (finite centre and size)."""
        vals = (self.xc, self.yc, self.phi, self.R_star, self.gamma)
        return all(math.isfinite(v) for v in vals) and self.R_star > 0 and self.gamma > 0

    def ellipse(self, radius: float, n: int = 241) -> FloatArray:
        """``[n, 2]`` points of the ellipse r = ``radius`` (semi-axes r and gamma r)."""
        return ellipse_xy(self.xc, self.yc, self.phi, radius, self.gamma * radius, n)

    @property
    def band(self) -> tuple[float, float]:
        """``(R_in, R_out)``, the band's edges (6), (7)."""
        return band_edges(self.R_star, self.dR_in, self.dR_out)


def _at_step(f: dict[str, npt.NDArray[np.float64]], k: int) -> StepFormation:
    return StepFormation(*(float(np.asarray(f[name])[k]) for name in StepFormation._fields))


def step_formation(traj: Trajectory, k: int) -> StepFormation:
    return _at_step(traj.formation, k)


def step_formations(traj: Trajectory, k: int) -> list[StepFormation]:
    """Every surface of step k (several summed, (5)), or the one recorded formation."""
    sf = traj.surfaces()
    if sf is None:
        return [step_formation(traj, k)]
    return [_at_step(surface_columns(traj.formation, sf, j), k) for j in range(sf.k)]


def obstacles_at(traj: Trajectory, k: int) -> FloatArray:
    """``[m, 2]`` finite obstacle (convoy vehicle) positions at step k."""
    obs = np.asarray(traj.obstacles, dtype=np.float64)
    if obs.ndim != 3 or obs.shape[1] == 0 or obs.shape[0] != traj.n_steps:
        return np.zeros((0, 2))
    o = obs[k]
    return np.asarray(o[np.isfinite(o).all(axis=-1)], dtype=np.float64)


def has_obstacles(traj: Trajectory) -> bool:
    obs = np.asarray(traj.obstacles)
    return bool(obs.ndim == 3 and obs.shape[1] > 0 and obs.shape[0] == traj.n_steps
                and np.isfinite(obs).any())


def robots_at(traj: Trajectory, k: int) -> tuple[FloatArray, FloatArray]:
    """``(active [a, 2], inactive [b, 2])`` finite robot positions at step k."""
    p = np.asarray(traj.pos[k], dtype=np.float64)
    fin = np.isfinite(p).all(axis=-1)
    act = np.asarray(traj.active[k], dtype=bool)
    return p[fin & act], p[fin & ~act]


def center_path(traj: Trajectory) -> FloatArray:
    """``[T, 2]`` the formation centre at every recorded step."""
    f = traj.formation
    return np.stack([np.asarray(f["xc"], dtype=np.float64), np.asarray(f["yc"], dtype=np.float64)],
                    axis=-1)


class Box(NamedTuple):
    """An axis-aligned box ``[x0, x1] x [y0, y1]`` in metres."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    def union(self, other: Box) -> Box:
        return Box(min(self.x0, other.x0), max(self.x1, other.x1),
                   min(self.y0, other.y0), max(self.y1, other.y1))

    def padded(self, frac: float = 0.08, minimum: float = 1.0) -> Box:
        """Grown by ``frac`` of its larger side on each side (at least ``minimum`` metres)."""
        pad = max(frac * max(self.width, self.height), minimum)
        return Box(self.x0 - pad, self.x1 + pad, self.y0 - pad, self.y1 + pad)

    def shifted(self, dx: float, dy: float) -> Box:
        return Box(self.x0 + dx, self.x1 + dx, self.y0 + dy, self.y1 + dy)


def bounding_box(points: FloatArray) -> Box | None:
    """The box around the finite rows of ``points`` ``[m, 2]``; None when there are none."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=-1)]
    if not p.size:
        return None
    lo, hi = p.min(axis=0), p.max(axis=0)
    return Box(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def step_box(traj: Trajectory, k: int) -> Box:
    """What matters at step k: the robots, the R_out ellipse, the centre and the obstacles."""
    parts = [traj.pos[k], obstacles_at(traj, k)]
    for sf in step_formations(traj, k):
        if sf.ok:
            parts.append(sf.ellipse(max(sf.band[1], sf.R_star), 121))
            parts.append(np.array([[sf.xc, sf.yc]]))
    pts = np.concatenate([np.asarray(q, dtype=np.float64).reshape(-1, 2) for q in parts])
    box = bounding_box(pts)
    return box if box is not None else Box(-1.0, 1.0, -1.0, 1.0)


def union_box(boxes: list[Box]) -> Box:
    out = boxes[0]
    for b in boxes[1:]:
        out = out.union(b)
    return out


def shared_view(boxes: list[Box], max_growth: float = 2.5) -> Box | None:
    """One view for all boxes when it is not much bigger than the largest of them, else None."""
    if not boxes:
        return None
    u = union_box(boxes)
    largest = max(max(b.width, 1e-9) * max(b.height, 1e-9) for b in boxes)
    if max(u.width, 1e-9) * max(u.height, 1e-9) <= max_growth * largest:
        return u
    return None


def with_aspect(box: Box, aspect: float) -> Box:
    """``box`` grown about its middle until height / width equals ``aspect``."""
    w, h = max(box.width, 1e-9), max(box.height, 1e-9)
    mx, my = 0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1)
    if h / w < aspect:
        h = w * aspect
    else:
        w = h / aspect
    return Box(mx - w / 2, mx + w / 2, my - h / 2, my + h / 2)


def view_aspect(boxes: list[Box], lo: float = 0.6, hi: float = 1.25) -> float:
    """A common height / width for panels showing these boxes (each about its own middle),
    kept within [lo, hi]."""
    w = max(max(b.width for b in boxes), 1e-9)
    h = max(max(b.height for b in boxes), 1e-9)
    return float(min(max(h / w, lo), hi))


def apply_view(ax: Any, box: Box, aspect: float | None = None) -> None:
    """Show ``box`` (grown to height / width ``aspect`` if given) at equal scale in x and y."""
    if aspect is not None:
        box = with_aspect(box, aspect)
    ax.set_xlim(box.x0, box.x1)
    ax.set_ylim(box.y0, box.y1)
    ax.set_aspect("equal", adjustable="box")


_EVENT = re.compile(r"^\s*t\s*=\s*([-+0-9.eE]+)\s*s\s*:\s*(.*)$")


def log_events(traj: Trajectory, max_events: int = 20) -> list[tuple[float, str]]:
    """``(time, message)`` of the run's log lines ``"t = 60.00 s: ..."``; none when too many."""
    out: list[tuple[float, str]] = []
    for line in traj.meta.get("log", []) or []:
        m = _EVENT.match(str(line))
        if m is None:
            continue
        try:
            out.append((float(m.group(1)), m.group(2).strip()))
        except ValueError:
            continue
    return out if len(out) <= max_events else []


def save(fig: Figure, path: Path, dpi: float = DPI) -> Path:
    """Write ``fig`` as a PNG (or the format of the suffix) and return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
