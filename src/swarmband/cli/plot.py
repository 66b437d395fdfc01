"""``swarmband plot DIR``: (re)draw a run folder's figures into ``DIR/figures``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from swarmband import scenarios
from swarmband.formations import Formation
from swarmband.io import FIGURES, SCENARIO_FILE, read_run
from swarmband.plot import draw_all

HELP = (
    "Redraw the figures of a run folder (written by 'swarmband run') into DIR/figures: "
    "snapshots, formation parameters, member distances, 3-D paths, the formation's field "
    "and an animated GIF. Prints the paths written."
)


def run_formation(folder: Path) -> Formation | None:
    """The (first) formation of the run's ``scenario.toml``; None when it cannot be read.

    The trajectory records the formation's numbers but not its shape, kappa or epsilon,
    which the field figure needs.
    """
    path = folder / SCENARIO_FILE
    if not path.is_file():
        return None
    try:
        return scenarios.load(str(path)).scenario.formation.formation()
    except (ValueError, OSError):  # ScenarioError and pydantic's errors are ValueErrors
        return None


def plot_command(
    folder: Annotated[
        Path,
        typer.Argument(metavar="DIR", help="A run folder.", show_default=False),
    ],
    gif: Annotated[
        bool, typer.Option("--gif/--no-gif", help="Also write the animation (GIF).")
    ] = True,
) -> None:
    """Redraw a run folder's figures (the help text is :data:`HELP`)."""
    traj = read_run(folder)  # RunFolderError (a ValueError) -> one line, exit 2
    paths = draw_all(traj, folder / FIGURES, formation=run_formation(folder), animation=gif)
    for p in paths:
        typer.echo(str(p))


def register(app: typer.Typer) -> None:
    """Add ``swarmband plot`` to the app."""
    app.command("plot", help=HELP)(plot_command)
