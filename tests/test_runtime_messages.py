"""The runtime's message layer: key expressions, wire format, swarm key and the receiver filter."""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmband.errors import InvalidInput
from swarmband.runtime import messages as m
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.inbox import DROP_KINDS, Inbox
from swarmband.runtime.messages import (
    BadMessage,
    CenterState,
    RobotState,
    alive_key,
    alive_pattern,
    center_key,
    decode,
    encode,
    robot_of_key,
    state_key,
    swarm_pattern,
)

KEY = SwarmKey(b"k" * 32)
OTHER = SwarmKey(b"o" * 32)
SWARM = "alpha"
NOW = 1_700_000_000.0


class FakeClock:
    """A settable clock for the inbox."""

    def __init__(self, now: float = NOW) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def state(robot: int = 3, **kw: float) -> RobotState:
    fields: dict[str, float] = dict(
        incarnation=77, seq=1, stamp=NOW, x=1.0, y=2.0, heading=0.5, speed=1.5
    )
    fields.update(kw)
    return RobotState(robot=robot, **fields)  # type: ignore[arg-type]


def center(**kw: float) -> CenterState:
    fields: dict[str, float] = dict(seq=1, stamp=NOW, x=0.0, y=0.0, vx=1.0, vy=0.0, phi=0.1)
    fields.update(kw)
    return CenterState(**fields)  # type: ignore[arg-type]


def inbox(clock: FakeClock | None = None, **kw: object) -> Inbox:
    args: dict[str, object] = dict(swarm=SWARM, max_robots=10, clock=clock or FakeClock())
    args.update(kw)
    return Inbox(KEY, **args)  # type: ignore[arg-type]


def resign(body: bytes, key: SwarmKey = KEY) -> bytes:
    """``body`` (everything but the tag) with a valid tag appended."""
    return body + key.tag(body)


def assert_counted(box: Inbox, calls: int) -> None:
    """Every call was counted exactly once, as a drop or an acceptance."""
    assert sum(box.drops.values()) + box.accepted == calls
    assert set(box.drops) <= set(DROP_KINDS)


# --- key expressions -------------------------------------------------------------------------


def test_key_expressions_exact() -> None:
    assert m.PROTOCOL_VERSION == 1
    assert state_key("alpha", 7) == "swarmband/v1/alpha/robot/7/state"
    assert center_key("a-b_C9") == "swarmband/v1/a-b_C9/center"
    assert alive_key("alpha", 0) == "swarmband/v1/alpha/alive/0"
    assert alive_pattern("alpha") == "swarmband/v1/alpha/alive/*"
    assert swarm_pattern("alpha") == "swarmband/v1/alpha/**"
    assert state_key("s", 65535) == "swarmband/v1/s/robot/65535/state"


def test_robot_of_key() -> None:
    assert robot_of_key(state_key("alpha", 12)) == 12
    assert robot_of_key(alive_key("beta", 65535)) == 65535
    assert robot_of_key(state_key("x", 0)) == 0
    for bad in [
        center_key("alpha"),
        "swarmband/v1/alpha/robot/007/state",  # leading zeros: not the canonical spelling
        "swarmband/v1/alpha/robot/-1/state",
        "swarmband/v1/alpha/robot/65536/state",
        "swarmband/v1/alpha/robot/1/state/",
        "swarmband/v1/alpha/robot/*/state",
        "swarmband/v2/alpha/robot/1/state",
        "swarmband/v1/al pha/robot/1/state",
        "swarmband/v1/alpha/alive/1/x",
        "swarmband/v1/alpha/robot/１/state",  # a full-width digit
        "",
        "swarmband",
    ]:
        assert robot_of_key(bad) is None, bad
    assert robot_of_key(123) is None  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", ["", "a" * 65, "a b", "a/b", "a*", "**", "é", "a\n", None, 3])
def test_swarm_names_validated(bad: object) -> None:
    for fn in (center_key, alive_pattern, swarm_pattern):
        with pytest.raises(InvalidInput, match="letters, digits, '-' or '_'") as info:
            fn(bad)  # type: ignore[arg-type]
        assert "\n" not in str(info.value)
    with pytest.raises(InvalidInput):
        state_key(bad, 1)  # type: ignore[arg-type]
    assert center_key("a" * 64).endswith("/center")


