"""A run folder is written beside its place and moved there whole, so it is never half-written.

``swarmband run ... --out DIR`` writes into a new sibling ``DIR.incomplete-XXXXXX`` that holds
an ``INCOMPLETE`` marker until every file is in; then the marker goes and the sibling is
renamed to ``DIR`` (one ``rename``, atomic on POSIX). A crash, SIGKILL or full disk therefore
leaves ``DIR`` as it was (absent, or the previous run with ``--force``) and at most a sibling
that says it is incomplete; :func:`swarmband.io.read_run` refuses such a folder.

``DIR`` is checked before the simulation starts: not a file, not a non-empty folder unless
``force`` (and then only a run folder, so that ``--force`` never deletes a user's other
files), and its parent writable (the staging folder is created there at once).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from swarmband.io.runfolder import (
    FIGURES,
    FORMATION_FILE,
    INCOMPLETE_FILE,
    METRICS_FILE,
    SCENARIO_FILE,
    TRAJECTORY_FILE,
    RunFolderError,
)

#: What a run folder may hold, so that ``--force`` may replace it.
RUN_FOLDER_ENTRIES = frozenset(
    {SCENARIO_FILE, TRAJECTORY_FILE, FORMATION_FILE, METRICS_FILE, FIGURES, INCOMPLETE_FILE}
)

_MARKER_TEXT = (
    "This run folder is incomplete: the process writing it stopped before it had finished "
    "(killed, or the disk filled up). Its files may be partial; run the scenario again.\n"
)


def _is_run_folder(path: Path) -> bool:
    names = {p.name for p in path.iterdir()}
    return bool(names) and names <= RUN_FOLDER_ENTRIES and METRICS_FILE in names


def check_out(out: Path, *, force: bool = False) -> None:
    """Whether ``out`` may be written as a run folder.

    Raises:
        RunFolderError: it is a file, a non-empty folder (without ``force``), a folder that
            is not a run folder (with ``force``), or the empty path.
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
        if not _is_run_folder(out):
            raise RunFolderError(
                f"{out}: is not a swarmband run folder (it holds other files); --force "
                "replaces only run folders"
            )


class StagedFolder:
    """A run folder being written: :attr:`path` to write into, :meth:`commit` to put it in
    place, :meth:`discard` to drop it.

    Args:
        out: where the run folder goes.
        force: replace an existing run folder at ``out`` (see :func:`check_out`).

    Raises:
        RunFolderError: ``out`` may not be written (see :func:`check_out`), or its parent
            cannot be created or written to.
    """

    def __init__(self, out: str | Path, *, force: bool = False) -> None:
        self.out = Path(out)
        self.force = force
        check_out(self.out, force=force)
        parent = self.out.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.path = Path(tempfile.mkdtemp(prefix=f"{self.out.name}.incomplete-", dir=parent))
        except OSError as e:
            reason = (e.strerror or type(e).__name__).lower()
            raise RunFolderError(f"{self.out}: cannot write there ({reason})") from None
        (self.path / INCOMPLETE_FILE).write_text(_MARKER_TEXT, encoding="utf-8")

    def commit(self) -> Path:
        """Move the finished folder to ``out`` (replacing the run folder there with
        ``force``) and return ``out``."""
        (self.path / INCOMPLETE_FILE).unlink()
        try:
            check_out(self.out, force=self.force)  # something may have appeared there meanwhile
        except RunFolderError as e:
            raise RunFolderError(f"{e}; the run was written to {self.path} instead") from None
        old: Path | None = None
        if self.out.is_dir():
            if any(self.out.iterdir()):
                old = Path(tempfile.mkdtemp(prefix=f"{self.out.name}.old-", dir=self.path.parent))
                os.replace(self.out, old)
            else:
                self.out.rmdir()
        os.replace(self.path, self.out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.out

    def discard(self) -> None:
        """Remove the folder being written (nothing of it is kept)."""
        shutil.rmtree(self.path, ignore_errors=True)
