"""``swarmband plot DIR``: (re)draw a run folder's figures into ``DIR/figures``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from swarmband import scenarios
from swarmband.cli.errors import user_input
from swarmband.cli.writing import writing
from swarmband.formations import Formation

HELP = (
    "Redraw the figures of a run folder (written by 'swarmband run') into DIR/figures: "
    "snapshots, formation parameters, member distances, 3-D paths, the formation's field "
    "and an animated GIF. Prints the paths written."
)


def run_formation(folder: Path) -> Formation:
    """The (first) formation of the run's ``scenario.toml``.

    The trajectory records the formation's numbers but not its shape, kappa or epsilon,
    which the field figure needs.

    Raises:
        ScenarioError: scenario.toml is missing or malformed (one line naming it).
    """
    from swarmband.io import SCENARIO_FILE

    path = folder / SCENARIO_FILE
    if not path.is_file():
        raise scenarios.ScenarioError(str(path), "", "missing: not a complete run folder")
    with user_input(str(path)):
        return scenarios.load(str(path)).scenario.formation.formation()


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
    from swarmband.io import FIGURES, read_run, record
    from swarmband.plot import draw_all  # Matplotlib only for the commands that draw

    traj = read_run(folder)  # RunFolderError (a ValueError) -> one line, exit 2
    formation = run_formation(folder)  # a malformed scenario.toml is reported, not skipped
    full = "the figures are not all drawn; free some space and run 'swarmband plot' again"
    with writing(folder / FIGURES, no_space=full):
        paths = draw_all(traj, folder / FIGURES, formation=formation, animation=gif)
        record(folder, paths)  # listed in the manifest: --force may replace them
    for p in paths:
        typer.echo(str(p))


def register(app: typer.Typer) -> None:
    """Add ``swarmband plot`` to the app."""
    app.command("plot", help=HELP)(plot_command)
