"""The faults ``swarmband swarm`` injects: agents killed, radio loss and latency, partitions,
and a process that sends bad messages."""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarmband.errors import InvalidInput
from swarmband.scenarios.faults import Attack, Kill, Partition

__all__ = ["ATTACK_KINDS", "Attack", "Faults", "Kill", "Partition"]

#: The kinds of bad message an attacker sends (each counted by the agents' inboxes).
ATTACK_KINDS = ("forged", "replayed", "malformed", "out_of_range")


@dataclass(frozen=True)
class Faults:
    """Every fault of a swarm run.

    Attributes:
        kills: agents killed at given times.
        loss: probability a message is lost at each receiver; None: the scenario's
            ``comms.loss``.
        latency: scenario seconds each message is held; None: the scenario's
            ``comms.latency``.
        partitions: cuts between groups of robots for a while.
        attacks: bad-message floods.
    """

    kills: tuple[Kill, ...] = ()
    loss: float | None = None
    latency: float | None = None
    partitions: tuple[Partition, ...] = ()
    attacks: tuple[Attack, ...] = ()

    def __post_init__(self) -> None:
        if self.loss is not None and not (0.0 <= self.loss < 1.0):
            raise InvalidInput(f"--loss {self.loss!r} is not allowed: must be in [0, 1)")
        lat = self.latency
        if lat is not None and not (math.isfinite(lat) and lat >= 0):
            raise InvalidInput(f"--latency {lat!r} is not allowed: must be >= 0 seconds")
