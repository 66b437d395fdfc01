"""``swarmband field NAME_OR_FILE --out FILE``: a formation's vector field (Figs. 4-8)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from swarmband import scenarios
from swarmband.cli.errors import InputError
from swarmband.cli.resolve import unknown_name
from swarmband.formations import PRESETS, Formation

HELP = (
    "Draw the vector field of a formation with its weighting functions S_in, S_out, N_perp "
    "and W (the paper's Figs. 4-8) into FILE (PNG, or PDF / SVG by its suffix).\n\n"
    "NAME_OR_FILE is a built-in scenario, a scenario file (.toml) or a formation preset; "
    "for a scenario with stages (paper-influx) the first formation is drawn."
)


def known_names() -> list[str]:
    """The built-in scenario names, then the presets that are not also scenarios."""
    names = scenarios.builtin_names()
    return names + [p for p in PRESETS if p not in names]


def resolve(name_or_file: str) -> tuple[Formation, str]:
    """The formation NAME_OR_FILE stands for, and the name to title it by.

    The scenario loader is tried first (built-in names and ``.toml`` files); a name that is
    not a scenario may be a formation preset.

    Raises:
        ScenarioError: a scenario file that cannot be used (one line naming it).
        InputError: an unknown name (the message lists the known ones).
    """
    path = Path(name_or_file)
    if name_or_file in scenarios.builtin_names() or path.suffix == ".toml" or path.exists():
        loaded = scenarios.load(name_or_file)
        label = loaded.scenario.name or path.stem or name_or_file
        return loaded.scenario.formation.formation(), label
    if name_or_file in PRESETS:
        return PRESETS[name_or_file].formation, name_or_file
    what = "a built-in scenario, a formation preset or a .toml file"
    raise unknown_name(name_or_file, known_names(), what)


def field_command(
    name_or_file: Annotated[
        str,
        typer.Argument(
            metavar="NAME_OR_FILE", help="A built-in name or a scenario file.", show_default=False
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out", "-o", metavar="FILE", help="The image file to write.", show_default=False
        ),
    ],
    force: Annotated[
        bool, typer.Option("--force", help="Replace FILE if it exists.")
    ] = False,
) -> None:
    """Draw a formation's field (the help text is :data:`HELP`)."""
    from swarmband.io import disk
    from swarmband.plot import field_figure  # Matplotlib only for the commands that draw

    if out.is_dir() or str(out) in ("", "."):
        raise InputError("is a folder; --out names the image file to write", source=str(out))
    if out.exists() and not force:
        raise InputError(
            "exists; choose another --out, or add --force to replace it", source=str(out)
        )
    why = disk.unwritable(out.parent)
    if why is not None:
        raise InputError(f"cannot write there ({why})", source=str(out))
    formation, label = resolve(name_or_file)
    fig = field_figure(formation, name=label)
    out.parent.mkdir(parents=True, exist_ok=True)
    fmt = out.suffix.lstrip(".").lower() or "png"
    allowed = fig.canvas.get_supported_filetypes()
    if fmt not in allowed:
        raise InputError(
            f"the suffix .{fmt} is not an image format; allowed: {', '.join(sorted(allowed))}",
            source=str(out), key="--out",
        )
    # Written beside its place and renamed: an interrupted write leaves no half image.
    part = out.with_name(f".{out.name}.part")
    try:
        fig.savefig(part, dpi=120, format=fmt)
        os.replace(part, out)
    except OSError as e:
        if e.errno not in disk.NO_SPACE:
            raise
        raise InputError(
            "no space left on the disk while writing the image (nothing was kept); free "
            "some space", source=str(out),
        ) from None  # fmt: skip
    finally:
        part.unlink(missing_ok=True)
    typer.echo(str(out))


def register(app: typer.Typer) -> None:
    """Add ``swarmband field`` to the app."""
    app.command("field", help=HELP)(field_command)
