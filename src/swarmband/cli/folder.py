"""The run folder ``swarmband run`` and ``swarmband swarm`` write: checked before any work,
written beside ``--out`` and moved there whole, dropped when the command fails."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from swarmband.cli.errors import InputError

if TYPE_CHECKING:
    from swarmband.io import StagedFolder
    from swarmband.workflow import Prepared


def run_folder(out: str, *, force: bool) -> Path:
    """``--out`` as a path, refused before any work (no simulation for a folder refused)."""
    from swarmband.io import check_out

    if not out.strip():  # Path("") would be the current folder
        raise InputError("must not be empty: name the run folder to write", source="--out")
    out_path = Path(out)
    check_out(out_path, force=force)
    return out_path


@contextmanager
def staged(plan: Prepared, out: Path, *, force: bool) -> Iterator[StagedFolder]:
    """The staged folder of ``out``, once the disk is known to hold the run; discarded when
    the block raises (anything, Ctrl-C included), so that ``out`` stays as it was."""
    from swarmband.io import StagedFolder
    from swarmband.sim.resources import check_disk

    stage = StagedFolder(out, force=force)
    try:
        try:
            check_disk(plan.spec, stage.path.parent)
        except ValueError as e:
            raise InputError(str(e), source=plan.loaded.source, key="sim") from None
        yield stage
    except BaseException:
        stage.discard()
        raise
