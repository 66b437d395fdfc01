"""What one agent (or the recorder) accepts from the network: the receiver-side filter.

:meth:`Inbox.accept` takes a sample's payload and key expression and returns the message, or
None after counting why it was dropped. It never raises: a receiver must survive any bytes an
attacker or a broken peer sends. The checks run cheapest and safest first, and each message is
counted exactly once, under the first check it fails:

1. ``wrong_key``: the key expression is not this swarm's state, centre, clock or ack key (string
   work only).
2. ``malformed``, ``version``, ``unauthenticated``: :func:`~swarmband.runtime.messages.decode`
   (length, magic and version, then the HMAC tag; nothing is unpacked before the tag verifies).
3. ``wrong_key``: the content does not match the key (a robot's state under another robot's
   key, a centre message on a state key or the reverse, a tick off the clock key, an ack under
   another robot's key): an insider speaking for someone else.
4. ``out_of_range``: a number that is not finite, a position farther than ``max_range`` from
   ``origin``, a speed (or centre velocity) above ``max_speed``, a robot id ``>= max_robots``,
   a tick's time below 0.
5. ``stale``: a stamp more than ``max_age`` seconds before or after the receiver's clock (a
   tick has no stamp: it is the clock).
6. ``replayed``: for the same (robot, incarnation), a ``seq`` no higher than the highest already
   accepted; for the centre and the clock, a ``seq`` no higher than the highest accepted; for
   a step acknowledgement, as for a state (its own count). A message that arrives out of order
   is dropped too: only newer state is of use.
7. ``conflict`` (states only): a robot id claimed by another incarnation than the one held,
   while the held one was heard within ``claim_timeout`` seconds. Silent longer than that, the
   held one is taken over by the newcomer (a restarted robot), and :meth:`Inbox.forget`
   releases it at once.

Any unexpected exception inside counts as ``malformed``. The (robot, incarnation) -> highest
seq history is never pruned (one entry per incarnation ever accepted, at most a few per robot
restart), so a replay of a forgotten or taken-over incarnation is still caught. The centre has
no incarnation: a restarted centre publisher must continue its ``seq`` above the old one (seed it
from ``time.time_ns()``, say), or it is dropped as replayed.

One lock serialises :meth:`accept`, :meth:`forget` and :meth:`report`, so Zenoh callbacks on
several threads may share an inbox.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from collections.abc import Callable

from swarmband.errors import InvalidInput
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.messages import (
    MAX_ROBOT_ID,
    BadMessage,
    CenterState,
    ClockTick,
    Message,
    RobotState,
    StepAck,
    decode,
    parse_key,
    validate_swarm,
)

#: Every reason :meth:`Inbox.accept` drops a message, in the order the checks run (roughly).
DROP_KINDS: tuple[str, ...] = (
    "malformed",
    "version",
    "unauthenticated",
    "wrong_key",
    "out_of_range",
    "stale",
    "replayed",
    "conflict",
)


def _positive(name: str, value: float, *, zero_ok: bool = False) -> float:
    """``value`` as a float if finite and > 0 (>= 0 with ``zero_ok``), else InvalidInput."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        allowed = "a finite number >= 0" if zero_ok else "a finite number > 0"
        raise InvalidInput(f"{name} {value!r} is not allowed: use {allowed}")
    return v


