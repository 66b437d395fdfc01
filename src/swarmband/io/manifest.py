"""What swarmband wrote into a run folder, so that ``--force`` deletes that and nothing else.

A run folder holds ``.swarmband-manifest.json``: every file swarmband wrote there (its path
relative to the folder, ``/``-separated, and its size) and every folder it made. It is
written when the folder is committed (:class:`swarmband.io.StagedFolder`), and brought up to
date by the commands that add to a folder later (``swarmband plot``'s figures, ``swarmband
export``'s ``run.mcap``: :func:`record`).

:func:`owned_files` is what ``--force`` may delete: every file of the folder, looked for
recursively, must be listed with its size; the first that is not (a user's figure, a file
changed since, a link) is named and nothing is deleted. A folder without a manifest (written
before there was one) is a run folder only if it holds the four data files and nothing but
the names swarmband writes (:data:`LEGACY_FILES`, the figures' names under ``figures/``).
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, ValidationError

from swarmband.io.modes import as_new_file
from swarmband.io.runfolder import DATA_FILES, FIGURES, INCOMPLETE_FILE, RunFolderError

MANIFEST_FILE = ".swarmband-manifest.json"

#: The top-level files a run folder written without a manifest may hold (``swarmband swarm``
#: adds runtime.json and run.mcap, ``swarmband export`` run.mcap).
LEGACY_FILES = frozenset({*DATA_FILES, "run.mcap", "runtime.json", INCOMPLETE_FILE})
#: The figures such a folder may hold (swarmband.plot.FILES, and one field per surface).
_LEGACY_FIGURE = re.compile(
    r"(snapshots|parameters|distances|paths3d|field(-surface-\d+)?)\.png|animation\.gif"
)


class Manifest(BaseModel):
    """``.swarmband-manifest.json``: the files (relative path: size in bytes) and folders
    swarmband wrote into a run folder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["swarmband run folder"] = "swarmband run folder"
    files: dict[str, int]
    folders: list[str]


def _entries(folder: Path) -> Iterator[tuple[str, os.stat_result]]:
    """Every entry under ``folder`` but the manifest, depth first in name order: (relative
    ``/``-separated path, its lstat). Links are entries, never followed."""

    def walk(d: Path, prefix: str) -> Iterator[tuple[str, os.stat_result]]:
        for name in sorted(os.listdir(d)):
            rel = f"{prefix}{name}"
            if rel == MANIFEST_FILE:
                continue
            st = os.lstat(d / name)
            yield rel, st
            if stat.S_ISDIR(st.st_mode):
                yield from walk(d / name, f"{rel}/")

    return walk(folder, "")


def _write(folder: Path, manifest: Manifest) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f"{MANIFEST_FILE}.", dir=folder)
    try:
        as_new_file(fd)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(manifest.model_dump_json(indent=1) + "\n")
        os.replace(tmp, folder / MANIFEST_FILE)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_manifest(folder: str | Path) -> Path:
    """List every file and folder under ``folder`` (all written by swarmband) in its
    manifest."""
    d = Path(folder)
    files: dict[str, int] = {}
    folders: list[str] = []
    for rel, st in _entries(d):
        if stat.S_ISDIR(st.st_mode):
            folders.append(rel)
        elif stat.S_ISREG(st.st_mode) and rel != INCOMPLETE_FILE:
            files[rel] = st.st_size
    _write(d, Manifest(files=files, folders=folders))
    return d / MANIFEST_FILE


def read_manifest(folder: str | Path) -> Manifest | None:
    """The folder's manifest, or None when it has none.

    Raises:
        RunFolderError: the manifest is unreadable or malformed.
    """
    p = Path(folder) / MANIFEST_FILE
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as e:
        raise RunFolderError(f"{p}: cannot read it ({type(e).__name__})") from None
    try:
        return Manifest.model_validate_json(text)
    except ValidationError:
        raise RunFolderError(f"{p}: malformed swarmband manifest") from None


