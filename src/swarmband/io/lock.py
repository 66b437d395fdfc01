"""One writer per run folder: ``DIR.lock``, a sibling of ``DIR`` held with ``flock`` while a
run writes ``DIR`` (from the staging folder's creation to its commit or discard).

A second run into the same ``DIR`` is refused at once, with one line naming the run that
holds it (its pid and staging folder, which the lock file records). The kernel releases a
``flock`` when its holder dies, so a run that was killed never blocks the next one: its lock
file is left behind, and the next run takes it over. The holder removes the file when it is
done; a run that opened the file just before it was removed finds that the path no longer
names the file it locked, and opens it again.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from pathlib import Path
from typing import Any

from swarmband.errors import InvalidInput
from swarmband.io.modes import file_mode

LOCK_SUFFIX = ".lock"
_KIND = "swarmband run folder lock"
_TRIES = 100  # bounded: each retry means another run removed the file in between


class FolderBusy(InvalidInput):
    """Another run is writing the folder."""


def lock_path(out: Path) -> Path:
    """The lock file of the run folder ``out``: ``DIR.lock`` beside it."""
    return out.absolute().parent / f"{out.name}{LOCK_SUFFIX}"


def _read(fd: int) -> dict[str, Any] | None:
    """The lock file's record; ``{}`` when empty, None when it is not a swarmband lock."""
    try:
        raw = os.pread(fd, 65536, 0)
    except OSError:
        return {}
    if not raw.strip():
        return {}
    try:
        doc = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return None
    return doc if isinstance(doc, dict) and doc.get("kind") == _KIND else None


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    return True


class FolderLock:
    """The lock of one run folder, taken at once or refused (:class:`FolderBusy`).

    Args:
        out: the run folder to be written.

    Raises:
        FolderBusy: another run holds it (the message names its pid and staging folder).
        InvalidInput: ``DIR.lock`` exists and is not a swarmband lock file.
        OSError: the lock file cannot be created (a read-only or full parent).
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.path = lock_path(out)
        self._fd: int | None = None
        for _ in range(_TRIES):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, file_mode())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                record = _read(fd)
                os.close(fd)
                raise FolderBusy(self._busy(record)) from None
            except BaseException:
                os.close(fd)
                raise
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path, follow_symlinks=False))
            except FileNotFoundError:
                same = False
            if same:
                if _read(fd) is None:  # a file of the user's that happens to have this name
                    os.close(fd)
                    raise InvalidInput(
                        f"{self.path}: exists and is not a swarmband lock file; move it away "
                        "or choose another --out"
                    )
                self._fd = fd
                self.record(None)
                return
            os.close(fd)  # the holder removed it between our open and our lock: again
        raise FolderBusy(f"{self.out}: other runs keep taking its lock {self.path}; try again")

    def _busy(self, record: dict[str, Any] | None) -> str:
        record = record or {}
        pid, staging = record.get("pid"), record.get("staging")
        if _alive(pid):
            where = f", into {staging}" if staging else ""
            who = f"another swarmband run (pid {pid}) is writing it{where}"
        else:  # just taken, not yet recorded
            who = f"another swarmband run is writing it (lock {self.path})"
        return f"{self.out}: {who}; wait for it to end, or choose another --out"

    def record(self, staging: Path | None) -> None:
        """Write who holds the lock (this pid, and its staging folder once there is one)."""
        if self._fd is None:
            return
        doc = {"kind": _KIND, "pid": os.getpid(), "staging": str(staging) if staging else None}
        data = (json.dumps(doc) + "\n").encode()
        with contextlib.suppress(OSError):  # only the message of a refused run needs it
            os.ftruncate(self._fd, 0)
            os.pwrite(self._fd, data, 0)

    def release(self) -> None:
        """Remove the lock file (if it is still ours) and release the lock."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            with contextlib.suppress(OSError):
                if os.path.samestat(os.fstat(fd), os.stat(self.path, follow_symlinks=False)):
                    os.unlink(self.path)
        finally:
            os.close(fd)
