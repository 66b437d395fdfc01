"""The communication model: broadcast period, latency, packet loss and GPS noise.

Robots act on the last states they received (Section VI: a simple broadcast of positions).
A member is believed alive while something was heard from it within ``timeout`` seconds;
that belief is how survivors notice failures (Section V-B).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class CommsModel:
    """Parameters of the broadcast network; the defaults are a perfect one.

    Attributes:
        period: seconds between a robot's broadcasts (0: every step).
        latency: seconds from broadcast to reception.
        loss: probability that a receiver misses a broadcast.
        gps_sigma: standard deviation (m) of each GPS fix, per axis.
        timeout: seconds without news after which a member is believed failed.
    """

    period: float = 0.0
    latency: float = 0.0
    loss: float = 0.0
    gps_sigma: float = 0.0
    timeout: float = 3.0

    def __post_init__(self) -> None:
        for name in ("period", "latency", "gps_sigma"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidInput(f"{name} = {v!r} is not allowed: must be >= 0")
        if not (0.0 <= self.loss < 1.0):
            raise InvalidInput(f"loss = {self.loss!r} is not allowed: must be in [0, 1)")
        if not (math.isfinite(self.timeout) and self.timeout > 0):
            raise InvalidInput(f"timeout = {self.timeout!r} is not allowed: must be > 0 (seconds)")

    @property
    def perfect_links(self) -> bool:
        """Every broadcast reaches everyone at once: no per-receiver tables are needed."""
        return self.period == 0.0 and self.latency == 0.0 and self.loss == 0.0


class Network:
    """What each robot last heard from each other robot.

    With perfect links only each sender's last broadcast is kept (``[n]``); otherwise an
    ``[n, n]`` table per receiver, fed by a queue of broadcasts in flight.
    """

    def __init__(self, model: CommsModel, n: int, rng: np.random.Generator) -> None:
        self.model = model
        self.n = n
        self.rng = rng
        self.last_sent: Array = np.full(n, -np.inf)
        self.last_pos = np.zeros((n, 2))  # each robot's last broadcast fix
        self.next_broadcast = 0.0
        if not model.perfect_links:
            self.heard_pos = np.zeros((n, n, 2))
            self.heard_t: Array = np.full((n, n), -np.inf)
            self._queue: deque[tuple[float, float, Array, BoolArray]] = deque()

    def gps(self, true_pos: Array) -> Array:
        """``[n, 2]`` GPS fixes of the true positions."""
        if self.model.gps_sigma == 0.0:
            return true_pos
        return true_pos + self.rng.normal(0.0, self.model.gps_sigma, true_pos.shape)

    def exchange(self, t: float, fixes: Array, broadcasting: BoolArray, eps: float = 1e-9) -> None:
        """Broadcast (if due) from the robots that are up, then deliver what has arrived."""
        due = t + eps >= self.next_broadcast
        if due:
            self.next_broadcast = t + self.model.period if self.model.period > 0 else t
            self.last_sent = np.where(broadcasting, t, self.last_sent)
            self.last_pos[broadcasting] = fixes[broadcasting]
        if self.model.perfect_links:
            return
        if due and broadcasting.any():
            recv = self.rng.random((self.n, self.n)) >= self.model.loss
            recv &= broadcasting[None, :]
            np.fill_diagonal(recv, False)
            self._queue.append((t + self.model.latency, t, fixes.copy(), recv))
        while self._queue and self._queue[0][0] <= t + eps:
            _, sent, pos, recv = self._queue.popleft()
            self.heard_pos[recv] = np.broadcast_to(pos[None, :, :], (self.n, self.n, 2))[recv]
            self.heard_t[recv] = sent

    def alive(self, t: float) -> BoolArray:
        """``[n, n]`` (or ``[n]`` with perfect links, the same for every receiver): members
        heard from within the timeout."""
        if self.model.perfect_links:
            return t - self.last_sent <= self.model.timeout + 1e-9
        return t - self.heard_t <= self.model.timeout + 1e-9

    def members_known(self, t: float, active: BoolArray) -> npt.NDArray[np.int64]:
        """``[n]`` how many members each robot believes the swarm has (itself included)."""
        a = self.alive(t)
        if a.ndim == 1:
            k = int(a.sum())
            return np.where(active, k + (~a & active), 0).astype(np.int64)
        cnt = a.sum(axis=1) + 1
        return np.where(active, cnt, 0).astype(np.int64)

    def view(self, t: float) -> tuple[Array, BoolArray]:
        """``([n, n, 2], [n, n])``: the positions each robot last heard, and which are fresh."""
        return self.heard_pos, self.alive(t)
