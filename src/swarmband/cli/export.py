"""``swarmband export RUN --mcap | --rosbag2``: a run folder for other tools (MCAP for
Foxglove; a rosbag2 of standard ROS 2 messages for ``ros2 bag`` and Foxglove)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from swarmband.cli.writing import writing
from swarmband.errors import InvalidInput

MCAP_FILE = "run.mcap"
ROSBAG_DIR = "rosbag2"
FORMATS = ("--mcap", "--rosbag2")

HELP = (
    "Export a run folder (written by 'swarmband run') for other tools. --mcap writes an MCAP "
    f"file (default RUN/{MCAP_FILE}) that Foxglove opens: the robots, the formation's R* "
    "ellipse and band, the centre and obstacles on a 3D panel, and for GPS runs the track on "
    f"a Map panel. --rosbag2 writes a rosbag2 folder (default RUN/{ROSBAG_DIR}, MCAP storage): "
    "each robot's nav_msgs/Odometry on /NS/robot<i>/odom and the formation centre on "
    "/NS/formation/center, for ros2 bag play and Foxglove. Prints the path written."
)


def export_command(
    folder: Annotated[
        Path,
        typer.Argument(metavar="RUN", help="A run folder.", show_default=False),
    ],
    mcap_format: Annotated[bool, typer.Option("--mcap", help="Write MCAP (Foxglove).")] = False,
    rosbag2: Annotated[
        bool, typer.Option("--rosbag2", help="Write a rosbag2 folder (MCAP storage).")
    ] = False,
    namespace: Annotated[
        str, typer.Option("--namespace", metavar="NS", help="--rosbag2: the topics' namespace.")
    ] = "",
    robot_name: Annotated[
        str, typer.Option("--robot-name", metavar="NAME",
                          help="--rosbag2: robot i's name, {i} for its number (robot{i}).")
    ] = "robot{i}",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            metavar="FILE",
            help=f"The file (--mcap, default RUN/{MCAP_FILE}) or folder (--rosbag2, default "
            f"RUN/{ROSBAG_DIR}) to write.",
            show_default=False,
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing FILE.")] = False,
) -> None:
    """Export a run folder (the help text is :data:`HELP`)."""
    if mcap_format == rosbag2:
        what = "no format given" if not mcap_format else "two formats given"
        raise InvalidInput(f"export: {what}; give one of: {', '.join(FORMATS)}")
    if rosbag2:
        _rosbag2(folder, out, namespace, robot_name, force)
        return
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


def _rosbag2(folder: Path, out: Path | None, namespace: str, robot_name: str,
             force: bool) -> None:  # fmt: skip
    """``--rosbag2``: the bag written aside, then moved to ``out`` whole."""
    from swarmband.io import read_run, record
    from swarmband.ros2.dds import names

    where = names(namespace, robot_name)
    traj = read_run(folder)
    target = out if out is not None else folder / ROSBAG_DIR
    if target.exists() and not target.is_dir():
        raise InvalidInput(f"--out {target}: is a file, must be a folder for the rosbag2")
    if target.exists():
        if not force:
            raise InvalidInput(f"{target}: exists already; pass --force to replace it")
        if not (target / "metadata.yaml").is_file():
            raise InvalidInput(f"{target}: is not a rosbag2 folder (no metadata.yaml); --force "
                               "replaces only a rosbag2")  # fmt: skip
    if not target.parent.is_dir():
        raise InvalidInput(f"--out {target}: no such folder {target.parent}")
    from swarmband.ros2.bag import write_rosbag2

    full = f"{target.name} was not written; free some space, or export elsewhere with --out"
    with writing(target, no_space=full), tempfile.TemporaryDirectory(
        prefix=".rosbag2-", dir=target.parent
    ) as tmp:
        staged = Path(tmp) / "bag"
        write_rosbag2(staged, traj, where)
        if target.exists():
            shutil.rmtree(target)
        staged.rename(target)
        record(folder, sorted(target.iterdir()))
    typer.echo(str(target))


def register(app: typer.Typer) -> None:
    """Add ``swarmband export`` to the app."""
    app.command("export", help=HELP)(export_command)
