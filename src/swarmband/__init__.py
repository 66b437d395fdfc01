"""swarmband: swarm formation control with elliptical surfaces and limiting functions.

The method of Barnes, Fields & Valavanis (IEEE SMC-B 39(6), 2009), with the errata of its
printed equations resolved (docs/errata.md). The curated public API:

>>> import swarmband as sb
>>> f = sb.get_preset("paper-ellipse").formation
>>> v = sb.robot_velocity([30.0, 0.0], [], f)   # outside the band: pulled in
>>> bool(v[0] < 0)
True
"""

from swarmband.control import robot_velocity, sense, swarm_velocity
from swarmband.formations import (
    PRESETS,
    DispersionWarning,
    Formation,
    check_dispersion,
    get_preset,
    propose,
)

__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "DispersionWarning",
    "Formation",
    "__version__",
    "check_dispersion",
    "get_preset",
    "propose",
    "robot_velocity",
    "sense",
    "swarm_velocity",
]
