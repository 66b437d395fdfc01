"""Layer 10: the ``swarmband`` command line (Typer and Rich).

:func:`main` is the console script's entry point (and ``python -m swarmband``'s). It takes
charge of SIGINT and SIGTERM before anything heavy is imported (:mod:`swarmband.cli.signals`),
then runs the Typer application of :mod:`swarmband.cli.application`; see
:mod:`swarmband.cli.errors` for the exit codes and the one-line error messages.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Any

from swarmband.cli import signals

if TYPE_CHECKING:
    from swarmband.cli.application import COMMANDS, app, create_app


def main() -> None:
    """Entry point of the ``swarmband`` console script and of ``python -m swarmband``."""
    signals.install()
    code: int
    try:
        try:
            from swarmband.cli.application import app

            signals.check()  # a signal during start-up: nothing was computed
            app(prog_name="swarmband")  # exits through run_guarded, which reports signals
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except signals.Interrupted as exc:  # during start-up, or a second signal
        code = exc.exit_code
    _exit(code)


def _exit(code: int) -> None:
    """Flush the output and end the process with ``code``.

    Python puts the default signal handlers back while it finalises, so a SIGTERM in that
    last moment would kill the process by the signal (no message, status -15). Nothing is
    pending by now (files are closed, the run folder is in place), so the process ends
    here, without finalising. A signal noticed by nobody (a command that finished anyway)
    still gives its exit code and its one line.
    """
    if signals.received() is not None:
        if not signals.reported():
            print("swarmband: interrupted", file=sys.stderr)
        if code == 0:
            code = signals.exit_code()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            pass
    os._exit(code)


def __getattr__(name: str) -> Any:
    if name in ("COMMANDS", "app", "create_app"):  # the application, imported on first use
        from swarmband.cli import application

        return getattr(application, name)
    raise AttributeError(f"module 'swarmband.cli' has no attribute {name!r}")


__all__ = ["COMMANDS", "app", "create_app", "main"]
