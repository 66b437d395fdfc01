"""What the disk says when a write is refused, in the words every command uses.

A read-only mount refuses root too, which permissions do not show, so whether a folder can be
written is tried (a file made and removed there), never read from its mode.
"""

from __future__ import annotations

import errno
import tempfile
from pathlib import Path

#: A write's errors that say the disk is full (or a quota is reached).
NO_SPACE = frozenset({errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)})


def reason(e: OSError) -> str:
    """Why the disk refused a write, in lower case (``no space left on the disk``,
    ``read-only file system``, ``permission denied``, ...)."""
    if e.errno in NO_SPACE:
        return "no space left on the disk"
    return (e.strerror or type(e).__name__).lower()


def unwritable(path: str | Path) -> str | None:
    """Why nothing can be written at ``path``, or None where it can: ``path`` where it is a
    folder that exists, else the nearest existing folder above it (where it will be made)."""
    where = Path(path).absolute()
    while not where.is_dir() and where != where.parent:
        where = where.parent
    try:
        with tempfile.TemporaryFile(prefix=".swarmband-", dir=where):
            pass
    except OSError as e:
        return reason(e)
    return None


__all__ = ["NO_SPACE", "reason", "unwritable"]