def record(folder: str | Path, paths: Iterable[str | Path]) -> None:
    """Add files swarmband has just written inside the run folder ``folder`` to its manifest
    (with their sizes now). A folder without a manifest is left as it is; paths outside
    ``folder`` are ignored."""
    d = Path(folder)
    manifest = read_manifest(d)
    if manifest is None:
        return
    files, folders = dict(manifest.files), list(manifest.folders)
    root = d.resolve()
    for p in paths:
        try:
            rel = Path(p).resolve().relative_to(root)
        except ValueError:
            continue
        files[rel.as_posix()] = (d / rel).stat().st_size
        for parent in reversed(rel.parents[:-1]):  # the folders it is in, outermost first
            if parent.as_posix() not in folders:
                folders.append(parent.as_posix())
    _write(d, Manifest(files=files, folders=folders))


def _foreign(folder: Path, rel: str, why: str) -> RunFolderError:
    return RunFolderError(
        f"{folder}: --force replaces only what swarmband wrote, and {folder / rel} {why}; "
        "move it away, or choose another --out"
    )


def owned_files(folder: str | Path) -> list[str]:
    """The files of the run folder that swarmband wrote (relative paths), which ``--force``
    may delete: every file in it, recursively.

    Raises:
        RunFolderError: the folder holds anything else (named: the first found), or is not a
            run folder at all.
    """
    d = Path(folder)
    manifest = read_manifest(d)
    if manifest is None:
        return _legacy_files(d)
    owned: list[str] = []
    strange: list[str] = []  # folders it did not make: named if they hold no file
    for rel, st in _entries(d):
        if stat.S_ISDIR(st.st_mode):
            if rel not in manifest.folders:
                strange.append(rel)
        elif not stat.S_ISREG(st.st_mode) or rel not in manifest.files:
            raise _foreign(d, rel, "is not a file swarmband wrote")
        elif st.st_size != manifest.files[rel]:
            raise _foreign(d, rel, "has changed since swarmband wrote it")
        else:
            owned.append(rel)
    if strange:
        raise _foreign(d, strange[0], "is a folder swarmband did not make")
    return owned


def _legacy_files(d: Path) -> list[str]:
    """A folder without a manifest: its files, if they are the names swarmband writes."""
    entries = list(_entries(d))
    missing = [f for f in DATA_FILES if not (d / f).is_file() or (d / f).is_symlink()]
    if missing:
        files = [rel for rel, st in entries if not stat.S_ISDIR(st.st_mode)]
        first = files[0] if files else entries[0][0] if entries else ""
        raise RunFolderError(
            f"{d}: is not a swarmband run folder (no {missing[0]}, and it holds {d / first}); "
            "--force replaces only run folders"
        )
    owned: list[str] = []
    strange: list[str] = []
    for rel, st in entries:
        top, _, rest = rel.partition("/")
        if stat.S_ISDIR(st.st_mode):
            if rel != FIGURES:
                strange.append(rel)
            continue
        ours = stat.S_ISREG(st.st_mode) and (
            (not rest and top in LEGACY_FILES)
            or (top == FIGURES and "/" not in rest and _LEGACY_FIGURE.fullmatch(rest))
        )
        if not ours:
            raise _foreign(d, rel, "is not a file swarmband writes")
        owned.append(rel)
    if strange:
        raise _foreign(d, strange[0], "is a folder swarmband does not make")
    return owned


def remove_owned(folder: str | Path) -> bool:
    """Delete what swarmband wrote in ``folder`` (:func:`owned_files`), its manifest, and the
    folders left empty. Returns whether ``folder`` itself is gone: anything else found there
    is kept, and so is the folder.

    Raises:
        RunFolderError: the folder holds something swarmband did not write (nothing is
            deleted).
    """
    d = Path(folder)
    files = owned_files(d)
    folders = sorted({str(Path(f).parent) for f in files} | _made(d), key=len, reverse=True)
    for f in files:
        (d / f).unlink(missing_ok=True)
    (d / MANIFEST_FILE).unlink(missing_ok=True)
    for sub in folders:
        if sub != ".":
            with contextlib.suppress(OSError):  # not empty: something else is there
                (d / sub).rmdir()
    try:
        d.rmdir()
    except OSError:
        return False
    return True


def _made(d: Path) -> set[str]:
    manifest = read_manifest(d)
    return set(manifest.folders) if manifest is not None else {FIGURES}
