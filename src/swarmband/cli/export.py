"""``swarmband export RUN --mcap``: a run folder as a file for other tools (MCAP for Foxglove)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from swarmband.cli.writing import writing
from swarmband.errors import InvalidInput

MCAP_FILE = "run.mcap"
FORMATS = ("--mcap",)

HELP = (
    "Export a run folder (written by 'swarmband run') for other tools. --mcap writes an MCAP "
    f"file (default RUN/{MCAP_FILE}) that Foxglove opens: the robots, the formation's R* "
    "ellipse and band, the centre and obstacles on a 3D panel, and for GPS runs the track on "
    "a Map panel. Prints the path written."
)


def export_command(
    folder: Annotated[
        Path,
        typer.Argument(metavar="RUN", help="A run folder.", show_default=False),
    ],
    mcap_format: Annotated[
        bool,
        typer.Option("--mcap", help="Write MCAP (Foxglove); the only format so far."),
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            metavar="FILE",
            help=f"The file to write (default: RUN/{MCAP_FILE}).",
            show_default=False,
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing FILE.")] = False,
) -> None:
    """Export a run folder (the help text is :data:`HELP`)."""
    if not mcap_format:
        raise InvalidInput(f"export: no format given; the formats are: {', '.join(FORMATS)}")
    from swarmband.io import read_run, record
    from swarmband.io.mcap import write_mcap  # foxglove only for the command that writes it

    traj = read_run(folder)  # RunFolderError (an InvalidInput) -> one line, exit 2
    target = out if out is not None else folder / MCAP_FILE
    if target.is_dir():
        raise InvalidInput(f"--out {target}: is a folder, must be a file")
    if target.exists() and not force:
        raise InvalidInput(f"{target}: exists already; pass --force to replace it")
    if not target.parent.is_dir():
        raise InvalidInput(f"--out {target}: no such folder {target.parent}")
    full = f"{target.name} was not written; free some space, or export elsewhere with --out"
    with writing(target, no_space=full):
        write_mcap(target, traj)
        try:
            record(folder, [target])  # a run folder's manifest lists it: --force replaces it
        except OSError:
            target.unlink(missing_ok=True)  # not left where --force would refuse the folder
            raise
    typer.echo(str(target))


def register(app: typer.Typer) -> None:
    """Add ``swarmband export`` to the app."""
    app.command("export", help=HELP)(export_command)
