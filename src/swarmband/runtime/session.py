"""Zenoh sessions of the runtime: peer mode, no multicast scouting, explicit endpoints.

Every process of a swarm opens a peer session. The launcher's listens on one loopback port and
every agent connects to it; Zenoh's gossip then connects the peers to each other, so messages
go peer to peer and no broker is needed (the launcher can leave first). Multicast scouting is
off: a run never announces itself beyond the endpoints it was given.

Only holders of the swarm key join: every session runs Zenoh's own user-password
authentication (``transport/auth/usrpwd``) with the user :data:`~.auth.ZENOH_USER` and the
password the key derives for the swarm (:meth:`~.auth.SwarmKey.zenoh_password`). Every peer
listens (gossip connects peers to each other), so every session both presents those
credentials and accepts only them: its dictionary file, written for the moment Zenoh reads it
(at open) into a private temporary folder, mode 600, and removed once the session is open. A
process without them reaches no peer: its connection is refused during Zenoh's handshake,
before any of its declarations, liveliness tokens or messages are seen.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

from swarmband.errors import InvalidInput
from swarmband.runtime.auth import ZENOH_USER, SwarmKey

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


def config(
    listen: list[str], connect: list[str], *, key: SwarmKey, swarm: str, dictionary: str | None
) -> Any:
    """A ``zenoh.Config`` for a peer of swarm ``swarm`` that listens on ``listen``, connects to
    ``connect`` and authenticates with the credentials ``key`` derives for the swarm.

    Args:
        dictionary: the path of the user-password dictionary its listeners accept (see
            :func:`write_dictionary`); None: none (a session that listens then accepts nobody).
    """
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
    c.insert_json5("transport/auth/usrpwd/user", json.dumps(ZENOH_USER))
    c.insert_json5("transport/auth/usrpwd/password", json.dumps(key.zenoh_password(swarm)))
    if dictionary is not None:
        c.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(dictionary))
    return c


def write_dictionary(folder: Path, key: SwarmKey, swarm: str) -> Path:
    """Zenoh's user-password dictionary (``user:password`` a line) holding the swarm's one
    user, as a new file of ``folder`` readable by its owner only (mode 600)."""
    path = folder / "zenoh-users"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(f"{ZENOH_USER}:{key.zenoh_password(swarm)}\n")
    return path


def open_session(listen: list[str], connect: list[str], *, key: SwarmKey, swarm: str) -> Any:
    """An open ``zenoh.Session`` of swarm ``swarm``, authenticated with ``key`` (see
    :func:`config` and the module docstring).

    Raises:
        InvalidInput: a malformed endpoint, or Zenoh could not listen or connect (the port is
            taken, nobody listens there).
    """
    import zenoh

    folder = Path(tempfile.mkdtemp(prefix="swarmband-zenoh-"))  # mode 700, this user's
    try:
        dictionary = write_dictionary(folder, key, swarm)
        cfg = config(listen, connect, key=key, swarm=swarm, dictionary=str(dictionary))
        return zenoh.open(cfg)  # reads the dictionary now: it is not needed afterwards
    except zenoh.ZError as e:
        where = ", ".join(listen + connect)
        raise InvalidInput(f"zenoh could not open a session on {where}: {e}") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
