"""How the ``swarmband`` command reports failures: one mechanism for every command.

Exit codes:

- 0: success.
- 2: bad input. One line on stderr,
  ``swarmband: error: <file or name>: <key path>: <what is wrong and what is allowed>``
  (the parts that are not known are left out), never a traceback.
- 1: an internal error (a bug). One line on stderr naming the exception; the traceback too
  when the environment variable ``SWARMBAND_DEBUG`` is set to a non-empty value other than
  ``0``.
- 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM (see :mod:`swarmband.cli.signals`).

What counts as bad input: :class:`InputError`, the library's
:class:`swarmband.errors.InvalidInput` (its messages name the parameter, its value and the
allowed range; scenario, run-folder and GPX errors are of that type), pydantic's
``ValidationError``, missing files and Click's usage errors (an unknown option, a value of
the wrong type, a missing argument). Nothing else: a stray ``ValueError`` or ``KeyError``
is a bug, exit 1.

Commands do not catch any of these themselves: they raise, and :func:`run_guarded`, which the
app's group calls around every command, reports. Code that reads user input wraps it in
:func:`user_input` so that the message names the file or name it came from.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, NoReturn

import typer
from pydantic import ValidationError

from swarmband.cli import signals
from swarmband.errors import InvalidInput
from swarmband.scenarios import ScenarioError
from swarmband.scenarios.errors import OVERRIDE, overrides_named

PROG = "swarmband"
DEBUG_ENV = "SWARMBAND_DEBUG"

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_INPUT = 2
EXIT_INTERRUPTED = 130


_Types = tuple[type[BaseException], ...]


def _framework_types() -> tuple[_Types, _Types, _Types]:
    """Typer's (and, for older Typer, Click's) exit, abort and error exception classes.

    Recent Typer vendors Click, so its exceptions are not ``click``'s; older Typer raises
    ``click``'s own. Both are recognised.
    """
    exits: list[type[BaseException]] = [typer.Exit]
    aborts: list[type[BaseException]] = [typer.Abort]
    cli_errors: list[type[BaseException]] = []
    typer_exception = getattr(typer, "TyperException", None)
    if isinstance(typer_exception, type) and issubclass(typer_exception, BaseException):
        cli_errors.append(typer_exception)
    try:
        import click
    except ImportError:  # pragma: no cover - Click is optional with recent Typer
        pass
    else:
        exits.append(click.exceptions.Exit)
        aborts.append(click.exceptions.Abort)
        cli_errors.append(click.ClickException)
    return tuple(exits), tuple(aborts), tuple(cli_errors)


_EXITS, _ABORTS, _CLI_ERRORS = _framework_types()
_INTERRUPTS: _Types = (*_ABORTS, KeyboardInterrupt, EOFError)
_FILE_ERRORS: _Types = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)


def _is_usage_error(exc: BaseException) -> bool:
    """A command-line usage error: bad option, bad value type, missing argument (exit 2)."""
    return isinstance(exc, _CLI_ERRORS) and getattr(exc, "exit_code", None) == EXIT_INPUT


def _cli_message(exc: BaseException) -> str:
    fmt = getattr(exc, "format_message", None)
    return _one_line(fmt() if callable(fmt) else str(exc))


class InputError(Exception):
    """Bad input to a command: exit code 2 and one line on stderr.

    Args:
        what: what is wrong and what is allowed.
        source: the file or name the input came from, if known.
        key: the key path inside it (``formation.dR_in``, ``--n-robots``), if known.
    """

    def __init__(self, what: str, *, source: str | None = None, key: str | None = None) -> None:
        super().__init__(what)
        self.what = what
        self.source = source
        self.key = key

    def line(self) -> str:
        """The one line written to stderr."""
        parts = [p for p in (self.source, self.key, self.what) if p]
        return f"{PROG}: error: " + ": ".join(parts)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _from_validation(exc: ValidationError, source: str | None) -> InputError:
    errors = exc.errors(include_url=False)
    if not errors:  # pragma: no cover - pydantic always reports at least one
        return InputError(_one_line(str(exc)), source=source)
    first = errors[0]
    key = ".".join(str(part) for part in first.get("loc", ())) or None
    msg = str(first.get("msg", ""))
    msg = msg.removeprefix("Value error, ")
    if "input" in first and first.get("type") not in ("value_error", "assertion_error"):
        msg = f"{msg} (got {first['input']!r})"
    if len(errors) > 1:
        msg = f"{msg} (and {len(errors) - 1} more)"
    return InputError(_one_line(msg), source=source, key=key)


def to_input_error(exc: BaseException, source: str | None = None) -> InputError | None:
    """The :class:`InputError` that ``exc`` stands for, or None when it is not bad input.

    Args:
        exc: any exception.
        source: the file or name to blame when ``exc`` does not say.
    """
    if isinstance(exc, InputError):
        if exc.source is None and source is not None:
            exc.source = source
        return exc
    if isinstance(exc, ValidationError):
        return _from_validation(exc, source)
    if isinstance(exc, ScenarioError):  # already names its file and key path
        return InputError(_one_line(exc.message), source=exc.source, key=exc.key or None)
    if _is_usage_error(exc):
        ctx = getattr(exc, "ctx", None)
        path = getattr(ctx, "command_path", None)
        hint = f" (see '{path} --help')" if path else ""
        return InputError(_cli_message(exc).rstrip(".") + hint, source=source)
    if isinstance(exc, OSError) and isinstance(exc, _FILE_ERRORS):
        name = exc.filename if exc.filename is not None else source
        reason = exc.strerror or type(exc).__name__
        return InputError(_one_line(reason).lower(), source=str(name) if name is not None else None)
    if isinstance(exc, InvalidInput):  # the library's own type for a user's mistake
        return InputError(_one_line(str(exc)), source=source)
    return None  # any other ValueError or KeyError is a bug of ours: exit 1


@contextmanager
def user_input(source: str | None) -> Iterator[None]:
    """Blame ``source`` (a file path or a name) for bad input raised inside the block.

    Exceptions that are bad input (see :func:`to_input_error`) leave the block as an
    :class:`InputError` naming ``source``; any other exception passes unchanged.
    """
    try:
        yield
    except Exception as exc:
        err = to_input_error(exc, source)
        if err is None:
            raise
        if err is exc:
            raise
        raise err from exc


def _debug() -> bool:
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def report(exc: BaseException) -> int:
    """Write the one-line report of ``exc`` to stderr and return its exit code."""
    err = to_input_error(exc)
    if err is not None:
        if _debug():
            traceback.print_exception(exc, file=sys.stderr)
        print(err.line(), file=sys.stderr)
        return EXIT_INPUT
    if _debug():
        traceback.print_exception(exc, file=sys.stderr)
        hint = ""
    else:
        hint = f" (set {DEBUG_ENV}=1 for the traceback)"
    print(
        f"{PROG}: internal error: {type(exc).__name__}: {_one_line(str(exc))}{hint}",
        file=sys.stderr,
    )
    return EXIT_INTERNAL


def end_interrupted(kept: str | None = None) -> NoReturn:
    """End a command that a signal stopped, with the signal's exit code (130, 143): one line
    on stderr, ``interrupted: <kept>`` (what it kept, and where), or none where the command's
    own output says what it did (``kept`` None)."""
    if kept is not None:
        typer.echo(f"{PROG}: interrupted: {kept}", err=True)
    signals.mark_reported()
    raise typer.Exit(signals.exit_code())


def _interrupted_code(rv: Any) -> Any:
    """Typer turns Ctrl-C inside a command into a silent exit code 130 (for SIGTERM too):
    report an interruption in one line, once, with the signal's own exit code."""
    if rv != EXIT_INTERRUPTED and signals.received() is None:
        return rv
    if not signals.reported():
        print(f"{PROG}: interrupted", file=sys.stderr)
        signals.mark_reported()
    return signals.exit_code() if signals.received() is not None else EXIT_INTERRUPTED


