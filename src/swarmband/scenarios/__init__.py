"""Layer 5: the scenario file schema and loader, the built-in scenarios and their names.

:func:`build` (which needs the simulator, and so NumPy's and Numba's compiled code) is
imported on first use, so that reading and listing scenarios starts quickly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from swarmband.scenarios.departures import departures, reading
from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.loader import Loaded, apply_overrides, builtin_names, builtin_text, load
from swarmband.scenarios.registry import describe, resolved_toml
from swarmband.scenarios.schema import Scenario

if TYPE_CHECKING:
    from swarmband.scenarios.builder import StartOverlapWarning, build

__all__ = [
    "Loaded",
    "Scenario",
    "ScenarioError",
    "StartOverlapWarning",
    "apply_overrides",
    "build",
    "builtin_names",
    "builtin_text",
    "departures",
    "describe",
    "load",
    "reading",
    "resolved_toml",
]

_LAZY = {"build", "StartOverlapWarning"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from swarmband.scenarios import builder

        for lazy in _LAZY:
            globals()[lazy] = getattr(builder, lazy)
        return globals()[name]
    raise AttributeError(f"module 'swarmband.scenarios' has no attribute {name!r}")