@pytest.mark.parametrize("bad", [-1, 65536, 2**70, True, 1.0, "1", None])
def test_robot_ids_validated(bad: object) -> None:
    with pytest.raises(InvalidInput, match=r"0 <= id < 65536"):
        state_key("alpha", bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        alive_key("alpha", bad)  # type: ignore[arg-type]


# --- wire format -----------------------------------------------------------------------------


def test_exact_sizes_and_layout() -> None:
    s = state(robot=513, incarnation=2**64 - 1, seq=9, x=-3.25)
    data = encode(s, KEY)
    assert len(data) == m.STATE_SIZE == 94
    assert data[:4] == b"SB\x01\x01"
    assert struct.unpack_from("<H", data, 4)[0] == 513
    assert struct.unpack_from("<Q", data, 6)[0] == 2**64 - 1
    assert struct.unpack_from("<Q", data, 14)[0] == 9
    assert struct.unpack_from("<5d", data, 22) == (NOW, -3.25, 2.0, 0.5, 1.5)
    assert data[62:] == KEY.tag(data[:62])

    c = center(seq=5, vy=-2.0, phi=3.0)
    data = encode(c, KEY)
    assert len(data) == m.CENTER_SIZE == 92
    assert data[:4] == b"SB\x01\x02"
    assert struct.unpack_from("<Q6d", data, 4) == (5, NOW, 0.0, 0.0, 1.0, -2.0, 3.0)
    assert data[60:] == KEY.tag(data[:60])


u64 = st.integers(0, 2**64 - 1)
finite = st.floats(allow_nan=False, allow_infinity=False)


@given(st.integers(0, 2**16 - 1), u64, u64, st.tuples(*[finite] * 5))
def test_state_round_trip(r: int, inc: int, seq: int, f: tuple[float, ...]) -> None:
    s = RobotState(r, inc, seq, *f)
    data = encode(s, KEY)
    assert len(data) == m.STATE_SIZE
    assert decode(data, KEY) == s
    assert decode(bytearray(data), KEY) == s


@given(u64, st.tuples(*[finite] * 6))
def test_center_round_trip(seq: int, f: tuple[float, ...]) -> None:
    c = CenterState(seq, *f)
    assert decode(encode(c, KEY), KEY) == c


def test_encode_rejects_bad_integers() -> None:
    bads: list[RobotState | CenterState] = [
        state(robot=65536),
        state(robot=-1),
        state(incarnation=-1),
        state(incarnation=2**64),
        state(seq=2**64),
        center(seq=-1),
    ]
    for bad in bads:
        with pytest.raises(InvalidInput):
            encode(bad, KEY)
    with pytest.raises(InvalidInput):
        encode(dataclasses.replace(state(), x="1.0"), KEY)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        encode("hello", KEY)  # type: ignore[arg-type]


def test_decode_errors_by_kind() -> None:
    data = encode(state(), KEY)

    def kind_of(raw: object) -> str:
        with pytest.raises(BadMessage) as info:
            decode(raw, KEY)  # type: ignore[arg-type]
        assert str(info.value).startswith(info.value.kind + ": ")
        return info.value.kind

    assert kind_of(b"") == "malformed"
    assert kind_of(data[:3]) == "malformed"
    assert kind_of(data[:-1]) == "malformed"
    assert kind_of(data + b"\0") == "malformed"
    assert kind_of(b"XB" + data[2:]) == "malformed"
    assert kind_of(resign(b"SB\x01\x03" + data[4:-32])) == "malformed"  # unknown kind
    assert kind_of(resign(b"SB\x02\x01" + data[4:-32])) == "version"
    assert kind_of(data[:-32] + bytes(32)) == "unauthenticated"
    assert kind_of(encode(state(), OTHER)) == "unauthenticated"
    assert kind_of("text") == "malformed"


def test_nothing_unpacked_before_the_tag_verifies(monkeypatch: pytest.MonkeyPatch) -> None:
    class Spy:
        size = m._STATE_BODY.size

        def unpack_from(self, *a: object) -> None:
            raise AssertionError("unpacked an unauthenticated message")

    data = encode(state(), OTHER)
    monkeypatch.setattr(m, "_STATE_BODY", Spy())
    with pytest.raises(BadMessage, match="unauthenticated"):
        decode(data, KEY)


def test_every_flipped_bit_rejected() -> None:
    cases: list[tuple[RobotState | CenterState, str]] = [
        (state(), state_key(SWARM, 3)),
        (center(), center_key(SWARM)),
    ]
    for msg, key_expr in cases:
        data = encode(msg, KEY)
        box = inbox()
        for i in range(len(data) * 8):
            bad = bytearray(data)
            bad[i // 8] ^= 1 << (i % 8)
            with pytest.raises(BadMessage) as info:
                decode(bytes(bad), KEY)
            expected = {0: "malformed", 1: "malformed", 2: "version", 3: "malformed"}
            assert info.value.kind == expected.get(i // 8, "unauthenticated"), i
            assert box.accept(bytes(bad), key_expr) is None
        assert box.accepted == 0
        assert_counted(box, len(data) * 8)
        assert box.drops["unauthenticated"] == (len(data) - 4) * 8
        assert box.accept(data, key_expr) == msg  # the original still passes


# --- swarm key -------------------------------------------------------------------------------


def test_key_too_short_rejected() -> None:
    with pytest.raises(InvalidInput, match="at least 16 bytes"):
        SwarmKey(b"x" * 15)
    with pytest.raises(InvalidInput):
        SwarmKey("a string of many characters")  # type: ignore[arg-type]
    assert len(SwarmKey(b"x" * 16).tag(b"")) == 32


def test_key_generate_tag_verify() -> None:
    a, b = SwarmKey.generate(), SwarmKey.generate()
    assert len(bytes.fromhex(a.hex())) == 32
    assert a.hex() != b.hex()
    t = a.tag(b"data")
    assert a.verify(b"data", t)
    assert not b.verify(b"data", t)
    assert not a.verify(b"datA", t)
    assert not a.verify(b"data", t[:-1])
    assert not a.verify(b"data", b"")


def test_repr_hides_secret() -> None:
    secret = b"super-secret-material-1234567890"
    k = SwarmKey(secret)
    for text in (repr(k), str(k), f"{k}", repr([k])):
        assert secret.decode() not in text
        assert secret.hex() not in text
        assert "super" not in text
    assert k.fingerprint in repr(k)
    assert k.fingerprint != SwarmKey(b"y" * 32).fingerprint
    with pytest.raises(TypeError):
        pickle.dumps(k)


def test_key_from_file(tmp_path: Path) -> None:
    raw = bytes(range(100, 132))
    (tmp_path / "raw").write_bytes(raw)
    (tmp_path / "hex").write_text("  " + raw.hex().upper() + "\n")
    a, b = SwarmKey.from_file(tmp_path / "raw"), SwarmKey.from_file(str(tmp_path / "hex"))
    assert a.hex() == b.hex() == raw.hex()
    (tmp_path / "short").write_text("abcd\n")
    with pytest.raises(InvalidInput, match="short") as info:
        SwarmKey.from_file(tmp_path / "short")
    assert "at least 16 bytes" in str(info.value)
    with pytest.raises(InvalidInput, match=r"missing.*cannot read"):
        SwarmKey.from_file(tmp_path / "missing")


def test_key_write_file(tmp_path: Path) -> None:
    k = SwarmKey.generate()
    k.write_file(tmp_path / "key")
    assert SwarmKey.from_file(tmp_path / "key").hex() == k.hex()
    if os.name == "posix":
        assert (tmp_path / "key").stat().st_mode & 0o077 == 0
    with pytest.raises(FileExistsError):
        k.write_file(tmp_path / "key")


def test_key_from_env(tmp_path: Path) -> None:
    raw = os.urandom(32)
    assert SwarmKey.from_env({"SWARMBAND_SWARM_KEY": raw.hex()}).hex() == raw.hex()
    text = "correct horse battery staple"
    assert SwarmKey.from_env({"SWARMBAND_SWARM_KEY": text}).hex() == text.encode().hex()
    (tmp_path / "k").write_text(raw.hex())
    env = {"SWARMBAND_SWARM_KEY_FILE": str(tmp_path / "k"), "SWARMBAND_SWARM_KEY": ""}
    assert SwarmKey.from_env(env).hex() == raw.hex()
    for empty in ({}, {"SWARMBAND_SWARM_KEY": "", "OTHER": "x"}):
        with pytest.raises(InvalidInput) as info:
            SwarmKey.from_env(empty)
        assert "SWARMBAND_SWARM_KEY " in str(info.value)
        assert "SWARMBAND_SWARM_KEY_FILE" in str(info.value)
    with pytest.raises(InvalidInput, match="not both"):
        SwarmKey.from_env({"SWARMBAND_SWARM_KEY": text, "SWARMBAND_SWARM_KEY_FILE": "/x"})
    with pytest.raises(InvalidInput, match=r"SWARMBAND_SWARM_KEY.*at least 16"):
        SwarmKey.from_env({"SWARMBAND_SWARM_KEY": "short"})


def test_key_from_os_environ(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SWARMBAND_SWARM_KEY_FILE", raising=False)
    monkeypatch.setenv("SWARMBAND_SWARM_KEY", "ab" * 16)
    assert SwarmKey.from_env().hex() == "ab" * 16


# --- inbox -----------------------------------------------------------------------------------


def test_accepts_and_records() -> None:
    clock = FakeClock()
    box = inbox(clock)
    s = state(robot=4)
    assert box.accept(encode(s, KEY), state_key(SWARM, 4)) == s
    assert box.last == {4: s}
    assert box.heard_at == {4: NOW}
    c = center()
    assert box.accept(encode(c, KEY), center_key(SWARM)) == c
    assert box.center == c
    assert box.center_heard_at == NOW
    assert box.accepted == 2
    report = box.report()
    assert list(report) == [*DROP_KINDS, "accepted"]
    assert report == dict.fromkeys(DROP_KINDS, 0) | {"accepted": 2}


def test_forged_messages_counted_once_each() -> None:
    box = inbox()
    key_expr = state_key(SWARM, 3)
    for i in range(1000):
        good = encode(state(seq=i + 1), KEY)
        forged = good[:-32] + os.urandom(32) if i % 2 else encode(state(seq=i + 1), OTHER)
        assert box.accept(forged, key_expr) is None
    assert box.drops["unauthenticated"] == 1000
    assert box.report() == dict.fromkeys(DROP_KINDS, 0) | {"unauthenticated": 1000, "accepted": 0}
    assert box.last == {}


def test_malformed_and_version_counted() -> None:
    box = inbox()
    good = encode(state(), KEY)
    k = state_key(SWARM, 3)
    bad = [b"", good[:10], good[:-1], good + b"x", b"SB", None, 42, "text", resign(b"SB\x01\x09")]
    for payload in bad:
        assert box.accept(payload, k) is None  # type: ignore[arg-type]
    assert box.drops["malformed"] == len(bad)
    for _ in range(5):
        assert box.accept(resign(b"SB\x02\x01" + good[4:-32]), k) is None
    assert box.drops["version"] == 5
    assert_counted(box, len(bad) + 5)
    assert box.accept(memoryview(good), k) == state()


def test_wrong_key() -> None:
    box = inbox()
    s, c = encode(state(robot=3), KEY), encode(center(), KEY)
    cases = [
        (s, state_key(SWARM, 4)),  # robot 3 speaking as robot 4
        (s, center_key(SWARM)),
        (c, state_key(SWARM, 3)),
        (s, state_key("beta", 3)),
        (c, center_key("beta")),
        (s, alive_key(SWARM, 3)),
        (s, "swarmband/v1/alpha/robot/03/state"),
        (s, "somewhere/else"),
        (s, swarm_pattern(SWARM)),
    ]
    for payload, key_expr in cases:
        assert box.accept(payload, key_expr) is None, key_expr
    assert box.drops["wrong_key"] == len(cases)
    assert_counted(box, len(cases))
    assert box.last == {} and box.center is None


@pytest.mark.parametrize(
    "bad",
    [
        state(x=math.nan),
        state(y=math.inf),
        state(heading=math.nan),
        state(speed=-math.inf),
        state(stamp=math.nan),
        state(stamp=math.inf),
        state(x=1_000_000.0),  # 1000 km away
        state(x=7_100.0, y=7_100.0),  # each under 10 km, together over
        state(x=1e308, y=-1e308),
        state(speed=1e3),
        state(speed=-50.001),
        state(robot=10),  # max_robots is 10
        state(robot=65535),
    ],
)
def test_state_out_of_range(bad: RobotState) -> None:
    box = inbox()
    assert box.accept(encode(bad, KEY), state_key(SWARM, bad.robot)) is None
    assert box.report()["out_of_range"] == 1
    assert_counted(box, 1)
    assert box.last == {}


@pytest.mark.parametrize(
    "bad",
    [
        center(x=math.nan),
        center(phi=math.inf),
        center(vx=math.nan),
        center(y=-1_000_000.0),
        center(vx=40.0, vy=40.0),  # |v| = 56.6 > 50
        center(vy=1e300),
    ],
)
def test_center_out_of_range(bad: CenterState) -> None:
    box = inbox()
    assert box.accept(encode(bad, KEY), center_key(SWARM)) is None
    assert box.drops == {"out_of_range": 1}
    assert box.center is None


def test_range_is_around_origin() -> None:
    box = inbox(origin=(500_000.0, -20.0), max_range=100.0, max_speed=5.0)
    assert box.accept(encode(state(x=500_050.0, y=0.0, speed=4.9), KEY), state_key(SWARM, 3))
    assert box.accept(encode(state(x=0.0, seq=2), KEY), state_key(SWARM, 3)) is None
    assert (
        box.accept(encode(state(x=500_000.0, seq=3, speed=5.1), KEY), state_key(SWARM, 3)) is None
    )
    assert box.drops == {"out_of_range": 2}


def test_stale_and_future() -> None:
    clock = FakeClock()
    box = inbox(clock, max_age=5.0)
    k = state_key(SWARM, 3)
    assert box.accept(encode(state(stamp=NOW - 5.1, seq=1), KEY), k) is None
    assert box.accept(encode(state(stamp=NOW + 5.1, seq=2), KEY), k) is None
    assert box.accept(encode(center(stamp=NOW - 60), KEY), center_key(SWARM)) is None
    assert box.drops == {"stale": 3}
    assert box.accept(encode(state(stamp=NOW - 4.9, seq=3), KEY), k) is not None
    assert box.accept(encode(state(stamp=NOW + 4.9, seq=4), KEY), k) is not None
    # The same message turns stale as the receiver's clock moves on.
    later = encode(state(stamp=NOW, seq=5), KEY)
    clock.now = NOW + 6.0
    assert box.accept(later, k) is None
    assert box.drops == {"stale": 4}


def test_replayed() -> None:
    box = inbox()
    k = state_key(SWARM, 3)
    first, second = encode(state(seq=10), KEY), encode(state(seq=11), KEY)
    assert box.accept(first, k) is not None
    for _ in range(100):
        assert box.accept(first, k) is None
    assert box.accept(second, k) is not None
    assert box.accept(encode(state(seq=5), KEY), k) is None  # older seq, never seen
    assert box.accept(first, k) is None
    assert box.drops == {"replayed": 102}
    assert box.last[3].seq == 11
    c = encode(center(seq=3), KEY)
    assert box.accept(c, center_key(SWARM)) is not None
    assert box.accept(c, center_key(SWARM)) is None
    assert box.accept(encode(center(seq=2), KEY), center_key(SWARM)) is None
    assert box.drops == {"replayed": 104}
    assert_counted(box, 107)


def test_conflict_then_restart_takeover() -> None:
    clock = FakeClock()
    box = inbox(clock, claim_timeout=2.0)
    k = state_key(SWARM, 3)
    held = state(incarnation=1, seq=50)
    assert box.accept(encode(held, KEY), k) == held
    # A second sender claiming robot 3 while the first is heard: conflict, every time.
    for i in range(20):
        clock.now = NOW + 0.1 * i
        imposter = state(incarnation=2, seq=i + 1, stamp=clock.now)
        assert box.accept(encode(imposter, KEY), k) is None
    assert box.drops == {"conflict": 20}
    assert box.last[3] == held
    # The held one keeps talking: still accepted.
    clock.now = NOW + 2.5
    assert box.accept(encode(state(incarnation=1, seq=51, stamp=clock.now), KEY), k)
    # Exactly claim_timeout of silence: still held.
    clock.now = NOW + 4.5
    new = state(incarnation=2, seq=100, stamp=clock.now)
    assert box.accept(encode(new, KEY), k) is None
    assert box.drops["conflict"] == 21
    # Longer: the restarted robot (new incarnation) takes the id over.
    clock.now = NOW + 4.6
    new = state(incarnation=2, seq=101, stamp=clock.now)
    assert box.accept(encode(new, KEY), k) == new
    assert box.last[3] == new
    assert box.heard_at[3] == NOW + 4.6
    # Now the old incarnation is the one in conflict, and its old messages are replays.
    clock.now = NOW + 5.0
    assert box.accept(encode(state(incarnation=1, seq=52, stamp=clock.now), KEY), k) is None
    assert box.accept(encode(state(incarnation=1, seq=51, stamp=NOW + 2.5), KEY), k) is None
    assert box.drops == {"conflict": 22, "replayed": 1}
    assert_counted(box, 26)


def test_forget_releases_id_but_remembers_seq() -> None:
    clock = FakeClock()
    box = inbox(clock)
    k = state_key(SWARM, 3)
    old = encode(state(incarnation=1, seq=9), KEY)
    assert box.accept(old, k) is not None
    box.forget(3)
    box.forget(8)  # never heard: nothing to do
    assert 3 not in box.last and 3 not in box.heard_at
    assert box.accept(old, k) is None
    assert box.drops == {"replayed": 1}
    # A new incarnation need not wait for claim_timeout after a forget.
    new = state(incarnation=2, seq=1)
    assert box.accept(encode(new, KEY), k) == new


def test_drop_order_is_cheapest_first() -> None:
    box = inbox()
    # Garbage on a foreign key: refused by the key before any crypto.
    assert box.accept(b"junk", "other/key") is None
    # Out of range and stale and forged: unauthenticated wins.
    assert box.accept(encode(state(x=math.nan, stamp=0.0), OTHER), state_key(SWARM, 3)) is None
    # Out of range and stale: out_of_range (the range check runs first).
    assert box.accept(encode(state(x=1e9, stamp=0.0), KEY), state_key(SWARM, 3)) is None
    assert box.drops == {"wrong_key": 1, "unauthenticated": 1, "out_of_range": 1}


def test_accept_survives_a_broken_clock() -> None:
    def clock() -> float:
        raise RuntimeError("no clock")

    box = Inbox(KEY, swarm=SWARM, max_robots=4, clock=clock)
    assert box.accept(encode(state(), KEY), state_key(SWARM, 3)) is None
    assert box.drops == {"malformed": 1}


@settings(max_examples=300)
@given(st.binary(max_size=200), st.sampled_from([state_key(SWARM, 3), center_key(SWARM)]))
def test_random_bytes_never_raise_nor_pass(data: bytes, key_expr: str) -> None:
    box = inbox()
    assert box.accept(data, key_expr) is None
    assert_counted(box, 1)


@given(st.binary(), st.text())
def test_random_key_expressions_never_raise(data: bytes, key_expr: str) -> None:
    box = inbox()
    assert box.accept(data, key_expr) is None
    assert box.accept(encode(state(), KEY), key_expr) is None or key_expr == state_key(SWARM, 3)
    assert_counted(box, 2)


@given(st.integers(0, m.STATE_SIZE - 1), st.binary(min_size=1, max_size=64))
def test_truncated_or_extended_never_pass(cut: int, extra: bytes) -> None:
    box = inbox()
    data = encode(state(), KEY)
    k = state_key(SWARM, 3)
    assert box.accept(data[:cut], k) is None
    assert box.accept(data + extra, k) is None
    assert box.accept(data[:cut] + extra, k) is None or data[:cut] + extra == data
    assert box.accepted <= 1
    assert_counted(box, 3)


@pytest.mark.parametrize(
    "kw",
    [
        {"max_robots": 0},
        {"max_robots": 65537},
        {"max_robots": 2.0},
        {"swarm": "a b"},
        {"max_range": 0.0},
        {"max_speed": math.nan},
        {"max_age": -1.0},
        {"claim_timeout": math.inf},
        {"origin": (0.0, math.nan)},
        {"origin": (1.0,)},
    ],
)
def test_inbox_arguments_validated(kw: dict[str, object]) -> None:
    with pytest.raises(InvalidInput):
        inbox(**kw)  # type: ignore[arg-type]


def test_inbox_needs_a_swarm_key() -> None:
    with pytest.raises(InvalidInput, match="SwarmKey"):
        Inbox(b"k" * 32, swarm=SWARM, max_robots=3)  # type: ignore[arg-type]
