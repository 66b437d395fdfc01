"""The built-in scenarios by name, and a scenario written back out in full."""

from __future__ import annotations

from pathlib import Path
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


# The keys that name files, relative to the scenario file's folder.
FILE_KEYS: tuple[tuple[str, str], ...] = (("center", "file"), ("convoy", "gpx"))


def resolved_toml(sc: Scenario, seed: int | None = None, base_dir: Path | None = None) -> str:
    """The fully resolved scenario (every default filled in) as TOML, so a run can be repeated.

    TOML has no null: keys whose value is None (meaning "not set") are left out, which reads
    back as the same default. Floats are written as their shortest repr, which reads back
    as the same float (inf included).

    Args:
        sc: the scenario.
        seed: written as ``sim.seed`` when given (the seed the run used).
        base_dir: the folder the scenario's relative file names (``center.file``,
            ``convoy.gpx``) are relative to (:attr:`Loaded.base_dir`): they are written as
            absolute paths, so that the file reads the same from any folder. None: written
            as they are.
    """
    data = _drop_none(sc.model_dump(mode="json"))
    if seed is not None:
        data["sim"]["seed"] = seed
    if base_dir is not None:
        for section, key in FILE_KEYS:
            name = data.get(section, {}).get(key)
            if name is not None:
                data[section][key] = str((Path(base_dir) / name).resolve())
    return tomli_w.dumps(data)
