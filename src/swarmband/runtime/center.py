"""The formation centre's publisher (Section VI-A: the centre is broadcast to the robots).

It follows the scenario's centre path (fixed, waypoints, a GPX track) in scenario time and
publishes a :class:`~.messages.CenterState` at its own period, signed with the swarm key:
on its own thread by the wall clock, or, under the simulated clock (:mod:`.clock`), when the
launcher has it publish what is due by each step (:meth:`CenterPublisher.publish_due`; the
message's stamp is then the scenario time it describes).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.clock import block_publisher
from swarmband.runtime.messages import CenterState, center_key, encode
from swarmband.sim import RunSpec


def center_state(spec: RunSpec, t: float, seq: int, stamp: float | None = None) -> CenterState:
    """The centre at scenario time ``t`` (s) as a message numbered ``seq``, stamped ``stamp``
    (None: the wall clock now)."""
    path = spec.center
    p = path.position(t)
    v = path.velocity(t) if path.t.shape[0] > 1 else (0.0, 0.0)
    stamp = time.time() if stamp is None else stamp
    return CenterState(seq, stamp, float(p[0]), float(p[1]), float(v[0]), float(v[1]),
                       float(path.heading(t)))  # fmt: skip


class CenterPublisher:
    """Publishes the centre every ``period`` scenario seconds on its own thread.

    Args:
        session: an open Zenoh session.
        spec: the run (its centre path).
        swarm: the swarm's name.
        key: the swarm key.
        epoch, time_scale: scenario time ``(wall - epoch) * time_scale``.
        period: scenario seconds between messages; None: the comms period (or sim.dt).
        sim: on the simulated clock: no thread of its own, :meth:`publish_due` is called.
    """

    def __init__(
        self, session: Any, spec: RunSpec, swarm: str, key: SwarmKey, epoch: float,
        time_scale: float = 1.0, period: float | None = None, sim: bool = False,
    ) -> None:  # fmt: skip
        self.spec, self.key = spec, key
        self.epoch, self.scale = epoch, time_scale
        self.period = period or (spec.comms.period if spec.comms.period > 0 else spec.dt)
        self.sim = sim
        self._due = 0  # sim clock: the next message's number of periods
        if sim:
            self.pub = block_publisher(session, center_key(swarm))
        else:
            self.pub = session.declare_publisher(center_key(swarm))
        self.stop = threading.Event()
        self.sent = 0
        # Above any earlier publisher's numbers: a restarted one is not taken for a replay.
        self._seq = time.time_ns() // 1_000_000
        #: What ended its thread, if anything did but the end or :meth:`close`.
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._supervised, name="center", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _supervised(self) -> None:
        try:
            self._run()
        except BaseException as err:  # kept for whoever runs it (the launcher ends the run)
            self.error = err

    def publish_due(self, t: float) -> None:
        """Sim clock: publish every message due by scenario time ``t``, each stamped with the
        time it describes."""
        while self._due * self.period <= min(t, self.spec.duration) + 1e-9:
            s = self._due * self.period
            self._seq += 1
            self.pub.put(encode(center_state(self.spec, s, self._seq, stamp=s), self.key))
            self.sent += 1
            self._due += 1

    def _run(self) -> None:
        if self.sim:  # the launcher calls publish_due
            return
        end = self.spec.duration
        k = 0
        while not self.stop.is_set():
            t = k * self.period
            if t > end + 1e-9:
                return
            wait = self.epoch + t / self.scale - time.time()
            if wait > 0 and self.stop.wait(wait):
                return
            self._seq += 1
            self.pub.put(encode(center_state(self.spec, max(t, 0.0), self._seq), self.key))
            self.sent += 1
            k = max(k + 1, math.floor((time.time() - self.epoch) * self.scale / self.period))

    def running(self) -> bool:
        """Whether it still publishes (until the scenario's end or :meth:`close`)."""
        return self._thread.is_alive()

    def close(self) -> None:
        self.stop.set()
        self._thread.join(timeout=5.0)
