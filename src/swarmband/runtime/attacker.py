"""A process that sends bad messages into a running swarm (``swarmband swarm --attack``).

It sends ``count`` messages of each kind of :data:`~.faults.ATTACK_KINDS`, interleaved, over
a few seconds, on the robots' own state keys:

- ``forged``: a well-formed state signed with a key that is not the swarm's (an outsider);
- ``replayed``: a genuine message it heard earlier, sent again (an outsider with a recorder);
- ``malformed``: random bytes of random length, some with the right magic and version;
- ``out_of_range``: a state signed with the swarm key (an insider whose GPS broke) that puts
  the robot 1000 km away, gives it a NaN coordinate or an impossible speed.

Every one should be dropped and counted by every agent's :class:`~.inbox.Inbox`.
"""

from __future__ import annotations

import math
import secrets
import threading
import time
from collections import Counter
from typing import Any

import numpy as np

from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.faults import ATTACK_KINDS
from swarmband.runtime.messages import (
    MAGIC,
    PROTOCOL_VERSION,
    RobotState,
    encode,
    state_key,
    swarm_pattern,
)


def bad_messages(
    kind: str,
    count: int,
    swarm: str,
    n_robots: int,
    key: SwarmKey,
    heard: list[tuple[bytes, str]],
    rng: np.random.Generator,
) -> list[tuple[bytes, str]]:
    """``count`` bad messages of ``kind``, each as ``(payload, key expression)``.

    Args:
        heard: genuine messages heard so far (what a replay repeats); they must not be empty
            for ``"replayed"``.
    """
    out: list[tuple[bytes, str]] = []
    wrong = SwarmKey.generate()
    for i in range(count):
        robot = int(rng.integers(n_robots))
        where = state_key(swarm, robot)
        now = time.time()
        if kind == "forged":
            msg = RobotState(robot, secrets.randbits(64), i + 1, now, 1.0, 2.0, 0.0, 0.5)
            out.append((encode(msg, wrong), where))
        elif kind == "replayed":
            out.append(heard[i % len(heard)])
        elif kind == "malformed":
            size = int(rng.integers(0, 200))
            junk = rng.bytes(size)
            if i % 2 and size >= 4:  # looks like ours at first sight
                junk = MAGIC + bytes([PROTOCOL_VERSION, 1]) + junk[4:]
            out.append((junk, where))
        elif kind == "out_of_range":
            bad = i % 3
            x = 1.0e6 if bad == 0 else (math.nan if bad == 1 else 1.0)
            speed = 500.0 if bad == 2 else 0.5
            msg = RobotState(robot, secrets.randbits(64), 1, now, x, 0.0, 0.0, speed)
            out.append((encode(msg, key), where))
        else:
            raise ValueError(f"unknown attack kind {kind!r}")
    return out


class Attacker:
    """Listens for genuine messages (to replay them), then floods the swarm.

    Args:
        session: an open Zenoh session of its own.
        swarm: the swarm's name; n_robots: its size.
        key: the swarm key (only the out-of-range kind, an insider's, is signed with it).
        seed: the seed of its choices.
    """

    def __init__(
        self, session: Any, swarm: str, n_robots: int, key: SwarmKey, seed: int = 0
    ) -> None:
        self.session, self.swarm, self.n, self.key = session, swarm, n_robots, key
        self.rng = np.random.default_rng(seed)
        self.heard: list[tuple[bytes, str]] = []
        self.sent: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(swarm_pattern(swarm), self._on_sample)
        self._pubs: dict[str, Any] = {}

    def _on_sample(self, sample: Any) -> None:
        key = str(sample.key_expr)
        if "/robot/" in key:
            with self._lock:
                if len(self.heard) < 4096:
                    self.heard.append((bytes(sample.payload.to_bytes()), key))

    def await_links(self, peers: int, stop: threading.Event, limit: float = 1.0) -> int:
        """Wait (at most ``limit`` wall seconds) until this session is linked to ``peers``
        Zenoh peers; how many it is linked to. Zenoh's gossip links peers one by one, and a
        robot not yet linked would hear none of the flood, or only its end (a robot it links
        to later hears the rest: every robot that hears a message of it drops it)."""
        deadline = time.monotonic() + limit
        linked = len(list(self.session.info.peers_zid()))
        while linked < peers and time.monotonic() < deadline and not stop.wait(0.05):
            linked = len(list(self.session.info.peers_zid()))
        return linked

    def flood(self, count: int, spread: float, stop: threading.Event) -> Counter[str]:
        """Send ``count`` of each kind over about ``spread`` wall seconds; what was sent."""
        import zenoh

        with self._lock:
            heard = list(self.heard)
        batches = {
            k: bad_messages(k, count, self.swarm, self.n, self.key, heard, self.rng)
            for k in ATTACK_KINDS
            if k != "replayed" or heard
        }
        order = [(k, m) for i in range(count) for k, ms in batches.items() for m in ms[i : i + 1]]
        pause = spread / max(len(order), 1)
        start = time.monotonic()
        for i, (kind, (payload, where)) in enumerate(order):
            if stop.is_set():
                break
            pub = self._pubs.get(where)
            if pub is None:
                # Blocking, not dropping, when Zenoh's queue is full: every message is sent,
                # so that every one can be counted at the receivers.
                pub = self._pubs[where] = self.session.declare_publisher(
                    where, congestion_control=zenoh.CongestionControl.BLOCK
                )
            pub.put(payload)
            self.sent[kind] += 1
            # Paced by the clock, not by sleeps that a busy machine lengthens one by one.
            ahead = start + (i + 1) * pause - time.monotonic()
            if ahead > 1e-4:
                stop.wait(ahead)
        return self.sent

    def close(self) -> None:
        self._sub.undeclare()
        for p in self._pubs.values():
            p.undeclare()
