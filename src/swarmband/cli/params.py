"""``swarmband params NAME [--n-robots N] [--json]``: a formation's input and derived parameters."""

from __future__ import annotations

import json
import sys
import warnings
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from swarmband.cli.errors import PROG, InputError
from swarmband.cli.resolve import (
    known_names,
    resolve_after,
    resolve_formation,
    resolve_scenario,
    resolve_surfaces,
)
from swarmband.formations import DispersionWarning, Formation, check_dispersion
from swarmband.scenarios import departures, reading

# Rows of the table: key -> (unit and meaning, the paper's equations). The inputs, then from
# FIRST_DERIVED on what formation.derived() gives.
ROWS: dict[str, tuple[str, str]] = {
    "shape": ("formation shape", "Sec. IV"),
    "R_star": ("m; R*, semi-axis A along the heading", "(4)"),
    "gamma": ("B / A, the axis ratio", "(1), (16)"),
    "dR_in": ("m; band width inside R*", "(6)"),
    "dR_out": ("m; band width outside R*", "(7)"),
    "dR_avoid": ("m; spacing, half-strength repulsion", "(25)"),
    "kappa": ("maximum repulsion strength", "(25)"),
    "epsilon": ("limiting functions' value at R*", "(18)"),
    "center": ("m; centre, world frame", "(3)"),
    "heading": ("rad; direction of the x-axis", "(3)"),
    "n_robots": ("N, robots sharing the ellipse", "(29)"),
    "R_in": ("m; inner band edge, R* - dR_in", "(6)"),
    "R_out": ("m; outer band edge, R* + dR_out", "(7)"),
    "alpha_in": ("1/m; slope of S_in", "(18)"),
    "alpha_out": ("1/m; slope of S_out", "(19)"),
    "alpha_perp": ("1/m²; N_perp outside R* (also SGN)", "(22), (21)"),
    "alpha_perp_in": ("1/m²; N_perp inside R*", "(22)"),
    "alpha_avoid": ("1/m; slope of S_avoid", "(27)"),
    "semi_axis_B": ("m; semi-axis B = gamma R*", "(16)"),
    "perimeter": ("m; of the R* ellipse, the approximation of (29) corrected", "(29)"),
    "dR_avoid_max": ("m; even-spread bound, perimeter / N", "(29)"),
}
FIRST_DERIVED = "R_in"
CAPTION = "Equation numbers are the paper's; several are corrected, see docs/errata.md."


def formation_record(formation: Formation, n_robots: int) -> dict[str, Any]:
    """The input parameters under their schema names, ``n_robots``, and the derived ones.

    ``dR_avoid_max`` is the corrected bound (29) for ``n_robots``; ``dispersion_ok`` says
    whether dR_avoid is within it (always true for lines, which (29) does not govern).
    """
    record: dict[str, Any] = formation.model_dump(mode="json")
    record["n_robots"] = n_robots
    record.update(formation.derived(n_robots))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DispersionWarning)
        record["dispersion_ok"] = check_dispersion(formation, n_robots)
    return record


def _dispersion_warning(formation: Formation, n_robots: int) -> str | None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DispersionWarning)
        check_dispersion(formation, n_robots)
    for w in caught:
        if issubclass(w.category, DispersionWarning):
            return str(w.message)
    return None


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | tuple):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def _table(title: str, record: dict[str, Any]) -> Table:
    table = Table(title=Text(title), caption=CAPTION, title_justify="left", caption_justify="left")
    table.add_column("parameter", no_wrap=True)
    table.add_column("value", justify="right", no_wrap=True)
    table.add_column("unit / meaning")
    table.add_column("eq.", no_wrap=True)
    for key, (meaning, eq) in ROWS.items():
        if key == FIRST_DERIVED:
            table.add_section()
        table.add_row(key, _fmt(record[key]), meaning, eq)
    return table


HELP = (
    "Show a formation's input and derived parameters: R_in, R_out, the alphas, the perimeter "
    "and the bound (29) on dR_avoid for the robot count.\n\n"
    'The second stage of a two-stage formation (paper-influx) comes as "after"; --n-robots '
    "sets the robot count of the first stage only. A warning goes to stderr when dR_avoid is "
    "above the bound."
)


def params_command(
    name: Annotated[
        str,
        typer.Argument(
            metavar="NAME",
            help=f"A built-in formation name: {', '.join(known_names())}.",
            show_default=False,
        ),
    ],
    n_robots: Annotated[
        int | None,
        typer.Option(
            "--n-robots",
            "-n",
            help="Robot count for the bound (29); default: the formation's own.",
            show_default=False,
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
) -> None:
    """Print a formation's input and derived parameters (the help text is :data:`HELP`)."""
    if n_robots is not None and n_robots < 1:
        raise InputError(f"{n_robots} is not allowed: must be an integer >= 1", key="--n-robots")
    formation, default_n, label = resolve_formation(name)
    n = default_n if n_robots is None else n_robots
    stages: list[tuple[str, Formation, int]] = [(label, formation, n)]
    after = resolve_after(name)
    if after is not None:
        stages.append((f"{label}: after", after[0], after[1]))

    out: dict[str, Any] = {"source": label, **formation_record(formation, n)}
    if after is not None:
        out["after"] = formation_record(*after)
    surfaces = resolve_surfaces(name)
    if surfaces:  # (5): each surface with its own robots; [formation] alone runs nowhere
        stages = [(f"{label}: surfaces.{i}", f, k) for i, (f, k) in enumerate(surfaces)]
        out["surfaces"] = [
            {"offset": list(f.center), "turn": f.heading, **formation_record(f, k)}
            for f, k in surfaces
        ]

    sc = resolve_scenario(name)
    if sc is not None:  # how it reads (25) and gamma, and what it adds to the paper's terms
        out["reading"] = reading(sc)
        out["departures"] = departures(sc)

    for stage_label, f, count in stages:
        message = _dispersion_warning(f, count)
        if message is not None:
            print(f"{PROG}: warning: {stage_label}: {message}", file=sys.stderr)

    if as_json:
        sys.stdout.write(json.dumps(out, indent=2, allow_nan=False) + "\n")
        return
    console = Console(highlight=False, markup=False)  # names are never read as markup
    if surfaces:
        for i, rec in enumerate(out["surfaces"]):
            where = f"offset {_fmt(rec['offset'])} m, turn {_fmt(rec['turn'])} rad"
            console.print(_table(f"{label}, surfaces.{i} ({where}): {rec['n_robots']} robots", rec))
    else:
        console.print(_table(f"{label}: {n} robots", out))
    if after is not None:
        console.print(_table(f"{label}, after the stage change: {after[1]} robots", out["after"]))
    if sc is not None:
        r = out["reading"]
        printed = sc.formation.gamma
        note = "" if r["gamma"] == "ratio" or printed == 1.0 else (
            f"; the printed gamma {_fmt(printed)} is B / A = {_fmt(formation.gamma)}")
        console.print(
            f"reading: avoid = {r['avoid']}, gamma = {r['gamma']}{note} (docs/errata.md)"
        )
        added = out["departures"]
        console.print("added to the paper's equations: " + ("nothing" if not added else ""))
        for line in added:
            console.print(f"  - {line}")


def register(app: typer.Typer) -> None:
    """Add ``swarmband params`` to the app."""
    app.command("params", help=HELP)(params_command)
