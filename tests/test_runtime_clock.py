"""The simulated clock's messages, the inbox's checks of them, the broadcast schedule and the
launcher's barrier, without Zenoh (a fake session) and without any wall-clock timing."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from swarmband.errors import InvalidInput
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.clock import SimClock, broadcast_due, check_clock, digest, steps_of
from swarmband.runtime.inbox import Inbox
from swarmband.runtime.messages import (
    ACK_SIZE,
    CLOCK_SIZE,
    ClockTick,
    StepAck,
    ack_key,
    clock_key,
    decode,
    encode,
    parse_key,
    state_key,
)
from swarmband.sim.comms import CommsModel, Network

KEY = SwarmKey(b"c" * 32)
OTHER = SwarmKey(b"x" * 32)


def _ack(robot: int = 2, seq: int = 1, step: int = 5, **kw: Any) -> StepAck:
    fields: dict[str, Any] = dict(
        robot=robot, incarnation=77, seq=seq, stamp=0.25, step=step, x=1.0, y=-2.0,
        heading=0.5, speed=1.5, heard=digest([0, 1]), ready=digest([0]),
    )  # fmt: skip
    fields.update(kw)
    return StepAck(**fields)


def test_clock_and_ack_round_trip_signed() -> None:
    tick = ClockTick(seq=9, step=120, t=6.0)
    data = encode(tick, KEY)
    assert len(data) == CLOCK_SIZE == 60 and data[:4] == b"SB\x01\x03"
    assert decode(data, KEY) == tick
    ack = _ack()
    data = encode(ack, KEY)
    assert len(data) == ACK_SIZE == 118 and data[3] == 4
    assert decode(data, KEY) == ack
    assert parse_key(clock_key("s")) == ("s", "clock", None)
    assert parse_key(ack_key("s", 7)) == ("s", "ack", 7)
    with pytest.raises(InvalidInput, match="step"):
        encode(ClockTick(1, -1, 0.0), KEY)


def test_the_inbox_checks_ticks_and_acks_like_every_message() -> None:
    now = [0.25]
    inbox = Inbox(KEY, swarm="s", max_robots=4, clock=lambda: now[0])
    tick = encode(ClockTick(10, 3, 0.15), KEY)
    assert inbox.accept(tick, clock_key("s")) == ClockTick(10, 3, 0.15)
    assert inbox.accept(tick, clock_key("s")) is None  # the same seq again
    assert inbox.accept(encode(ClockTick(9, 4, 0.2), KEY), clock_key("s")) is None
    assert inbox.accept(encode(ClockTick(11, 4, -0.2), KEY), clock_key("s")) is None
    assert inbox.accept(encode(ClockTick(12, 4, math.nan), KEY), clock_key("s")) is None
    assert inbox.accept(encode(ClockTick(13, 4, 0.2), OTHER), clock_key("s")) is None
    assert inbox.accept(encode(ClockTick(14, 4, 0.2), KEY), state_key("s", 1)) is None
    assert inbox.accept(encode(ClockTick(15, 4, 0.2), KEY), clock_key("s")) is not None
    ack = encode(_ack(robot=2, seq=3), KEY)
    assert inbox.accept(ack, ack_key("s", 2)) == _ack(robot=2, seq=3)
    assert inbox.accept(ack, ack_key("s", 2)) is None  # replayed
    assert inbox.accept(encode(_ack(robot=2, seq=4), KEY), ack_key("s", 1)) is None
    assert inbox.accept(encode(_ack(robot=9, seq=5), KEY), ack_key("s", 9)) is None
    assert inbox.accept(encode(_ack(seq=6, x=math.inf), KEY), ack_key("s", 2)) is None
    assert inbox.accept(encode(_ack(seq=7, stamp=60.0), KEY), ack_key("s", 2)) is None
    tampered = bytearray(encode(_ack(seq=8), KEY))
    tampered[40] ^= 1
    assert inbox.accept(bytes(tampered), ack_key("s", 2)) is None
    assert {k: v for k, v in inbox.report().items() if v} == {
        "replayed": 3, "out_of_range": 4, "unauthenticated": 2, "wrong_key": 2, "stale": 1,
        "accepted": 3,
    }  # fmt: skip


def test_broadcast_schedule_is_the_simulators() -> None:
    """The steps each agent broadcasts at are those of the simulator's Network.exchange."""
    for period, dt in ((0.0, 0.05), (0.5, 0.05), (0.2, 0.05), (0.13, 0.05), (0.1, 0.1)):
        steps = 300
        net = Network(CommsModel(period=period), 2, np.random.default_rng(0))
        want = []
        for k in range(steps + 1):
            before = net.last_sent.copy()
            net.exchange(k * dt, np.zeros((2, 2)), np.ones(2, dtype=bool))
            want.append(bool(net.last_sent[0] != before[0]))
        assert broadcast_due(steps, dt, period).tolist() == want, (period, dt)
    assert steps_of(8.0, 0.05) == 160 and steps_of(0.0, 0.05) == 0


