"""What each robot steers to in one step: the formation terms the engine hands its backend."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.fields import FieldParams
from swarmband.formations import Formation

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, kw_only=True)
class Targets:
    """What each robot steers to this step: the targets phase's result (built by the stages
    of :mod:`swarmband.sim.stages`), the command phase's input."""

    center: Array  # [2], or [n, 2] when robots have centres of their own (leader-follower)
    heading: Array | float  # scalar or [n]
    fp: FieldParams  # floats or [n] arrays
    line: BoolArray | bool  # scalar or [n]
    record: Formation  # the formation most robots steer to, for formation.parquet
    center_velocity: Array  # [2] or [n, 2]: how fast each robot's centre moves (m/s)
    record_center: tuple[float, float] = (0.0, 0.0)  # the centre and heading of that formation
    record_heading: float = 0.0
    # Every active robot steers to ``record`` (one formation, no leader-follower line); False
    # when robots that know different member counts steer to formations of their own.
    uniform: bool = True
    # The even mode's arc walls: metres of arc from the front, scalar or [n] (inf: closed).
    wall: Array | float = float("inf")
    # The even mode: how far the robots listen for spacing neighbours (metres): the widest
    # of any robot, for the neighbour query.
    spacing_range: float = float("inf")
    # Several surfaces: each robot's surface ([n]); the even mode spaces a robot among the
    # robots of its own surface only. None: one surface.
    group: npt.NDArray[np.intp] | None = None
    # The even mode: how far each robot listens (scalar or [n], metres), from the members it
    # counts; robots that count different members (lossy links) listen to different ranges.
    # None: spacing_range for all.
    spacing_reach: Array | float | None = None
