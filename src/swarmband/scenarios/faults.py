"""The faults a run of processes injects (``[faults]`` of a scenario, ``swarmband swarm``'s
flags): agents killed, partitions of the radio, bad-message floods. Their texts and parsers;
``swarmband.runtime`` carries them out."""

from __future__ import annotations

import re
from dataclasses import dataclass

from swarmband.errors import InvalidInput

#: A number as the fault texts write it: digits, with a decimal part or not.
_NUM = r"\d+(?:\.\d+)?|\.\d+"


@dataclass(frozen=True)
class Kill:
    """At scenario time ``time`` (s), SIGKILL ``fraction`` of the agents still running."""

    fraction: float
    time: float

    @staticmethod
    def parse(text: str, where: str = "--kill") -> Kill:
        """``"30%@60"``: 30 % of the running agents at t = 60 s.

        Raises:
            InvalidInput: a malformed text, or a share outside (0, 100] %.
        """
        m = re.fullmatch(rf"\s*({_NUM})\s*%\s*@\s*({_NUM})\s*", text)
        if not m:
            raise InvalidInput(
                f"{where} {text!r} is not allowed: write PERCENT%@TIME, e.g. 30%@60 "
                "(30 % of the agents at t = 60 s)"
            )
        share, t = float(m.group(1)), float(m.group(2))
        if not (0 < share <= 100):
            raise InvalidInput(f"{where} {text!r}: the share must be in (0, 100] %")
        return Kill(share / 100.0, t)


@dataclass(frozen=True)
class Attack:
    """From scenario time ``time`` (s), a process sends ``count`` messages of each kind of
    :data:`ATTACK_KINDS` into the swarm, spread over ``spread`` seconds."""

    count: int
    time: float
    spread: float = 5.0

    @staticmethod
    def parse(text: str, where: str = "--attack") -> Attack:
        """``"1000@20"``: 1000 of each bad kind from t = 20 s.

        Raises:
            InvalidInput: a malformed text.
        """
        m = re.fullmatch(rf"\s*(\d+)\s*@\s*({_NUM})\s*", text)
        if not m or int(m.group(1)) < 1:
            raise InvalidInput(
                f"{where} {text!r} is not allowed: write COUNT@TIME, e.g. 1000@20 "
                "(1000 messages of each bad kind from t = 20 s)"
            )
        return Attack(int(m.group(1)), float(m.group(2)))


@dataclass(frozen=True)
class Partition:
    """From ``start`` to ``end`` (scenario s) the robots of ``group`` and the rest (the centre
    publisher among them) hear nothing from each other."""

    group: frozenset[int]
    start: float
    end: float

    def splits(self, a: int, b: int, t: float) -> bool:
        """Whether a message from ``a`` to ``b`` is cut at time ``t``."""
        return self.start <= t < self.end and ((a in self.group) != (b in self.group))

    @staticmethod
    def parse(text: str, n: int, where: str = "--partition") -> Partition:
        """``"0-4@30-50"``: robots 0..4 cut off from the others from t = 30 s to 50 s
        (``"0,2,5@30-50"`` names robots one by one).

        Raises:
            InvalidInput: a malformed text, or a robot outside ``0..n-1``.
        """
        m = re.fullmatch(rf"\s*([\d,\s-]+)@\s*({_NUM})\s*-\s*({_NUM})\s*", text)
        if not m:
            raise InvalidInput(
                f"{where} {text!r} is not allowed: write ROBOTS@START-END, "
                "e.g. 0-4@30-50 (robots 0 to 4 cut off from t = 30 s to 50 s)"
            )
        group: set[int] = set()
        for part in m.group(1).split(","):
            part = part.strip()
            if not part:
                continue
            lo, _, hi = part.partition("-")
            try:
                a, b = int(lo), int(hi or lo)
            except ValueError:
                raise InvalidInput(f"{where} {text!r}: {part!r} is not a robot range") from None
            group.update(range(a, b + 1))
        start, end = float(m.group(2)), float(m.group(3))
        bad = sorted(i for i in group if not 0 <= i < n)
        if not group or bad:
            raise InvalidInput(
                f"{where} {text!r}: robots must be in 0..{n - 1}"
                + (f" (got {bad[0]})" if bad else "")
            )
        if not end > start:
            raise InvalidInput(f"{where} {text!r}: the end must come after the start")
        return Partition(frozenset(group), start, end)