def test_digest_names_a_set() -> None:
    assert digest([3, 1, 2]) == digest({1, 2, 3}) == digest([1, 1, 2, 3])
    sets = [frozenset(s) for s in ({0}, {1}, {0, 1}, {0, 2}, {1, 2}, set(), {0, 1, 2})]
    assert len({digest(s) for s in sets}) == len(sets)
    assert digest(range(10)) - digest([4]) & (2**64 - 1) == digest(set(range(10)) - {4})


def test_check_clock_names_the_flag() -> None:
    assert check_clock("sim") == "sim" and check_clock("wall") == "wall"
    with pytest.raises(InvalidInput, match=r"^--clock 'real' is not allowed: use wall or sim"):
        check_clock("real")


class _Pub:
    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def put(self, data: bytes) -> None:
        self.sent.append(data)


class _Session:
    def __init__(self) -> None:
        self.pub = _Pub()
        self.on_ack: Any = None

    def declare_publisher(self, _key: str, **_: Any) -> _Pub:
        return self.pub

    def declare_subscriber(self, key: str, cb: Any) -> Any:
        if key.endswith("/ack"):
            self.on_ack = cb
        return type("Sub", (), {"undeclare": lambda _self: None})()


class _Sample:
    def __init__(self, key: str, payload: bytes) -> None:
        self.key_expr = key
        self.payload = type("P", (), {"to_bytes": lambda _self: payload})()


def _send(session: _Session, robot: int, seq: int, step: int, heard: set[int], ready: set[int],
          ) -> None:  # fmt: skip
    msg = _ack(robot=robot, seq=seq, step=step, stamp=step * 0.05, heard=digest(heard),
               ready=digest(ready))  # fmt: skip
    session.on_ack(_Sample(ack_key("s", robot), encode(msg, KEY)))


def test_the_barrier_waits_for_every_live_agent_ready_with_every_other() -> None:
    session = _Session()
    clock = SimClock(session, "s", KEY, 4, 0.05)
    live = {0, 1, 2}
    assert clock.lagging(3, live) == [0, 1, 2]  # nobody has acknowledged
    _send(session, 0, 1, 3, {1, 2}, {1, 2})
    _send(session, 1, 1, 3, {0, 2}, {0})  # has not robot 2's state of step 3 yet
    _send(session, 2, 1, 2, {0, 1}, {0, 1})  # still at step 2
    assert clock.lagging(3, live) == [1, 2]
    _send(session, 1, 2, 3, {0, 2}, {0, 2})
    _send(session, 2, 2, 3, {0, 1}, {0, 1})
    assert clock.lagging(3, live) == []
    # A joiner waiting for its first step (8) need only hear every other; the others must
    # hear it too before step 4 goes out.
    live = {0, 1, 2, 3}
    _send(session, 3, 1, 8, {0, 1, 2}, set())
    for r, seq in ((0, 3), (1, 3), (2, 3)):
        _send(session, r, seq, 4, {0, 1, 2} - {r}, {0, 1, 2} - {r})
    assert clock.lagging(4, live) == [0, 1, 2]
    for r, seq in ((0, 4), (1, 4), (2, 4)):
        _send(session, r, seq, 4, {0, 1, 2, 3} - {r}, {0, 1, 2, 3} - {r})
    assert clock.lagging(4, live) == []
    # The watchdog ends a wait on agents that do not answer (never a hang) and names them;
    # the joiner, waiting for step 8, is not late for step 5.
    assert clock.wait(5, lambda: {0, 1, 2, 3}, watchdog=0.0) == [0, 1, 2]
    assert clock.timed_out == [(5, 0), (5, 1), (5, 2)]
    clock.tick(5)
    tick = decode(session.pub.sent[-1], KEY)
    assert isinstance(tick, ClockTick) and (tick.step, tick.t) == (5, 5 * 0.05)
    assert clock.pose(2) == (1.0, -2.0, 0.5, 1.5) and clock.pose(9) is None
