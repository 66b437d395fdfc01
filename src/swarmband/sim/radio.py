"""The formation centre over the radio (Section VI-A): "a GPS coordinate is used for the swarm
center. This coordinate is a function of time, which all robots periodically receive."

With ``[center] broadcast = true`` a centre publisher sends the centre every comms period;
each robot receives each broadcast after the comms latency unless it loses it (the comms
loss, drawn per robot and broadcast), and steers to the centre of the newest broadcast it
has, as it was when sent. Without it every robot knows the centre exactly at every step.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput

Array = npt.NDArray[np.float64]


class CenterRadio:
    """When each robot's newest centre broadcast was sent.

    Args:
        n: robots.
        period: seconds between broadcasts (0: every step).
        latency: seconds from sending to receiving.
        loss: the probability that a robot misses a broadcast, in [0, 1).
        rng: the run's generator for the losses (its own stream).
    """

    def __init__(
        self, n: int, period: float, latency: float, loss: float, rng: np.random.Generator
    ) -> None:
        for name, v in (("period", period), ("latency", latency)):
            if not (math.isfinite(v) and v >= 0):
                raise InvalidInput(f"comms.{name} = {v!r} is not allowed: must be >= 0 (seconds)")
        if not 0.0 <= loss < 1.0:
            raise InvalidInput(f"comms.loss = {loss!r} is not allowed: must be in [0, 1)")
        self.period, self.latency, self.loss, self.rng = period, latency, loss, rng
        self.sent_at = np.zeros(n)  # every robot knows the centre at t = 0
        self._next = 0.0  # the next broadcast's time
        self._air: deque[tuple[float, npt.NDArray[np.bool_]]] = deque()

    def heard(self, t: float) -> Array:
        """``[n]`` the sending time of each robot's newest centre at time ``t`` (s), after
        this step's broadcasts and receptions. Call with non-decreasing ``t``."""
        n = self.sent_at.shape[0]
        while self._next <= t + 1e-9:
            got = self.rng.random(n) >= self.loss if self.loss > 0 else np.ones(n, dtype=bool)
            self._air.append((self._next, got))
            # a period of 0 broadcasts at every call (every step)
            self._next = self._next + self.period if self.period > 0 else t + 1e-6
        while self._air and self._air[0][0] + self.latency <= t + 1e-9:
            sent, got = self._air.popleft()
            self.sent_at[got] = np.maximum(self.sent_at[got], sent)
        return self.sent_at.copy()
