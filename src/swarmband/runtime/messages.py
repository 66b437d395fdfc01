"""The runtime's wire format and Zenoh key expressions (protocol version 1); no networking.

Key expressions, all under ``swarmband/v1/<swarm>/`` so that a new protocol version lives beside
the old one on the same routers instead of confusing its receivers:

=========================================  ====================================================
``swarmband/v1/<swarm>/robot/<id>/state``  a robot's :class:`RobotState` (:func:`state_key`)
``swarmband/v1/<swarm>/center``            the formation centre's :class:`CenterState`
``swarmband/v1/<swarm>/clock``             the simulated clock's :class:`ClockTick`
``swarmband/v1/<swarm>/robot/<id>/ack``    a robot's :class:`StepAck` on the simulated clock
``swarmband/v1/<swarm>/alive/<id>``        a robot's liveliness token (:func:`alive_key`)
``swarmband/v1/<swarm>/alive/*``           every liveliness token (:func:`alive_pattern`)
``swarmband/v1/<swarm>/**``                everything of the swarm (:func:`swarm_pattern`)
=========================================  ====================================================

The clock and the acknowledgements exist only under the simulated clock (``--clock sim``,
:mod:`.clock`): the launcher publishes step k, every agent acknowledges it once it has driven.

``<swarm>`` is 1 to 64 letters, digits, ``-`` or ``_`` (no Zenoh wildcard or separator can
appear), ``<id>`` the robot's decimal id, ``0 <= id < 2**16``, written without leading zeros.

Wire format: little-endian, no padding, fixed length per kind; every message ends in the
HMAC-SHA256 tag (:meth:`SwarmKey.tag`) of all the bytes before it.

Robot state, kind 1, 94 bytes:

======  ====  ===========  ==========================================================
offset  size  field        meaning
======  ====  ===========  ==========================================================
0       2     magic        ``b"SB"``
2       1     version      u8, :data:`PROTOCOL_VERSION` (1)
3       1     kind         u8, 1
4       2     robot        u16, the robot's id
6       8     incarnation  u64, random, picked once per agent process
14      8     seq          u64, counts up by one per message of this incarnation
22      8     stamp        f64, seconds since the epoch on the sender's clock
30      8     x            f64, metres, world frame
38      8     y            f64, metres
46      8     heading      f64, radians
54      8     speed        f64, metres per second
62      32    tag          HMAC-SHA256 of bytes 0..61
======  ====  ===========  ==========================================================

Centre state, kind 2, 92 bytes:

======  ====  ===========  ==========================================================
offset  size  field        meaning
======  ====  ===========  ==========================================================
0       2     magic        ``b"SB"``
2       1     version      u8, 1
3       1     kind         u8, 2
4       8     seq          u64, counts up per message
12      8     stamp        f64, seconds since the epoch on the sender's clock
20      8     x            f64, metres: the formation centre
28      8     y            f64, metres
36      8     vx           f64, metres per second: the centre's velocity
44      8     vy           f64, metres per second
52      8     phi          f64, radians: the formation's heading
60      32    tag          HMAC-SHA256 of bytes 0..59
======  ====  ===========  ==========================================================

Clock tick, kind 3, 60 bytes (published by the launcher under ``--clock sim``):

======  ====  ===========  ==========================================================
offset  size  field        meaning
======  ====  ===========  ==========================================================
0       2     magic        ``b"SB"``
2       1     version      u8, 1
3       1     kind         u8, 3
4       8     seq          u64, counts up per tick (seeded from the wall clock)
12      8     step         u64, the control step k every agent is to take now
20      8     t            f64, scenario seconds of step k
28      32    tag          HMAC-SHA256 of bytes 0..27
======  ====  ===========  ==========================================================

Step acknowledgement, kind 4, 118 bytes (an agent under ``--clock sim``):

======  ====  ===========  ==========================================================
offset  size  field        meaning
======  ====  ===========  ==========================================================
0       2     magic        ``b"SB"``
2       1     version      u8, 1
3       1     kind         u8, 4
4       2     robot        u16, the robot's id
6       8     incarnation  u64, as in its states
14      8     seq          u64, counts up by one per message of this incarnation
22      8     stamp        f64, the sender's clock (scenario seconds under the sim clock)
30      8     step         u64, the step it is ready for: every step below is done
38      8     x            f64, metres: its true pose at that step (what is recorded)
46      8     y            f64, metres
54      8     heading      f64, radians
62      8     speed        f64, metres per second
70      8     heard        u64, :func:`~.clock.digest` of the peers it hears
78      8     ready        u64, the digest of those it has all it needs from for that step
86      32    tag          HMAC-SHA256 of bytes 0..85
======  ====  ===========  ==========================================================

:func:`decode` reads only the 4 header bytes (they pick the layout) and the length before the
tag is verified; nothing else of an unauthenticated message is unpacked. The swarm name is not
part of the signed bytes: give each swarm its own key (see docs/runtime.md).
"""