def run_guarded(call: Callable[[], Any]) -> int:
    """Run the command line (Click in non-standalone mode) and turn its outcome into an exit code.

    Args:
        call: runs the parsing and the command; returns what Click's ``main`` returns with
            ``standalone_mode=False`` (an exit code after ``--help`` or ``ctx.exit``).
    """
    signals.clear_reported()
    try:
        with overrides_named(OVERRIDE):  # the overrides are --set's here, not overrides='s
            rv = _interrupted_code(call())
    except _EXITS as exc:
        return int(_interrupted_code(int(getattr(exc, "exit_code", EXIT_OK))))
    except _INTERRUPTS:
        return int(_interrupted_code(EXIT_INTERRUPTED))
    except _CLI_ERRORS as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":
            # Typer has already printed the help while building this error; Click has not.
            if _cli_message(exc):
                print(str(exc).rstrip(), file=sys.stderr)
            return EXIT_INPUT
        err = to_input_error(exc)
        if err is None:  # a framework error that is not a usage error (e.g. a file error)
            err = InputError(_cli_message(exc))
        print(err.line(), file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:
        # The reader of our output went away (``swarmband list | head``): exit 1 as Click
        # does, without a traceback.
        try:
            sys.stdout = open(os.devnull, "w")  # silence the interpreter's final flush
        except OSError:  # pragma: no cover
            pass
        return EXIT_INTERNAL
    except Exception as exc:
        return report(exc)
    if isinstance(rv, int) and not isinstance(rv, bool):
        return rv
    return EXIT_OK
