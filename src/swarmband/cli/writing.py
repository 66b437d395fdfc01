"""What a command that writes files says when the disk refuses: one line, exit 2, as for any
other bad input (a read-only folder, a full disk, a quota)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from swarmband.cli.errors import InputError


@contextmanager
def writing(target: Path, *, no_space: str) -> Iterator[None]:
    """Report an ``OSError`` raised in the block as one line naming ``target``.

    Args:
        target: the file or folder being written.
        no_space: what to say when the disk is full (what was kept, what to do).
    """
    try:
        yield
    except OSError as e:
        from swarmband.io import disk  # PyArrow with it: only once something failed to write

        if e.errno in disk.NO_SPACE:
            raise InputError(f"no space left on the disk: {no_space}", source=str(target)) from None
        raise InputError(f"cannot write there ({disk.reason(e)})", source=str(target)) from None
