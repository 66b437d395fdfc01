"""The faults ``swarmband swarm`` injects: agents killed, radio loss and latency, partitions,
and a process that sends bad messages."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from swarmband.errors import InvalidInput
from swarmband.runtime.link import Partition

#: The kinds of bad message an attacker sends (each counted by the agents' inboxes).
ATTACK_KINDS = ("forged", "replayed", "malformed", "out_of_range")


@dataclass(frozen=True)
class Kill:
    """At scenario time ``time`` (s), SIGKILL ``fraction`` of the agents still running."""

    fraction: float
    time: float

    @staticmethod
    def parse(text: str) -> Kill:
        """``"30%@60"``: 30 % of the running agents at t = 60 s.

        Raises:
            InvalidInput: a malformed text, or a share outside (0, 100] %.
        """
        m = re.fullmatch(r"\s*([\d.]+)\s*%\s*@\s*([\d.]+)\s*", text)
        if not m:
            raise InvalidInput(
                f"--kill {text!r} is not allowed: write PERCENT%@TIME, e.g. 30%@60 "
                "(30 % of the agents at t = 60 s)"
            )
        share, t = float(m.group(1)), float(m.group(2))
        if not (0 < share <= 100):
            raise InvalidInput(f"--kill {text!r}: the share must be in (0, 100] %")
        return Kill(share / 100.0, t)


@dataclass(frozen=True)
class Attack:
    """From scenario time ``time`` (s), a process sends ``count`` messages of each kind of
    :data:`ATTACK_KINDS` into the swarm, spread over ``spread`` seconds."""

    count: int
    time: float
    spread: float = 5.0

    @staticmethod
    def parse(text: str) -> Attack:
        """``"1000@20"``: 1000 of each bad kind from t = 20 s.

        Raises:
            InvalidInput: a malformed text.
        """
        m = re.fullmatch(r"\s*(\d+)\s*@\s*([\d.]+)\s*", text)
        if not m or int(m.group(1)) < 1:
            raise InvalidInput(
                f"--attack {text!r} is not allowed: write COUNT@TIME, e.g. 1000@20 "
                "(1000 messages of each bad kind from t = 20 s)"
            )
        return Attack(int(m.group(1)), float(m.group(2)))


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
