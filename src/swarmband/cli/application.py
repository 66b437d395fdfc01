"""The Typer application: its group, its global options and the list of commands.

Each command lives in its own module under ``swarmband.cli`` and exposes
``register(app: typer.Typer) -> None``, which adds the command to the app; :data:`COMMANDS`
lists those functions in the order ``swarmband --help`` shows them. To add a command, write
``swarmband/cli/<name>.py`` with a ``register`` function and append it to :data:`COMMANDS`.

Errors are not handled in the commands: :class:`SwarmbandGroup` runs every invocation
through :func:`swarmband.cli.errors.run_guarded`, which turns bad input into one line on
stderr and exit code 2, and anything else into exit code 1.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

import swarmband
from swarmband.cli import (
    errors,
    export,
    field,
    list_cmd,
    params,
    plot,
    ros2,
    run,
    swarm,
    sweep,
    tune,
)

#: The commands, each a ``register(app)`` function of its own module.
COMMANDS: tuple[Callable[[typer.Typer], None], ...] = (
    list_cmd.register,
    run.register,
    params.register,
    plot.register,
    export.register,
    field.register,
    sweep.register,
    tune.register,
    swarm.register,
    ros2.register,
)


class SwarmbandGroup(TyperGroup):
    """The top-level Click group: parses and runs a command under one error policy."""

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        def call() -> Any:
            return super(SwarmbandGroup, self).main(
                args=args,
                prog_name=prog_name,
                complete_var=complete_var,
                standalone_mode=False,
                windows_expand_args=windows_expand_args,
                **extra,
            )

        if not standalone_mode:  # the caller handles errors itself
            return call()
        sys.exit(errors.run_guarded(call))


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"{errors.PROG} {swarmband.__version__}")
        raise typer.Exit()


def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_show_version,
            is_eager=True,
            help="Print the version and exit.",
        ),
    ] = False,
) -> None:
    """The global options (the help text is :data:`HELP`)."""


HELP = (
    "Swarm formation control with elliptical surfaces and limiting functions: the method of "
    "Barnes, Fields & Valavanis (IEEE SMC-B, 2009), with the errata of its printed equations "
    "resolved.\n\n"
    "Exit codes: 0 success, 2 bad input (one line on stderr), 1 internal error "
    f"(set {errors.DEBUG_ENV}=1 for the traceback)."
)


def create_app() -> typer.Typer:
    """A new ``swarmband`` application with every command of :data:`COMMANDS` registered."""
    new = typer.Typer(
        name=errors.PROG,
        cls=SwarmbandGroup,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        context_settings={"help_option_names": ["-h", "--help"]},
    )
    new.callback(help=HELP)(_root)
    for register in COMMANDS:
        register(new)
    return new


app = create_app()


def main() -> None:
    """Run the application (the console script's entry point, with signal handling, is
    :func:`swarmband.cli.main`)."""
    app(prog_name=errors.PROG)
