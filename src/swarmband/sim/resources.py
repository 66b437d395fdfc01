"""What a run will need, estimated before it starts: memory for the trajectory, disk for it.

A run that cannot fit is refused before any work (exit 2 on the command line, with what to
change), instead of failing after minutes of simulation, or being killed by the system when
the pages of an over-committed array are touched.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from swarmband.errors import InvalidInput

if TYPE_CHECKING:  # the engine checks a spec before it runs it
    from swarmband.sim.engine import RunSpec

#: Bytes of memory per recorded (step, robot): the recorder's arrays (x, y, heading, speed,
#: active: 33 B) and, at the peak while writing trajectory.parquet, the columns built for it
#: and the encoder's buffers (72 B more, measured for 2e6 rows).
MEMORY_PER_ROW = 110
#: Bytes on disk per recorded (step, robot) in trajectory.parquet (Snappy-compressed floats
#: barely shrink: 33 B measured for 2e6 rows; with a margin).
DISK_PER_ROW = 45
#: Memory of the run itself per robot (state, neighbour search, field terms): generous.
MEMORY_PER_ROBOT = 4096
#: Only this share of the available memory is planned for: the interpreter, the libraries
#: and the metrics need the rest.
MEMORY_SHARE = 0.8

_GIB = 1024.0**3


def _gib(n: float) -> str:
    return f"{n / _GIB:.3g} GiB" if n >= 0.1 * _GIB else f"{n / 1024.0**2:.3g} MiB"


@dataclass(frozen=True)
class Needs:
    """A run's estimated needs, in bytes."""

    rows: int  # recorded (step, robot) rows
    memory: int
    disk: int


def estimate(spec: RunSpec) -> Needs:
    """The memory and disk a run needs for its trajectory (and, roughly, its state)."""
    rows = spec.recorded_steps * spec.swarm.n
    return Needs(
        rows=rows,
        memory=rows * MEMORY_PER_ROW + spec.swarm.n * MEMORY_PER_ROBOT,
        disk=rows * DISK_PER_ROW,
    )


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), else the
    physical memory, or None where neither can be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _advice(spec: RunSpec) -> str:
    return (
        f"raise sim.record_every (now {spec.record_every}), shorten sim.duration or use fewer "
        "robots; sim.record_every = 0 keeps only the final step"
    )


def check_memory(spec: RunSpec, available: int | None = None) -> None:
    """Refuse a run whose trajectory would not fit in memory.

    Raises:
        ValueError: naming what it would take, what there is, and what to change.
    """
    avail = available_memory() if available is None else available
    if avail is None:
        return
    need = estimate(spec)
    if need.memory > MEMORY_SHARE * avail:
        raise InvalidInput(
            f"the run would need about {_gib(need.memory)} of memory ({spec.recorded_steps:,} "
            f"recorded steps x {spec.swarm.n:,} robots), {_gib(avail)} is available: "
            + _advice(spec)
        )


def check_disk(spec: RunSpec, folder: Path, free: int | None = None) -> None:
    """Refuse a run whose trajectory would not fit on the disk that holds ``folder``.

    Raises:
        ValueError: naming what it would take, what is free, and what to change.
    """
    if free is None:
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            return
    need = estimate(spec)
    if need.disk > free:
        raise InvalidInput(
            f"trajectory.parquet would take about {_gib(need.disk)} on disk, {_gib(free)} is "
            f"free in {folder}: " + _advice(spec)
        )
