"""The one rule for the modes of what swarmband writes: files ``0666 & ~umask``, folders
``0777 & ~umask``, as any tool that respects the umask.

``open`` and ``mkdir`` follow it by themselves; ``tempfile.mkstemp`` (0600) and
``tempfile.mkdtemp`` (0700) do not, so a file or folder made by them is given the rule's mode
before it is renamed into place.
"""

from __future__ import annotations

import os
from pathlib import Path


def umask() -> int:
    """The process's umask (read from /proc where it can be, without changing it)."""
    try:
        for line in Path("/proc/self/status").read_text(encoding="ascii").splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere the only way to read it is to set it, for a moment
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file: ``0666 & ~umask``."""
    return 0o666 & ~umask()


def folder_mode() -> int:
    """The mode of a new folder: ``0777 & ~umask``."""
    return 0o777 & ~umask()


def as_new_file(fd_or_path: int | str | os.PathLike[str]) -> None:
    """Give a file made by ``mkstemp`` (an fd or a path) the mode of a new file."""
    if isinstance(fd_or_path, int):
        os.fchmod(fd_or_path, file_mode())
    else:
        os.chmod(fd_or_path, file_mode())


def as_new_folder(path: str | os.PathLike[str]) -> None:
    """Give a folder made by ``mkdtemp`` the mode of a new folder."""
    os.chmod(path, folder_mode())