class Inbox:
    """The messages one receiver accepts from swarm ``swarm``, and why it dropped the others.

    ``max_robots`` bounds the robot ids (``0 <= id < max_robots``); ``origin`` and ``max_range``
    (metres) the positions; ``max_speed`` (m/s) the robots' speeds and the centre's velocity;
    ``max_age`` (s) how far a stamp may be from ``clock()`` either way; ``claim_timeout`` (s)
    how long a robot id stays with its incarnation after its last accepted message.

    Public state (read it, do not write it): ``last`` (robot -> newest accepted state),
    ``heard_at`` (robot -> ``clock()`` at that acceptance), ``center`` (newest centre message
    or None), ``center_heard_at``, ``drops`` (kind -> count) and ``accepted``.
    """

    def __init__(
        self,
        key: SwarmKey,
        *,
        swarm: str,
        max_robots: int,
        origin: tuple[float, float] = (0.0, 0.0),
        max_range: float = 10_000.0,
        max_speed: float = 50.0,
        max_age: float = 5.0,
        clock: Callable[[], float] = time.time,
        claim_timeout: float = 2.0,
    ) -> None:
        if not isinstance(key, SwarmKey):
            raise InvalidInput(f"key must be a SwarmKey, got {type(key).__name__}")
        if (
            isinstance(max_robots, bool)
            or not isinstance(max_robots, int)
            or not 1 <= max_robots <= MAX_ROBOT_ID
        ):
            raise InvalidInput(
                f"max_robots {max_robots!r} is not allowed: use an integer 1..{MAX_ROBOT_ID}"
            )
        try:
            ox, oy = (float(c) for c in origin)
        except (TypeError, ValueError):
            ox = oy = math.nan
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise InvalidInput(f"origin {origin!r} is not allowed: use two finite numbers (x, y)")
        self._key = key
        self.swarm = validate_swarm(swarm)
        self.max_robots = max_robots
        self.origin = (ox, oy)
        self.max_range = _positive("max_range", max_range)
        self.max_speed = _positive("max_speed", max_speed)
        self.max_age = _positive("max_age", max_age)
        self.claim_timeout = _positive("claim_timeout", claim_timeout, zero_ok=True)
        self._clock = clock

        self.last: dict[int, RobotState] = {}
        self.heard_at: dict[int, float] = {}
        self.center: CenterState | None = None
        self.center_heard_at: float | None = None
        self.drops: Counter[str] = Counter()
        self.accepted = 0
        # robot -> the incarnation currently holding its id (released by forget()).
        self._holder: dict[int, int] = {}
        # (robot, incarnation) -> highest seq accepted; kept for good (see the module docstring).
        self._highest: dict[tuple[int, int], int] = {}
        self._center_seq: int | None = None
        self._clock_seq: int | None = None
        self._ack_highest: dict[tuple[int, int], int] = {}
        self._lock = threading.Lock()

    def accept(self, payload: bytes | bytearray | memoryview, key_expr: str) -> Message | None:
        """The message in ``payload`` (received on ``key_expr``) if accepted, else None.

        Never raises. A drop increments ``drops[kind]`` once; an acceptance ``accepted``.
        """
        with self._lock:
            try:
                verdict = self._judge(payload, key_expr)
            except Exception:  # a receiver must outlive whatever it is sent
                verdict = "malformed"
            if isinstance(verdict, str):
                self.drops[verdict] += 1
                return None
            self.accepted += 1
            return verdict

    def _judge(self, payload: object, key_expr: object) -> Message | str:
        """The accepted (and recorded) message, or the drop kind; may raise on a bug."""
        # 1. The key expression, before any crypto: a string split.
        parsed = parse_key(str(key_expr))
        if parsed is None or parsed.swarm != self.swarm or parsed.kind == "alive":
            return "wrong_key"
        # 2. Length, magic, version, tag.
        if not isinstance(payload, bytes | bytearray | memoryview):
            return "malformed"
        try:
            msg = decode(payload, self._key)
        except BadMessage as err:
            return err.kind
        # 3-7. Authenticated from here on.
        if isinstance(msg, RobotState):
            if parsed.kind != "state" or parsed.robot != msg.robot:
                return "wrong_key"
            return self._judge_state(msg)
        if isinstance(msg, StepAck):
            if parsed.kind != "ack" or parsed.robot != msg.robot:
                return "wrong_key"
            return self._judge_ack(msg)
        if isinstance(msg, ClockTick):
            return self._judge_clock(msg) if parsed.kind == "clock" else "wrong_key"
        if parsed.kind != "center":
            return "wrong_key"
        return self._judge_center(msg)

    def _far(self, x: float, y: float) -> bool:
        # Written as "not within" so that NaN fails the check.
        return not math.hypot(x - self.origin[0], y - self.origin[1]) <= self.max_range

    def _stale(self, stamp: float, now: float) -> bool:
        return not abs(now - stamp) <= self.max_age

    def _pose_out_of_range(self, msg: RobotState | StepAck) -> bool:
        """A robot's pose that no robot of this swarm can have: an id beyond it, a number not
        finite, too far from the origin or too fast."""
        numbers = (msg.stamp, msg.x, msg.y, msg.heading, msg.speed)
        return (
            msg.robot >= self.max_robots
            or not all(math.isfinite(v) for v in numbers)
            or self._far(msg.x, msg.y)
            or not abs(msg.speed) <= self.max_speed
        )

    def _judge_state(self, msg: RobotState) -> RobotState | str:
        if self._pose_out_of_range(msg):
            return "out_of_range"
        now = self._clock()
        if self._stale(msg.stamp, now):
            return "stale"
        robot, ident = msg.robot, (msg.robot, msg.incarnation)
        highest = self._highest.get(ident)
        if highest is not None and msg.seq <= highest:
            return "replayed"
        holder = self._holder.get(robot)
        if (
            holder is not None
            and holder != msg.incarnation
            and not now - self.heard_at.get(robot, -math.inf) > self.claim_timeout
        ):
            return "conflict"
        # Accepted: this incarnation holds the id (a takeover when holder differed).
        self._holder[robot] = msg.incarnation
        self._highest[ident] = msg.seq
        self.last[robot] = msg
        self.heard_at[robot] = now
        return msg

    def _judge_center(self, msg: CenterState) -> CenterState | str:
        numbers = (msg.stamp, msg.x, msg.y, msg.vx, msg.vy, msg.phi)
        if (
            not all(math.isfinite(v) for v in numbers)
            or self._far(msg.x, msg.y)
            or not math.hypot(msg.vx, msg.vy) <= self.max_speed
        ):
            return "out_of_range"
        now = self._clock()
        if self._stale(msg.stamp, now):
            return "stale"
        if self._center_seq is not None and msg.seq <= self._center_seq:
            return "replayed"
        self._center_seq = msg.seq
        self.center = msg
        self.center_heard_at = now
        return msg

    def _judge_ack(self, msg: StepAck) -> StepAck | str:
        if self._pose_out_of_range(msg):
            return "out_of_range"
        if self._stale(msg.stamp, self._clock()):
            return "stale"
        ident = (msg.robot, msg.incarnation)
        highest = self._ack_highest.get(ident)
        if highest is not None and msg.seq <= highest:
            return "replayed"
        self._ack_highest[ident] = msg.seq
        return msg

    def _judge_clock(self, msg: ClockTick) -> ClockTick | str:
        if not (math.isfinite(msg.t) and msg.t >= 0.0):
            return "out_of_range"
        if self._clock_seq is not None and msg.seq <= self._clock_seq:
            return "replayed"
        self._clock_seq = msg.seq
        return msg

    def forget(self, robot: int) -> None:
        """Drop robot ``robot``'s state and release its id (e.g. on liveliness loss).

        Its seq history stays, so a replay of its old messages is still "replayed"; a new
        incarnation may claim the id at once, without waiting for ``claim_timeout``.
        """
        with self._lock:
            self.last.pop(robot, None)
            self.heard_at.pop(robot, None)
            self._holder.pop(robot, None)

    def report(self) -> dict[str, int]:
        """Every drop kind with its count (zeros included), then "accepted"."""
        with self._lock:
            out = {kind: self.drops[kind] for kind in DROP_KINDS}
            out["accepted"] = self.accepted
            return out

    def __repr__(self) -> str:
        dropped = sum(self.drops.values())
        return (
            f"Inbox(swarm={self.swarm!r}, robots={len(self.last)}, "
            f"accepted={self.accepted}, dropped={dropped})"
        )


__all__ = ["DROP_KINDS", "Inbox"]
