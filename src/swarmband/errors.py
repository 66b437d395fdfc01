"""The one exception type for a user's mistake, below every layer.

Bad input (a wrong shape, an out-of-range value, a malformed file) raises
:class:`InvalidInput`, a ``ValueError``, with a one-line message naming the argument, key or
file, what it got and what is allowed. The command line turns exactly this type (and
pydantic's validation errors, which report the same kind of mistake) into exit code 2; any
other exception is a bug of swarmband's and exits 1, "internal error", so that a stray
``ValueError`` from deep inside NumPy never passes for the user's fault.
"""

from __future__ import annotations


class InvalidInput(ValueError):
    """Bad input: the message says what was wrong and what is allowed."""


class UnknownName(InvalidInput, KeyError):
    """A name that is not known (a preset, a scenario); also a ``KeyError``."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


__all__ = ["InvalidInput", "UnknownName"]
