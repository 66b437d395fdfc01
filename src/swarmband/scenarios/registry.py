"""The built-in scenarios by name, and a scenario written back out in full."""

from __future__ import annotations

from typing import Any

import tomli_w

from swarmband.scenarios.loader import builtin_names, load
from swarmband.scenarios.schema import Scenario


def describe() -> list[tuple[str, str]]:
    """``(name, one-line description)`` of every built-in scenario."""
    return [(name, load(name).scenario.description) for name in builtin_names()]


def _drop_none(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _drop_none(v) for k, v in x.items() if v is not None}
    if isinstance(x, list | tuple):
        return [_drop_none(v) for v in x]
    return x


def resolved_toml(sc: Scenario, seed: int | None = None) -> str:
    """The fully resolved scenario (every default filled in) as TOML, so a run can be repeated.

    TOML has no null: keys whose value is None (meaning "not set") are left out, which reads
    back as the same default.
    """
    data = _drop_none(sc.model_dump(mode="json"))
    if seed is not None:
        data["sim"]["seed"] = seed
    return tomli_w.dumps(data)
