"""Layer 6: figures and animations of runs and formations (Matplotlib on Agg, no screen).

Each figure kind is a function returning a :class:`matplotlib.figure.Figure` (made without
``pyplot``, so nothing global needs closing):

- :func:`snapshots_figure` (Figs. 10-14): the swarm, band and centre at four times.
- :func:`parameters_figure` (Fig. 15): the formation's parameters over time.
- :func:`distances_figure` (Fig. 18): distances between members over time.
- :func:`paths3d_figure` (Fig. 19): robot paths with time on the vertical axis.
- :func:`field_figure` (Figs. 4-8): a formation's vector field and weighting functions;
  :func:`gradient_fields_figure` (Figs. 4(a)-(c), 5): the fields it is built from, apart.
- :func:`write_gif`: an animated GIF of the run.

:func:`draw_all` writes all that apply to a run into a folder (``swarmband plot``).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from swarmband.formations import Formation
from swarmband.plot._common import DPI, save
from swarmband.plot.animation import make_animation, write_gif
from swarmband.plot.distances import distances_figure, nearest_neighbour_distances
from swarmband.plot.field import FieldGrid, field_figure, field_grid, gradient_fields_figure
from swarmband.plot.parameters import parameters_figure
from swarmband.plot.paths3d import paths3d_figure
from swarmband.plot.snapshots import snapshot_steps, snapshots_figure
from swarmband.sim.trajectory import Trajectory

#: The files :func:`draw_all` writes, by figure kind.
FILES: dict[str, str] = {
    "snapshots": "snapshots.png",
    "parameters": "parameters.png",
    "distances": "distances.png",
    "paths3d": "paths3d.png",
    "field": "field.png",
    "animation": "animation.gif",
}


def draw_all(
    traj: Trajectory,
    out_dir: str | Path,
    *,
    formation: Formation | None = None,
    animation: bool = True,
    dpi: float = DPI,
) -> list[Path]:
    """Write every figure that makes sense for the run into ``out_dir`` (created if needed).

    The snapshots need one recorded step; the parameters, paths and animation two; the
    distances two steps and two robots; the field figure the run's ``formation`` (the
    trajectory records only its numbers, not kappa, epsilon or the shape), or, for several
    surfaces, one per surface (``field.png``, ``field-surface-1.png``, ...).

    Args:
        traj: the run.
        out_dir: the folder (a run folder's ``figures/``).
        formation: the run's (first) formation, for ``field.png``; None leaves it out.
        animation: also write the GIF.
        dpi: resolution of the PNGs.

    Returns:
        The paths written, in the order of :data:`FILES`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def put(kind: str, fig: Figure) -> None:
        written.append(save(fig, out / FILES[kind], dpi))

    if traj.n_steps >= 1:
        put("snapshots", snapshots_figure(traj))
    if traj.n_steps >= 2:
        put("parameters", parameters_figure(traj))
        if traj.n_robots >= 2:
            put("distances", distances_figure(traj))
        put("paths3d", paths3d_figure(traj))
    name = traj.meta.get("scenario") or None
    sf = traj.surfaces()
    if sf is not None and traj.n_steps >= 1:  # several surfaces (5): each one's own field
        for k in range(sf.k):
            fig = field_figure(traj.placed_surface(k), name=f"{name or 'run'}, surfaces.{k}")
            file = FILES["field"] if k == 0 else f"field-surface-{k}.png"
            written.append(save(fig, out / file, dpi))
    elif formation is not None:
        put("field", field_figure(formation, name=name))
    if animation and traj.n_steps >= 2:
        written.append(write_gif(traj, out / FILES["animation"]))
    return written


__all__ = [
    "FILES",
    "FieldGrid",
    "distances_figure",
    "draw_all",
    "field_figure",
    "field_grid",
    "gradient_fields_figure",
    "make_animation",
    "nearest_neighbour_distances",
    "parameters_figure",
    "paths3d_figure",
    "snapshot_steps",
    "snapshots_figure",
    "write_gif",
]
