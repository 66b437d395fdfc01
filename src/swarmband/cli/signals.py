"""SIGINT and SIGTERM for the ``swarmband`` command: one policy from the first line of ``main``.

Ctrl-C (SIGINT) and SIGTERM (``timeout``, a batch scheduler, ``docker stop``) are handled the
same way; the exit code tells them apart (130 = 128 + SIGINT, 143 = 128 + SIGTERM). This
module imports only the standard library, so the handlers are in place before NumPy, Numba
or Matplotlib start importing.

A first signal is only noted (:func:`received`): no exception is raised at an arbitrary
point of the interpreter (inside an import, a finaliser, a library's clean-up), where it
could leave a traceback or be swallowed. The command looks at safe points: after start-up
(:func:`check`), before each step of the simulation (the engine's ``stop``), after each file
of the run folder. Two exceptions raise :class:`Interrupted` (a ``KeyboardInterrupt``) at
once: a second signal, for a user who insists, and any signal inside :func:`raising`, used
around work that can simply be dropped (drawing figures, which ``swarmband plot`` redoes).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

#: The signals handled, and the exit code each ends the command with.
EXIT_CODES: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(KeyboardInterrupt):
    """Raised by a handled signal; ``signum`` is the signal's number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.signum, 130)


_state: dict[str, object] = {"defer": True, "received": None, "reported": False}


def _handler(signum: int, frame: FrameType | None) -> None:
    if _state["defer"] and _state["received"] is None:
        _state["received"] = signum
        return
    _state["received"] = signum
    raise Interrupted(signum)


def install() -> None:
    """Handle SIGINT and SIGTERM from now on. Call it first in ``main``."""
    _state.update(defer=True, received=None, reported=False)
    for s in EXIT_CODES:
        signal.signal(s, _handler)


def received() -> int | None:
    """The number of the first handled signal received since :func:`install`, or None."""
    r = _state["received"]
    return r if isinstance(r, int) else None


def mark_reported() -> None:
    """Say that the interruption has been reported to the user (one line is enough)."""
    _state["reported"] = True


def clear_reported() -> None:
    """Forget an earlier report (a new command begins)."""
    _state["reported"] = False


def reported() -> bool:
    """Whether :func:`mark_reported` was called since :func:`install`."""
    return bool(_state["reported"])


def stopped() -> bool:
    """Whether a signal has been received (the command should stop at its next safe point)."""
    return received() is not None


def exit_code() -> int:
    """The exit code for the signal received (130 when none was, as for Ctrl-C)."""
    r = received()
    return EXIT_CODES.get(r, 130) if r is not None else 130


@contextmanager
def raising() -> Iterator[None]:
    """Inside the block a signal raises :class:`Interrupted`; so does entering it after a
    signal was noted (no signal falls between the safe points and this block)."""
    before = _state["defer"]
    _state["defer"] = False
    try:
        r = received()
        if r is not None:
            raise Interrupted(r)
        yield
    finally:
        _state["defer"] = before


def check() -> None:
    """Raise :class:`Interrupted` if a signal has been received (a safe point)."""
    r = received()
    if r is not None:
        raise Interrupted(r)
