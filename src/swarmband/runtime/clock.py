"""The simulated clock (``swarmband swarm --clock sim``): the launcher steps the swarm.

As ROS's ``use_sim_time``: under the wall clock every process steps when the wall clock says
(``t = (wall - epoch) * time_scale``), and a slow machine misses deadlines; under the simulated
clock the launcher publishes step k (:class:`~.messages.ClockTick`, signed like every message)
and each agent takes it when it comes:

1. it waits for tick k, then for the states its peers broadcast at step k (the simulator's
   broadcast schedule, :func:`broadcast_due`) from every member the scenario has active
   then, until each has arrived or its liveliness token is gone;
2. it receives (through its radio link: loss, latency and partitions in scenario time),
   decides and drives, as at a wall-clock step;
3. it broadcasts its state of step k + 1 if that is a broadcast step, and acknowledges
   (:class:`~.messages.StepAck`: step k + 1, its true pose there, the :func:`digest` of the
   peers it hears and of those whose state of step k + 1 it has).

:class:`SimClock`, in the launcher, publishes k + 1 only when every live agent has
acknowledged it and has the state of step k + 1 of every other where the step needs one (its
digest is the live set's; an agent that waits for a later step, a joiner, need only hear
every other): a barrier, so no message of step k + 1 can be missing when the agents take it.
Zenoh's peers do not forward for each other: on a loaded machine a gossiped link between two
agents may never come up, and then neither hears the other. When a barrier has every
acknowledgement but not every peer heard for :data:`RELAY_AFTER` seconds, the launcher (which
every agent is linked to) relays the agents' states and acknowledgements from then on, as they
were signed (a receiver keeps the first copy of a state); the repeats of step 3 reach the
peers so, and the barrier closes.

A wall-clock watchdog bounds every wait: an agent the launcher cannot see alive (SIGKILLed:
its process has gone) is out of the barrier at once, and one that has not acknowledged within
:data:`WATCHDOG` seconds (:data:`STARTUP` for its first) is killed and left out, never a
hang. Nothing misses a deadline; the run takes as long as the machine needs.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.inbox import Inbox
from swarmband.runtime.messages import KEY_PREFIX, ClockTick, StepAck, clock_key, encode

#: The clocks a swarm runs on.
CLOCKS = ("wall", "sim")
#: Wall seconds a barrier waits for an agent that has acknowledged before (or for every peer to
#: be heard) before it goes on without; generous, as a loaded machine may stall a process.
WATCHDOG = 30.0
#: Wall seconds it waits for the first acknowledgement of an agent whose process runs: starting
#: one (fork, Zenoh session, handshakes) is slow on a loaded machine.
STARTUP = 120.0
#: Wall seconds without a tick after which an agent takes the clock for lost and stops.
CLOCK_SILENCE = 300.0
#: Wall seconds between an agent's repeats of its acknowledgement (and state) while it waits
#: for a tick: what a peer whose link came up late (at the start, on joining) needs.
RESEND = 0.25
#: Wall seconds a barrier waits for every peer to be heard before the launcher relays.
RELAY_AFTER = 1.0
_MASK = 2**64 - 1


def check_clock(clock: str) -> str:
    """``clock`` if it is one of :data:`CLOCKS`, else InvalidInput naming ``--clock``."""
    if clock not in CLOCKS:
        raise InvalidInput(f"--clock {clock!r} is not allowed: use wall or sim")
    return clock


def _mix(robot: int) -> int:
    """SplitMix64 of ``robot + 1``: a well-spread 64-bit word per id."""
    z = (robot + 1) * 0x9E3779B97F4A7C15 & _MASK
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9 & _MASK
    z = (z ^ (z >> 27)) * 0x94D049BB133111EB & _MASK
    return z ^ (z >> 31)


def digest(robots: Iterable[int]) -> int:
    """A u64 that names a set of robot ids (the sum of their mixes, mod 2**64): equal sets give
    equal digests, and unequal ones differ but with probability 2**-64."""
    return sum(_mix(int(r)) for r in set(robots)) & _MASK


def broadcast_due(steps: int, dt: float, period: float) -> npt.NDArray[np.bool_]:
    """``[steps + 1]`` whether step k (at ``k * dt``) is a broadcast step: the simulator's
    schedule (:meth:`swarmband.sim.comms.Network.exchange`), one for the whole swarm."""
    due = np.zeros(steps + 1, dtype=bool)
    nxt = 0.0
    for k in range(steps + 1):
        t = k * dt
        if t + 1e-9 >= nxt:
            due[k] = True
            nxt = t + period if period > 0 else t
    return due


def ack_pattern(swarm: str) -> str:
    """``swarmband/v1/<swarm>/robot/*/ack``: every robot's step acknowledgements."""
    return f"{KEY_PREFIX}/{swarm}/robot/*/ack"