from __future__ import annotations

import operator
import re
import struct
from dataclasses import dataclass
from typing import Any, NamedTuple

from swarmband.errors import InvalidInput
from swarmband.runtime.auth import TAG_BYTES, SwarmKey

#: The wire format's version; also the ``v1`` of every key expression.
PROTOCOL_VERSION = 1
#: The first two bytes of every message.
MAGIC = b"SB"
#: The kind byte of a :class:`RobotState` and of a :class:`CenterState`.
KIND_STATE = 1
KIND_CENTER = 2
#: The kind byte of a :class:`ClockTick` and of a :class:`StepAck` (the simulated clock).
KIND_CLOCK = 3
KIND_ACK = 4
#: Robot ids are ``0 <= id < MAX_ROBOT_ID``: they travel as u16.
MAX_ROBOT_ID = 2**16
#: The leading part of every key expression of this protocol version.
KEY_PREFIX = f"swarmband/v{PROTOCOL_VERSION}"

_U64 = 2**64
_HEADER = struct.Struct("<2sBB")
_STATE_BODY = struct.Struct("<HQQddddd")
_CENTER_BODY = struct.Struct("<Qdddddd")
_CLOCK_BODY = struct.Struct("<QQd")
_ACK_BODY = struct.Struct("<HQQdQddddQQ")
#: Bytes of the header (magic, version, kind).
HEADER_SIZE = _HEADER.size
#: Total bytes of an encoded :class:`RobotState` (94) and :class:`CenterState` (92).
STATE_SIZE = HEADER_SIZE + _STATE_BODY.size + TAG_BYTES
CENTER_SIZE = HEADER_SIZE + _CENTER_BODY.size + TAG_BYTES
#: Total bytes of an encoded :class:`ClockTick` (60) and :class:`StepAck` (118).
CLOCK_SIZE = HEADER_SIZE + _CLOCK_BODY.size + TAG_BYTES
ACK_SIZE = HEADER_SIZE + _ACK_BODY.size + TAG_BYTES
_SIZES = {KIND_STATE: STATE_SIZE, KIND_CENTER: CENTER_SIZE, KIND_CLOCK: CLOCK_SIZE,
          KIND_ACK: ACK_SIZE}  # fmt: skip

_SWARM_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")
# A robot id in a key: decimal, no sign, no leading zero (one spelling per id), <= 5 digits.
_ROBOT_ID = re.compile(r"0|[1-9][0-9]{0,4}")


# --- key expressions -------------------------------------------------------------------------


