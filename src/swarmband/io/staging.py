"""A run folder is written beside its place and moved there whole, so it is never half-written.

``swarmband run ... --out DIR`` writes into a new sibling ``DIR.incomplete-XXXXXX`` that holds
an ``INCOMPLETE`` marker until every file is in; then the marker goes, the folder's manifest
(:mod:`swarmband.io.manifest`) is written and the sibling is renamed to ``DIR`` (one
``rename``, atomic on POSIX). A crash, SIGKILL or full disk therefore leaves ``DIR`` as it
was (absent, or the previous run with ``force``) and at most a sibling that says it is
incomplete; :func:`swarmband.io.read_run` refuses such a folder.

One run at a time writes ``DIR``: the staging folder is made under the lock ``DIR.lock``
(:mod:`swarmband.io.lock`), held until it is committed or discarded, and a second run is
refused at once. Should ``DIR`` be taken all the same when the run is committed (by another
program), the finished run is kept where it was written and the error names that folder.

``DIR`` is checked before the simulation starts: not a file, not a non-empty folder unless
``force``, and then only a folder holding nothing but what swarmband wrote (so that
``--force`` never deletes a user's file), and its parent writable (the staging folder is
created there at once).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from pathlib import Path

from swarmband.io import disk
from swarmband.io.lock import FolderLock
from swarmband.io.manifest import owned_files, remove_owned, write_manifest
from swarmband.io.modes import as_new_folder
from swarmband.io.runfolder import INCOMPLETE_FILE, RunFolderError

_MARKER_TEXT = (
    "This run folder is incomplete: the process writing it stopped before it had finished "
    "(killed, or the disk filled up). Its files may be partial; run the scenario again.\n"
)
# what os.replace of a folder says when its target has appeared meanwhile
_TAKEN = (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR)


def _cannot_write(out: Path, e: OSError) -> RunFolderError:
    return RunFolderError(f"{out}: cannot write there ({disk.reason(e)})")


def check_out(out: Path, *, force: bool = False) -> None:
    """Whether ``out`` may be written as a run folder.

    Raises:
        RunFolderError: it is a file, a non-empty folder (without ``force``), a folder that
            holds anything swarmband did not write (with ``force``: the first such file is
            named), or the empty path.
    """
    if str(out) in ("", "."):
        raise RunFolderError(
            f"--out {str(out)!r}: must name a new folder (the current folder is not one)"
        )
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise RunFolderError(f"{out}: exists and is not a folder; choose another --out")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise RunFolderError(
                f"{out}: exists and is not empty; choose another --out, or add --force to "
                "replace that run folder"
            )
        owned_files(out)


class StagedFolder:
    """A run folder being written: :attr:`path` to write into, :meth:`commit` to put it in
    place, :meth:`discard` to drop it. It holds ``out``'s lock from its creation until then.

    Args:
        out: where the run folder goes.
        force: replace an existing run folder at ``out`` (see :func:`check_out`).

    Raises:
        RunFolderError: ``out`` may not be written (see :func:`check_out`), another run is
            writing it, or its parent cannot be created or written to.
    """

    def __init__(self, out: str | Path, *, force: bool = False) -> None:
        self.out = Path(out)
        self.force = force
        self._kept = False
        check_out(self.out, force=force)
        parent = self.out.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self._lock = FolderLock(self.out)
        except OSError as e:
            raise _cannot_write(self.out, e) from None
        try:
            check_out(self.out, force=force)  # again, now that no other run can write it
            self.path = Path(tempfile.mkdtemp(prefix=f"{self.out.name}.incomplete-", dir=parent))
            as_new_folder(self.path)
            self._lock.record(self.path)
            (self.path / INCOMPLETE_FILE).write_text(_MARKER_TEXT, encoding="utf-8")
        except OSError as e:
            self._release()
            raise _cannot_write(self.out, e) from None
        except BaseException:
            self._release()
            raise

    def commit(self) -> Path:
        """Move the finished folder to ``out`` (replacing the run folder there with
        ``force``) and return ``out``.

        Raises:
            RunFolderError: ``out`` was taken meanwhile; the finished run is kept where it was
                written (:attr:`path`, which the message names) and :meth:`discard` keeps it.
        """
        try:
            (self.path / INCOMPLETE_FILE).unlink()
            write_manifest(self.path)
            old = self._place()
        finally:
            self._lock.release()
        if old is not None:
            with contextlib.suppress(RunFolderError):
                remove_owned(old)  # only what the old run wrote: anything else stays there
        return self.out

    def _place(self) -> Path | None:
        """Rename the staging folder to ``out``; the previous run folder, moved aside, or
        None."""
        old: Path | None = None
        try:
            check_out(self.out, force=self.force)  # something may have appeared meanwhile
            if self.out.is_dir():
                if not any(self.out.iterdir()):
                    self.out.rmdir()
                elif not self.force:  # it appeared after the check
                    raise RunFolderError(f"{self.out}: appeared while the run was written")
                else:
                    old = Path(tempfile.mkdtemp(prefix=f"{self.out.name}.old-",
                                                dir=self.path.parent))  # fmt: skip
                    os.replace(self.out, old)
                    self._still_ours(old)
            os.replace(self.path, self.out)
        except RunFolderError as e:
            raise self._keep(str(e)) from None
        except OSError as e:
            if e.errno not in _TAKEN:
                raise
            if old is not None:  # put the previous run back where it was, if it can be
                try:
                    os.replace(old, self.out)
                except OSError:
                    raise self._keep(f"{self.out}: was taken meanwhile (the previous run "
                                     f"folder is at {old})") from None  # fmt: skip
            raise self._keep(f"{self.out}: was taken meanwhile") from None
        return old

    def _still_ours(self, old: Path) -> None:
        """The previous run folder, moved aside, holds only what swarmband wrote (checked
        again: a file may have been added after the first check); else it goes back."""
        try:
            owned_files(old)
        except RunFolderError:
            try:
                os.replace(old, self.out)
            except OSError:
                raise RunFolderError(
                    f"{self.out}: changed while the run was written (it is at {old} now)"
                ) from None
            raise RunFolderError(
                f"{self.out}: changed while the run was written (a file swarmband did not "
                "write is there now)"
            ) from None

    def _keep(self, why: str) -> RunFolderError:
        self._kept = True
        return RunFolderError(f"{why}; the run was written to {self.path} instead")

    def discard(self) -> None:
        """Remove the folder being written (nothing of it is kept), unless :meth:`commit`
        kept it because ``out`` was taken."""
        if not self._kept:
            shutil.rmtree(self.path, ignore_errors=True)
        self._release()

    def _release(self) -> None:
        self._lock.release()
