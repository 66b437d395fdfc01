"""Layer 5: run folders (scenario.toml, trajectory.parquet, formation.parquet, metrics.json)."""

from swarmband.io.runfolder import (
    FIGURES,
    FORMATION_FILE,
    METRICS_FILE,
    SCENARIO_FILE,
    TRAJECTORY_FILE,
    RunFolderError,
    read_metrics,
    read_run,
    write_run,
)

__all__ = [
    "FIGURES",
    "FORMATION_FILE",
    "METRICS_FILE",
    "SCENARIO_FILE",
    "TRAJECTORY_FILE",
    "RunFolderError",
    "read_metrics",
    "read_run",
    "write_run",
]
