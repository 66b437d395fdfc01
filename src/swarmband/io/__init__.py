"""Layer 6: run folders (scenario.toml, trajectory.parquet, formation.parquet, metrics.json),
written whole or not at all (:class:`StagedFolder`), one run at a time, with the manifest
of what swarmband wrote there (what ``--force`` may replace)."""

from swarmband.io.lock import FolderBusy
from swarmband.io.manifest import MANIFEST_FILE, owned_files, record
from swarmband.io.runfolder import (
    FIGURES,
    FORMATION_FILE,
    INCOMPLETE_FILE,
    METRICS_FILE,
    SCENARIO_FILE,
    TRAJECTORY_FILE,
    RunFolderError,
    read_metrics,
    read_run,
    write_data,
    write_metrics,
    write_run,
)
from swarmband.io.staging import StagedFolder, check_out

__all__ = [
    "FIGURES",
    "FORMATION_FILE",
    "INCOMPLETE_FILE",
    "MANIFEST_FILE",
    "METRICS_FILE",
    "SCENARIO_FILE",
    "TRAJECTORY_FILE",
    "FolderBusy",
    "RunFolderError",
    "StagedFolder",
    "check_out",
    "owned_files",
    "read_metrics",
    "read_run",
    "record",
    "write_data",
    "write_metrics",
    "write_run",
]
