"""Layer 5: run folders (scenario.toml, trajectory.parquet, formation.parquet, metrics.json),
written whole or not at all (:class:`StagedFolder`)."""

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
    "METRICS_FILE",
    "SCENARIO_FILE",
    "TRAJECTORY_FILE",
    "RunFolderError",
    "StagedFolder",
    "check_out",
    "read_metrics",
    "read_run",
    "write_data",
    "write_metrics",
    "write_run",
]
