"""Layer 6: the ``swarmband`` command line (Typer and Rich).

``main()`` is the console script's entry point and ``app`` the Typer application; see
:mod:`swarmband.cli.app` for how commands register and :mod:`swarmband.cli.errors` for the
exit codes and the one-line error messages.
"""

from swarmband.cli.app import COMMANDS, app, create_app, main

__all__ = ["COMMANDS", "app", "create_app", "main"]
