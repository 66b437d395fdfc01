"""Faults of the radio between agents, injected where a message is received.

Zenoh on loopback delivers everything at once; a real radio does not. Each agent passes every
message it receives through its :class:`Link` before it reads it: a share is dropped (packet
loss), the rest is held for the latency, and during a partition nothing crosses between the
two sides. Times are scenario seconds. The recorder reads without a link: it sees what was
sent.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.scenarios.faults import Partition

__all__ = ["CENTER", "Link", "Partition"]

#: The sender id of the centre publisher's messages.
CENTER = -1


@dataclass
class Link:
    """One receiver's radio: loss, latency and partitions over what arrives.

    Args:
        robot: the receiving robot's id.
        loss: probability in [0, 1) that a message is lost.
        latency: scenario seconds each message is held.
        partitions: the partitions of the run.
        rng: the generator of the losses.
    """

    robot: int
    loss: float = 0.0
    latency: float = 0.0
    partitions: tuple[Partition, ...] = ()
    rng: np.random.Generator = field(default_factory=np.random.default_rng)
    dropped: int = 0
    _held: list[tuple[float, int, bytes, str]] = field(default_factory=list)
    _count: int = 0

    def __post_init__(self) -> None:
        if not (0.0 <= self.loss < 1.0):
            raise InvalidInput(f"loss = {self.loss!r} is not allowed: must be in [0, 1)")
        if not (math.isfinite(self.latency) and self.latency >= 0):
            raise InvalidInput(f"latency = {self.latency!r} is not allowed: must be >= 0 seconds")

    def offer(self, t: float, sender: int | None, payload: bytes, key: str) -> None:
        """A message from ``sender`` (None: not known from its key) arrives at time ``t``."""
        if self.loss and self.rng.random() < self.loss:
            self.dropped += 1
            return
        if sender is not None and any(p.splits(sender, self.robot, t) for p in self.partitions):
            self.dropped += 1
            return
        self._count += 1
        heapq.heappush(self._held, (t + self.latency, self._count, payload, key))

    def deliver(self, t: float) -> list[tuple[bytes, str]]:
        """The messages due by time ``t``, in order of arrival."""
        out = []
        while self._held and self._held[0][0] <= t + 1e-9:
            _, _, payload, key = heapq.heappop(self._held)
            out.append((payload, key))
        return out
