"""The ranges a swarm run accepts for its rate, time scale and radio faults: one home for the
command line (``swarmband swarm``, ``agent``, ``center``) and the library (``SwarmOptions``,
``AgentConfig``, ``Faults``).

The bounds keep a run meaningful, not merely finite: above 1000 control steps a second, or
1000 scenario seconds a wall second, an agent's period is shorter than one Zenoh round trip on
loopback, and a radio that holds each message a minute or more is no radio the paper's
controller can work with (a robot is timed out after ``comms.timeout``, Table III: 3 s).
"""

from __future__ import annotations

import math

from swarmband.errors import InvalidInput

#: Control steps per scenario second, at most (Hz).
MAX_RATE = 1000.0
#: Scenario seconds per wall second, at most.
MAX_TIME_SCALE = 1000.0
#: Seconds a message may be held on reception, at most.
MAX_LATENCY = 60.0


def _refuse(name: str, value: object, allowed: str) -> InvalidInput:
    # A flag reads "--rate 1e9", a parameter "rate = 1e9".
    said = f"{name} {value!r}" if name.startswith("-") else f"{name} = {value!r}"
    return InvalidInput(f"{said} is not allowed: must be in {allowed}")


def check_rate(rate: float, name: str = "rate") -> float:
    """``rate`` (Hz) if it is in (0, :data:`MAX_RATE`], else InvalidInput naming ``name``."""
    if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE):
        raise _refuse(name, rate, f"(0, {MAX_RATE:g}] (Hz)")
    return rate


def check_time_scale(scale: float, name: str = "time_scale") -> float:
    """``scale`` if it is in (0, :data:`MAX_TIME_SCALE`], else InvalidInput naming ``name``."""
    if not (math.isfinite(scale) and 0.0 < scale <= MAX_TIME_SCALE):
        raise _refuse(name, scale, f"(0, {MAX_TIME_SCALE:g}] (scenario seconds a second)")
    return scale


def check_pace(time_scale: float, rate: float | None) -> None:
    """A run's time scale and control rate (None: the scenario's 1 / sim.dt), each in its
    range (:func:`check_time_scale`, :func:`check_rate`)."""
    check_time_scale(time_scale)
    if rate is not None:
        check_rate(rate)


def check_latency(latency: float, name: str = "latency") -> float:
    """``latency`` (s) if it is in [0, :data:`MAX_LATENCY`], else InvalidInput naming ``name``."""
    if not (math.isfinite(latency) and 0.0 <= latency <= MAX_LATENCY):
        raise _refuse(name, latency, f"[0, {MAX_LATENCY:g}] (seconds)")
    return latency


def check_loss(loss: float, name: str = "loss") -> float:
    """``loss`` (a probability) if it is in [0, 1), else InvalidInput naming ``name``."""
    if not (math.isfinite(loss) and 0.0 <= loss < 1.0):
        raise _refuse(name, loss, "[0, 1) (a probability)")
    return loss


__all__ = [
    "MAX_LATENCY",
    "MAX_RATE",
    "MAX_TIME_SCALE",
    "check_latency",
    "check_loss",
    "check_pace",
    "check_rate",
    "check_time_scale",
]
