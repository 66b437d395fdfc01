"""The swarm key: one shared secret that signs every message of a swarm (HMAC-SHA256).

Every process of a swarm (the robot agents, the centre publisher, the recorder) holds the same
:class:`SwarmKey`; :mod:`swarmband.runtime.messages` appends ``key.tag(bytes)`` to each message
and a receiver drops any message whose tag does not verify. Signed, not encrypted: anyone on the
network can read the messages, only holders of the key can write them.

Where the key comes from, and where it never does:

- a file (:meth:`SwarmKey.from_file`) holding raw bytes or hex, or
- the environment (:meth:`SwarmKey.from_env`): ``SWARMBAND_SWARM_KEY`` (hex or text) or
  ``SWARMBAND_SWARM_KEY_FILE`` (a path to such a file).

Never from a command-line argument: ``/proc/<pid>/cmdline`` (and ``ps``) show every process's
arguments to every user of the machine, whereas ``/proc/<pid>/environ`` is readable by the
process's own user only. The command line takes a key *file* path instead.

A key file's permissions are not checked (a group-readable file is not refused and draws no
warning): keep it ``chmod 600``; :meth:`SwarmKey.write_file` creates files that way.

The key also keeps strangers off the swarm's Zenoh network: :meth:`SwarmKey.zenoh_password`
derives the password of Zenoh's own user-password authentication from it (HKDF-SHA256), so
every holder of the key, and only a holder, can open a session with the swarm's peers
(:mod:`swarmband.runtime.session`).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.hmac import HMAC
from cryptography.hazmat.primitives.kdf.hkdf import HKDF

from swarmband.errors import InvalidInput

#: The fewest secret bytes a key may have (128 bits); :meth:`SwarmKey.generate` makes 32.
MIN_KEY_BYTES = 16
#: Bytes of an HMAC-SHA256 tag.
TAG_BYTES = 32
#: The environment variable holding the key itself (hex, or any text of >= 16 bytes).
ENV_KEY = "SWARMBAND_SWARM_KEY"
#: The environment variable holding the path of a key file.
ENV_KEY_FILE = "SWARMBAND_SWARM_KEY_FILE"

#: The user name every process of a swarm presents to Zenoh's user-password authentication.
ZENOH_USER = "swarmband"
#: HKDF's ``info`` for the Zenoh password, before the swarm's name (a label of its own, so the
#: password is no message tag: every message starts with ``b"SB"``).
ZENOH_PASSWORD_INFO = b"swarmband/v1 zenoh usrpwd\0"

_HEX = re.compile(rb"(?:[0-9A-Fa-f]{2})+")


def _parse_secret(content: bytes) -> bytes:
    """Key material from a file's or variable's content: hex if it is all hex digits, else raw.

    Surrounding whitespace is stripped first (a trailing newline from an editor or ``echo``).
    Content made of an even number of hex digits is read as hex, anything else as the bytes
    themselves, so every reader of the same content derives the same key.
    """
    content = content.strip()
    if _HEX.fullmatch(content):
        return bytes.fromhex(content.decode("ascii"))
    return content


class SwarmKey:
    """A swarm's shared secret (at least 16 bytes) and the HMAC-SHA256 tags made with it.

    ``repr`` and ``str`` show only the length and :attr:`fingerprint`, never the secret.
    """

    __slots__ = ("_hmac", "_secret")

    def __init__(self, secret: bytes) -> None:
        if not isinstance(secret, bytes | bytearray | memoryview):
            raise InvalidInput(f"a swarm key must be bytes, got {type(secret).__name__}")
        secret = bytes(secret)
        if len(secret) < MIN_KEY_BYTES:
            raise InvalidInput(
                f"a swarm key must have at least {MIN_KEY_BYTES} bytes "
                f"({2 * MIN_KEY_BYTES} hex digits), got {len(secret)}"
            )
        self._secret = secret
        # Keyed once; each tag copies it, which skips the key schedule per message.
        self._hmac = HMAC(secret, hashes.SHA256())

    @classmethod
    def generate(cls) -> SwarmKey:
        """A fresh random key of 32 bytes from the operating system's CSPRNG."""
        return cls(os.urandom(32))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> SwarmKey:
        """The key in file ``path``: raw bytes or hex digits, surrounding whitespace stripped.

        Content of an even number of hex digits is hex (64 digits: a 32-byte key); anything else
        is taken as the raw bytes. The file's permissions are not checked. Raises
        :class:`InvalidInput` naming the file when it cannot be read or holds too short a key.
        """
        try:
            content = Path(path).read_bytes()
        except OSError as err:
            raise InvalidInput(
                f"swarm key file {os.fspath(path)!r}: cannot read it ({err.strerror or err})"
            ) from None
        try:
            return cls(_parse_secret(content))
        except InvalidInput as err:
            raise InvalidInput(f"swarm key file {os.fspath(path)!r}: {err}") from None

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> SwarmKey:
        """The key from ``SWARMBAND_SWARM_KEY`` (hex or text) or ``SWARMBAND_SWARM_KEY_FILE``.

        ``environ`` defaults to ``os.environ``. An empty variable counts as unset. Exactly one
        of the two must be set: neither, or both, raises :class:`InvalidInput` naming both.
        """
        env = os.environ if environ is None else environ
        value = env.get(ENV_KEY, "")
        path = env.get(ENV_KEY_FILE, "")
        if value and path:
            raise InvalidInput(f"set one of {ENV_KEY} and {ENV_KEY_FILE}, not both")
        if path:
            return cls.from_file(path)
        if value:
            try:
                return cls(_parse_secret(value.encode("utf-8")))
            except InvalidInput as err:
                raise InvalidInput(f"environment variable {ENV_KEY}: {err}") from None
        raise InvalidInput(
            f"no swarm key: set {ENV_KEY} (hex or text) or {ENV_KEY_FILE} (a key file's path)"
        )

    @property
    def fingerprint(self) -> str:
        """8 hex digits identifying the key (a hash of it) for logs; reveals nothing usable."""
        return hashlib.sha256(b"swarmband key fingerprint\0" + self._secret).hexdigest()[:8]

    def hex(self) -> str:
        """The secret as hex, e.g. for a child process's ``SWARMBAND_SWARM_KEY``; never log it."""
        return self._secret.hex()

    def write_file(self, path: str | os.PathLike[str]) -> None:
        """Write the key as hex to a new file ``path`` readable by its owner only (mode 600).

        Refuses (``FileExistsError``) to replace an existing file.
        """
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(self._secret.hex() + "\n")

    def zenoh_password(self, swarm: str) -> str:
        """The password of swarm ``swarm``'s processes in Zenoh's user-password
        authentication (user :data:`ZENOH_USER`): HKDF-SHA256 (RFC 5869) of the key, no salt,
        ``info`` = :data:`ZENOH_PASSWORD_INFO` + the swarm's name in UTF-8, 32 bytes, as 64
        hex digits. Every holder of the key derives the same on any machine; another swarm's
        name gives another password, so swarms sharing a key still cannot connect."""
        info = ZENOH_PASSWORD_INFO + swarm.encode("utf-8")
        return HKDF(algorithm=hashes.SHA256(), length=32, salt=None, info=info).derive(
            self._secret
        ).hex()

    def tag(self, data: bytes) -> bytes:
        """The 32-byte HMAC-SHA256 tag of ``data``."""
        h = self._hmac.copy()
        h.update(data)
        return h.finalize()

    def verify(self, data: bytes, tag: bytes) -> bool:
        """Whether ``tag`` is the tag of ``data``, compared in constant time."""
        h = self._hmac.copy()
        h.update(data)
        try:
            h.verify(tag)
        except InvalidSignature:
            return False
        return True

    def __repr__(self) -> str:
        return f"SwarmKey(<{len(self._secret)} bytes, fingerprint {self.fingerprint}>)"

    __str__ = __repr__

    def __reduce__(self) -> tuple[object, ...]:
        # Pickling would copy the secret into wherever the pickle goes (a log, a queue, a
        # file): refuse it, so that a key crosses to another process only by file or env.
        raise TypeError("a SwarmKey is not picklable; pass it by key file or environment")


__all__ = ["ENV_KEY", "ENV_KEY_FILE", "MIN_KEY_BYTES", "TAG_BYTES", "ZENOH_USER", "SwarmKey"]
