"""Zenoh sessions of the runtime: peer mode, no multicast scouting, explicit endpoints.

Every process of a swarm opens a peer session. The launcher's listens on one loopback port and
every agent connects to it; Zenoh's gossip then connects the peers to each other, so messages
go peer to peer and no broker is needed (the launcher can leave first). Multicast scouting is
off: a run never announces itself beyond the endpoints it was given.
"""

from __future__ import annotations

import json
import re
from typing import Any

from swarmband.errors import InvalidInput

_ENDPOINT = re.compile(r"^(tcp|udp|quic|tls)/[^/\s]+:\d{1,5}$")
_LOOPBACK = re.compile(r"^(tcp|udp|quic|tls)/(127\.\d+\.\d+\.\d+|localhost|\[::1\]):\d{1,5}$")


def check_endpoint(endpoint: str, *, loopback: bool = False) -> str:
    """A Zenoh endpoint such as ``tcp/127.0.0.1:7447``.

    Raises:
        InvalidInput: a malformed endpoint, or (with ``loopback``) one off this machine.
    """
    if not _ENDPOINT.match(endpoint):
        raise InvalidInput(
            f"endpoint {endpoint!r} is not allowed: write PROTOCOL/HOST:PORT, "
            "e.g. tcp/127.0.0.1:7447"
        )
    if loopback and not _LOOPBACK.match(endpoint):
        raise InvalidInput(f"endpoint {endpoint!r} is not allowed: must be on loopback (127.x)")
    return endpoint


def config(listen: list[str], connect: list[str]) -> Any:
    """A ``zenoh.Config`` for a peer that listens on ``listen`` and connects to ``connect``."""
    import zenoh

    for e in (*listen, *connect):
        check_endpoint(e)
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", json.dumps(listen))
    c.insert_json5("connect/endpoints", json.dumps(connect))
    c.insert_json5("scouting/multicast/enabled", "false")
    # A peer that starts before the launcher listens keeps trying, briefly.
    c.insert_json5("connect/timeout_ms", "10000")
    return c


def open_session(listen: list[str], connect: list[str]) -> Any:
    """An open ``zenoh.Session`` (see :func:`config`).

    Raises:
        InvalidInput: a malformed endpoint, or Zenoh could not listen or connect (the port is
            taken, nobody listens there).
    """
    import zenoh

    try:
        return zenoh.open(config(listen, connect))
    except zenoh.ZError as e:
        where = ", ".join(listen + connect)
        raise InvalidInput(f"zenoh could not open a session on {where}: {e}") from None
