"""Stand-ins for what the runtime's receivers ask of Zenoh: a sample and a session whose
callbacks the test calls itself (no network, no timing)."""

from __future__ import annotations

from typing import Any


class Sample:
    """A Zenoh sample: its key expression, kind (PUT, or DELETE for a withdrawn token) and
    payload."""

    def __init__(self, key: str, payload: bytes = b"", kind: str = "SampleKind.PUT") -> None:
        self.key_expr, self.kind = key, kind
        self.payload = type("P", (), {"to_bytes": lambda _self: payload})()


class FakeSession:
    """What SwarmRecorder asks of a Zenoh session: the first subscriber's callback is
    ``on_sample``, the liveliness subscriber's ``on_token``."""

    def __init__(self) -> None:
        self.on_sample: Any = None
        self.on_token: Any = None

    def declare_subscriber(self, _pattern: str, cb: Any, **_: Any) -> Any:
        if self.on_sample is None:
            self.on_sample = cb
        else:
            self.on_token = cb
        return type("Sub", (), {"undeclare": lambda _self: None})()

    def liveliness(self) -> FakeSession:
        return self