def block_publisher(session: Any, key: str) -> Any:
    """A publisher that waits for room rather than drop (the default drops under congestion:
    under the simulated clock a message lost on the way would stall a barrier) and sends each
    message at once, unbatched (every barrier waits for the last one)."""
    import zenoh

    return session.declare_publisher(
        key, congestion_control=zenoh.CongestionControl.BLOCK, express=True
    )


class SimClock:
    """The launcher's side of the simulated clock: publishes ticks, collects acknowledgements.

    Args:
        session: an open Zenoh session.
        swarm: the swarm's name.
        key: the swarm key.
        n: the swarm's robots.
        period: scenario seconds per step.
    """

    def __init__(self, session: Any, swarm: str, key: SwarmKey, n: int, period: float) -> None:
        self.period = period
        self.t = 0.0  # scenario time of the step reached (the acks' stale check uses it)
        self.ticks = 0
        self.timed_out: list[tuple[int, int]] = []  # (step, robot) the watchdog left out
        #: None while every barrier closed; else why the clock went on without the
        #: guarantee that every state of a step is in (the peers' mesh did not close).
        self.unsure: str | None = None
        #: The step from which the launcher relays the agents' messages (None: it does not).
        self.relay_from: int | None = None
        self.relayed = 0
        self._session = session
        self.inbox = Inbox(key, swarm=swarm, max_robots=n, clock=lambda: self.t)
        self.acks: dict[int, StepAck] = {}  # each robot's newest acknowledgement
        self._cond = threading.Condition()
        # Above any earlier run's ticks: a recorded clock is dropped as replayed.
        self._seq = time.time_ns() // 1000
        self._key = key
        self._pub = block_publisher(session, clock_key(swarm))
        self._sub = session.declare_subscriber(ack_pattern(swarm), self._on_ack)
        self._relay_sub = session.declare_subscriber(
            f"{KEY_PREFIX}/{swarm}/robot/*/*", self._on_robot
        )

    def _on_robot(self, sample: Any) -> None:
        """Relaying (see the module docstring): every state and acknowledgement, as sent, to
        the other processes only (not back to this one's subscribers)."""
        if self.relay_from is None:
            return
        import zenoh

        self._session.put(
            str(sample.key_expr), bytes(sample.payload.to_bytes()),
            congestion_control=zenoh.CongestionControl.BLOCK, express=True,
            allowed_destination=zenoh.Locality.REMOTE,
        )  # fmt: skip
        self.relayed += 1

    def _on_ack(self, sample: Any) -> None:
        msg = self.inbox.accept(bytes(sample.payload.to_bytes()), str(sample.key_expr))
        if isinstance(msg, StepAck):
            with self._cond:
                old = self.acks.get(msg.robot)
                if old is None or msg.step >= old.step or msg.incarnation != old.incarnation:
                    self.acks[msg.robot] = msg
                self._cond.notify_all()

    def tick(self, step: int) -> None:
        """Publish step ``step`` (at ``step * period``)."""
        self._seq += 1
        self._pub.put(encode(ClockTick(self._seq, step, step * self.period), self._key))
        self.ticks += 1

    def lagging(self, step: int, live: set[int]) -> list[int]:
        """The robots of ``live`` that have not acknowledged ``step``, or are not ready to take
        it with every other robot of ``live`` (one that waits for a later step, a joiner:
        does not hear every other) yet."""
        with self._cond:
            return self._lagging(step, live)

    def _lagging(self, step: int, live: set[int]) -> list[int]:
        total = digest(live)
        out = []
        for r in sorted(live):
            a = self.acks.get(r)
            want = (total - _mix(r)) & _MASK
            if a is None or a.step < step:
                out.append(r)
            elif self.unsure is None and (a.ready if a.step == step else a.heard) != want:
                out.append(r)
        return out

    def wait(
        self,
        step: int,
        live: Callable[[], set[int]],
        stop: Callable[[], bool] | None = None,
        watchdog: float = WATCHDOG,
        startup: float = STARTUP,
    ) -> list[int]:
        """Until every robot of ``live()`` (asked again every 50 ms: a dead agent leaves it) has
        acknowledged ``step`` and hears the others; the laggards when the watchdog (``startup``
        while one of them has never acknowledged) ran out first (none: all in).

        Raises:
            KeyboardInterrupt: when ``stop()`` answers True.
        """
        self.t = step * self.period
        begun = time.monotonic()
        with self._cond:
            while True:
                late = self._lagging(step, live())
                if not late:
                    return []
                if stop is not None and stop():
                    raise KeyboardInterrupt
                new = any(r not in self.acks for r in late)
                waited = time.monotonic() - begun
                if self.relay_from is None and not new and waited >= RELAY_AFTER:
                    self.relay_from = step  # all acknowledged, not all heard: relay
                left = begun + (startup if new else watchdog) - time.monotonic()
                if left <= 0:
                    self.timed_out.extend((step, r) for r in late)
                    if self.unsure is None and all(
                        (a := self.acks.get(r)) is not None and a.step >= step for r in late
                    ):  # all in but some do not hear every peer: waiting longer would hang
                        self.unsure = (
                            f"at step {step}: robots {late} did not hear every peer within "
                            f"{watchdog:g} s; from there on a step waits only for every "
                            "acknowledgement"
                        )
                    return late
                self._cond.wait(min(left, 0.05))

    def pose(self, robot: int) -> tuple[float, float, float, float] | None:
        """Robot ``robot``'s pose of its newest acknowledgement (None: none yet)."""
        with self._cond:
            a = self.acks.get(robot)
        return None if a is None else (a.x, a.y, a.heading, a.speed)

    def report(self) -> dict[str, Any]:
        """What ``runtime.json`` keeps of the clock."""
        return {
            "ticks": self.ticks,
            "period": self.period,
            "watchdog_left_out": [list(x) for x in self.timed_out],
            "unsure": self.unsure,
            "relay_from": self.relay_from,
            "relayed": self.relayed,
            "acks": {k: v for k, v in self.inbox.report().items() if v},
        }

    def close(self) -> None:
        self._sub.undeclare()
        self._relay_sub.undeclare()


def steps_of(duration: float, period: float) -> int:
    """The last step index of a run of ``duration`` scenario seconds at ``period``: the
    simulator's ``round(duration / dt)`` where the period is sim.dt."""
    return max(round(duration / period), 0) if math.isfinite(duration) else 0


__all__ = [
    "CLOCKS",
    "CLOCK_SILENCE",
    "RELAY_AFTER",
    "RESEND",
    "STARTUP",
    "WATCHDOG",
    "SimClock",
    "ack_pattern",
    "block_publisher",
    "broadcast_due",
    "check_clock",
    "digest",
    "steps_of",
]
