"""Layer 4: the scenario file schema and loader, the built-in scenarios and their names."""

from swarmband.scenarios.build import build
from swarmband.scenarios.errors import ScenarioError
from swarmband.scenarios.loader import Loaded, apply_overrides, builtin_names, builtin_text, load
from swarmband.scenarios.registry import describe, resolved_toml
from swarmband.scenarios.schema import Scenario

__all__ = [
    "Loaded",
    "Scenario",
    "ScenarioError",
    "apply_overrides",
    "build",
    "builtin_names",
    "builtin_text",
    "describe",
    "load",
    "resolved_toml",
]
