"""``swarmband list``: the built-in scenarios, one per line, with a one-line description."""

from __future__ import annotations

import typer

from swarmband.scenarios import describe


def list_scenarios() -> None:
    """The built-in scenario names, one per line, with a one-line description."""
    rows = describe()
    width = max(len(n) for n, _ in rows)
    for name, text in rows:
        typer.echo(f"{name:<{width}}  {text}")


def register(app: typer.Typer) -> None:
    app.command("list", help="List the built-in scenarios.")(list_scenarios)