def _short_repr(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def validate_swarm(swarm: str) -> str:
    """``swarm`` if it is a valid swarm name (1..64 letters, digits, '-', '_'), else raises."""
    if not isinstance(swarm, str) or not _SWARM_NAME.fullmatch(swarm):
        raise InvalidInput(
            f"swarm name {_short_repr(swarm)} is not allowed: "
            "use 1 to 64 letters, digits, '-' or '_'"
        )
    return swarm


def validate_robot(robot: int) -> int:
    """``robot`` as an int if it is a valid robot id (an integer, 0 <= id < 2**16), else raises."""
    try:
        if isinstance(robot, bool):  # True is an int, but never a robot id
            raise TypeError
        rid = operator.index(robot)
    except TypeError:
        rid = -1
    if not 0 <= rid < MAX_ROBOT_ID:
        raise InvalidInput(
            f"robot id {_short_repr(robot)} is not allowed: use an integer 0 <= id < {MAX_ROBOT_ID}"
        )
    return rid


def _key(swarm: str, tail: str, robot: Any = None) -> str:
    """``swarmband/v1/<swarm>/<tail>``, the swarm name checked first, then the robot id that
    stands for ``{id}`` in ``tail``."""
    head = f"{KEY_PREFIX}/{validate_swarm(swarm)}/"
    return head + (tail.format(id=validate_robot(robot)) if "{id}" in tail else tail)


def state_key(swarm: str, robot: int) -> str:
    """``swarmband/v1/<swarm>/robot/<id>/state``: where robot ``robot`` publishes its state."""
    return _key(swarm, "robot/{id}/state", robot)


def center_key(swarm: str) -> str:
    """``swarmband/v1/<swarm>/center``: where the formation centre is published."""
    return _key(swarm, "center")


def clock_key(swarm: str) -> str:
    """``swarmband/v1/<swarm>/clock``: where the simulated clock's ticks are published."""
    return _key(swarm, "clock")


def ack_key(swarm: str, robot: int) -> str:
    """``swarmband/v1/<swarm>/robot/<id>/ack``: where robot ``robot`` acknowledges a step."""
    return _key(swarm, "robot/{id}/ack", robot)


def alive_key(swarm: str, robot: int) -> str:
    """``swarmband/v1/<swarm>/alive/<id>``: robot ``robot``'s liveliness token."""
    return _key(swarm, "alive/{id}", robot)


def alive_pattern(swarm: str) -> str:
    """``swarmband/v1/<swarm>/alive/*``: the liveliness tokens of every robot of ``swarm``."""
    return _key(swarm, "alive/*")


def swarm_pattern(swarm: str) -> str:
    """``swarmband/v1/<swarm>/**``: every key expression of ``swarm``."""
    return _key(swarm, "**")


class ParsedKey(NamedTuple):
    """A key expression of this protocol, taken apart by :func:`parse_key`."""

    swarm: str
    #: "state", "center", "alive", "clock" or "ack".
    kind: str
    #: The robot id of a "state", "ack" or "alive" key; None for "center" and "clock".
    robot: int | None


def parse_key(key: str) -> ParsedKey | None:
    """The swarm, kind and robot of a concrete key expression; None for any other string.

    Only the exact spellings the functions above produce are recognised (no wildcards, no
    leading zeros, no trailing '/'); never raises.
    """
    if not isinstance(key, str):
        return None
    parts = key.split("/")
    if len(parts) < 4 or f"{parts[0]}/{parts[1]}" != KEY_PREFIX:
        return None
    swarm, rest = parts[2], parts[3:]
    if not _SWARM_NAME.fullmatch(swarm):
        return None
    if rest in (["center"], ["clock"]):
        return ParsedKey(swarm, rest[0], None)
    if len(rest) == 3 and rest[0] == "robot" and rest[2] in ("state", "ack"):
        kind, text = rest[2], rest[1]
    elif len(rest) == 2 and rest[0] == "alive":
        kind, text = "alive", rest[1]
    else:
        return None
    if not _ROBOT_ID.fullmatch(text) or int(text) >= MAX_ROBOT_ID:
        return None
    return ParsedKey(swarm, kind, int(text))


def robot_of_key(key: str) -> int | None:
    """The robot id of a state, ack or alive key expression (any swarm); None for anything
    else."""
    parsed = parse_key(key)
    return None if parsed is None else parsed.robot


# --- messages --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RobotState:
    """One robot's state as it broadcasts it.

    ``incarnation`` is a random u64 the agent process picks at start (a restarted robot has a
    new one); ``seq`` counts up per message of that incarnation; ``stamp`` is ``time.time()``
    on the sender. Position in metres, heading in radians, speed in metres per second.
    """

    robot: int
    incarnation: int
    seq: int
    stamp: float
    x: float
    y: float
    heading: float
    speed: float


@dataclass(frozen=True, slots=True)
class CenterState:
    """The formation centre (metres), its velocity (m/s) and the formation's heading (rad)."""

    seq: int
    stamp: float
    x: float
    y: float
    vx: float
    vy: float
    phi: float


@dataclass(frozen=True, slots=True)
class ClockTick:
    """Step ``step`` of the simulated clock, at ``t`` scenario seconds; ``seq`` counts up per
    tick."""

    seq: int
    step: int
    t: float


@dataclass(frozen=True, slots=True)
class StepAck:
    """Robot ``robot`` has done every step below ``step``; its true pose at ``step`` (what the
    recorder keeps), the :func:`~.clock.digest` of the peers it hears (``heard``) and of those
    whose state of ``step`` it has where the step needs one (``ready``). ``incarnation`` and
    ``seq`` as in :class:`RobotState`; ``stamp`` is the sender's clock."""

    robot: int
    incarnation: int
    seq: int
    stamp: float
    step: int
    x: float
    y: float
    heading: float
    speed: float
    heard: int
    ready: int


Message = RobotState | CenterState | ClockTick | StepAck


class BadMessage(Exception):
    """A message :func:`decode` refuses; ``kind`` is "malformed", "version" or "unauthenticated"."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(kind, detail)
        self.kind = kind
        self.detail = detail

    def __str__(self) -> str:
        return f"{self.kind}: {self.detail}"


def _check_u64(name: str, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < _U64:
        raise InvalidInput(f"{name} {_short_repr(value)} is not allowed: use an integer 0..2**64-1")


def encode(msg: Message, key: SwarmKey) -> bytes:
    """The signed wire bytes of ``msg`` (layout in the module docstring).

    Integer fields are checked (robot id, u64 ranges) and raise :class:`InvalidInput`; float
    fields are sent as they are (NaN included): judging them is the receiver's job.
    """
    try:
        if isinstance(msg, RobotState):
            validate_robot(msg.robot)
            _check_u64("incarnation", msg.incarnation)
            _check_u64("seq", msg.seq)
            body = _HEADER.pack(MAGIC, PROTOCOL_VERSION, KIND_STATE) + _STATE_BODY.pack(
                msg.robot, msg.incarnation, msg.seq, msg.stamp, msg.x, msg.y, msg.heading, msg.speed
            )
        elif isinstance(msg, CenterState):
            _check_u64("seq", msg.seq)
            body = _HEADER.pack(MAGIC, PROTOCOL_VERSION, KIND_CENTER) + _CENTER_BODY.pack(
                msg.seq, msg.stamp, msg.x, msg.y, msg.vx, msg.vy, msg.phi
            )
        elif isinstance(msg, ClockTick):
            _check_u64("seq", msg.seq)
            _check_u64("step", msg.step)
            body = _HEADER.pack(MAGIC, PROTOCOL_VERSION, KIND_CLOCK) + _CLOCK_BODY.pack(
                msg.seq, msg.step, msg.t
            )
        elif isinstance(msg, StepAck):
            validate_robot(msg.robot)
            for name in ("incarnation", "seq", "step", "heard", "ready"):
                _check_u64(name, getattr(msg, name))
            body = _HEADER.pack(MAGIC, PROTOCOL_VERSION, KIND_ACK) + _ACK_BODY.pack(
                msg.robot, msg.incarnation, msg.seq, msg.stamp, msg.step, msg.x, msg.y,
                msg.heading, msg.speed, msg.heard, msg.ready,
            )  # fmt: skip
        else:
            raise InvalidInput(
                "can only encode a RobotState, CenterState, ClockTick or StepAck, "
                f"got {type(msg).__name__}"
            )
    except struct.error as err:  # a float field that is no number
        raise InvalidInput(f"cannot encode {type(msg).__name__}: {err}") from None
    return body + key.tag(body)


def decode(data: bytes | bytearray | memoryview, key: SwarmKey) -> Message:
    """The message in ``data``, verified with ``key``; raises :class:`BadMessage`.

    Order: length and magic ("malformed"), version ("version"), kind and the kind's exact
    length ("malformed"), then the tag ("unauthenticated"); only then are the fields unpacked.
    The numbers are not judged here (NaN decodes): :class:`~swarmband.runtime.inbox.Inbox` does.
    """
    if isinstance(data, bytearray | memoryview):
        data = bytes(data)
    if not isinstance(data, bytes):
        raise BadMessage("malformed", f"expected bytes, got {type(data).__name__}")
    if len(data) < HEADER_SIZE or data[:2] != MAGIC:
        raise BadMessage("malformed", "no swarmband header")
    version, kind = data[2], data[3]
    if version != PROTOCOL_VERSION:
        raise BadMessage("version", f"protocol version {version}, expected {PROTOCOL_VERSION}")
    size = _SIZES.get(kind)
    if size is None:
        raise BadMessage("malformed", f"unknown message kind {kind}")
    if len(data) != size:
        raise BadMessage("malformed", f"kind {kind} has {size} bytes, got {len(data)}")
    if not key.verify(data[:-TAG_BYTES], data[-TAG_BYTES:]):
        raise BadMessage("unauthenticated", "tag does not verify with this swarm key")
    if kind == KIND_STATE:
        return RobotState(*_STATE_BODY.unpack_from(data, HEADER_SIZE))
    if kind == KIND_CLOCK:
        return ClockTick(*_CLOCK_BODY.unpack_from(data, HEADER_SIZE))
    if kind == KIND_ACK:
        return StepAck(*_ACK_BODY.unpack_from(data, HEADER_SIZE))
    return CenterState(*_CENTER_BODY.unpack_from(data, HEADER_SIZE))


__all__ = [
    "ACK_SIZE",
    "CENTER_SIZE",
    "CLOCK_SIZE",
    "HEADER_SIZE",
    "KEY_PREFIX",
    "KIND_ACK",
    "KIND_CENTER",
    "KIND_CLOCK",
    "KIND_STATE",
    "MAGIC",
    "MAX_ROBOT_ID",
    "PROTOCOL_VERSION",
    "STATE_SIZE",
    "BadMessage",
    "CenterState",
    "ClockTick",
    "Message",
    "ParsedKey",
    "RobotState",
    "StepAck",
    "ack_key",
    "alive_key",
    "alive_pattern",
    "center_key",
    "clock_key",
    "decode",
    "encode",
    "parse_key",
    "robot_of_key",
    "state_key",
    "swarm_pattern",
    "validate_robot",
    "validate_swarm",
]
