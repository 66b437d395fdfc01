"""swarmband: swarm formation control with elliptical surfaces and limiting functions.

The method of Barnes, Fields & Valavanis (IEEE SMC-B 39(6), 2009), with the errata of its
printed equations resolved (docs/errata.md). The curated public API:

>>> import swarmband as sb
>>> f = sb.get_preset("paper-ellipse").formation
>>> v = sb.robot_velocity([30.0, 0.0], [], f)   # outside the band: pulled in
>>> bool(v[0] < 0)
True
>>> run = sb.simulate("paper-circle", overrides={"sim.duration": 5.0})
>>> run.metrics["collisions"]
0

The names are imported on first use (PEP 562), so that ``import swarmband`` and the light
commands (``swarmband --version``, ``list``, ``params``) start without NumPy's, SciPy's or
Numba's start-up cost, and the command line can take charge of signals first.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from swarmband.control import robot_velocity, sense, swarm_velocity
    from swarmband.formations import (
        PRESETS,
        DispersionWarning,
        Formation,
        Surfaces,
        check_dispersion,
        get_preset,
        propose,
    )
    from swarmband.workflow import RunResult, simulate

#: Public name -> the subpackage that defines it.
_WHERE = {
    "robot_velocity": "swarmband.control",
    "sense": "swarmband.control",
    "swarm_velocity": "swarmband.control",
    "PRESETS": "swarmband.formations",
    "DispersionWarning": "swarmband.formations",
    "Formation": "swarmband.formations",
    "Surfaces": "swarmband.formations",
    "check_dispersion": "swarmband.formations",
    "get_preset": "swarmband.formations",
    "propose": "swarmband.formations",
    "RunResult": "swarmband.workflow",
    "simulate": "swarmband.workflow",
}

__all__ = [
    "PRESETS",
    "DispersionWarning",
    "Formation",
    "RunResult",
    "Surfaces",
    "__version__",
    "check_dispersion",
    "get_preset",
    "propose",
    "robot_velocity",
    "sense",
    "simulate",
    "swarm_velocity",
]


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'swarmband' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
