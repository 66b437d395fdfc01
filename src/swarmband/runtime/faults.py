"""The faults ``swarmband swarm`` injects: agents killed, radio loss and latency, partitions,
and a process that sends bad messages."""

from __future__ import annotations

from dataclasses import dataclass

from swarmband.runtime.limits import check_latency, check_loss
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
        if self.loss is not None:
            check_loss(self.loss, "--loss")
        if self.latency is not None:
            check_latency(self.latency, "--latency")
