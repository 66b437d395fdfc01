"""What a command's NAME_OR_FILE argument stands for.

A formation preset of the paper's tables (:data:`swarmband.formations.PRESETS`), else a
built-in scenario or a scenario file (TOML) read by the loader of layer 4.
"""

from __future__ import annotations

import difflib
import errno
import os
from pathlib import Path

from swarmband.cli.errors import InputError, user_input
from swarmband.formations import PRESETS, Formation
from swarmband.scenarios import Scenario, builtin_names, load


def known_names() -> list[str]:
    """The built-in names: the presets, then the other built-in scenarios."""
    return list(PRESETS) + [n for n in builtin_names() if n not in PRESETS]


def _looks_like_file(name_or_file: str) -> bool:
    return (
        name_or_file.endswith(".toml")
        or os.sep in name_or_file
        or "/" in name_or_file
        or Path(name_or_file).is_file()
    )


def unknown_name(name: str, known: list[str], what: str) -> InputError:
    """The error for a NAME_OR_FILE that is none of ``what``: the closest of the ``known``
    names as a hint, then all of them."""
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return InputError(
        f"unknown name{hint}; not {what}; known names: {', '.join(known)}", source=name
    )


def _as_read(name: str, printed: Formation) -> Formation:
    """A preset's printed formation as its built-in scenario reads it (its reading of (25)
    and of gamma: under ``reading.gamma = "printed"`` Table II's 0.5 is B / A = 2), so that
    ``params NAME`` shows what ``run NAME`` runs."""
    if name not in builtin_names():
        return printed
    r = load(name).scenario.formation.reading
    return printed.replace(gamma=r.gamma_of(printed.gamma), avoid=r.avoid)


def _from_scenario(name_or_file: str) -> tuple[Formation, int, str]:
    """The formation of a built-in scenario or a scenario file, with its robot count."""
    if name_or_file not in builtin_names() and not Path(name_or_file).exists():
        raise FileNotFoundError(errno.ENOENT, "No such file", name_or_file)
    loaded = load(name_or_file)
    sc = loaded.scenario
    return sc.formation.formation(), sc.swarm.n_robots, sc.name or loaded.source


def resolve_formation(name_or_file: str) -> tuple[Formation, int, str]:
    """The formation that NAME_OR_FILE stands for.

    Args:
        name_or_file: a built-in name (``paper-ellipse``) or the path of a scenario file.

    Returns:
        ``(formation, n_robots, source_label)``: the (first) formation, the number of robots
        that share it and the label to name it by in output and messages.

    Raises:
        InputError: an unknown name (the message lists the known ones), a file that cannot
            be used, or invalid parameters.
    """
    with user_input(name_or_file):
        if name_or_file in PRESETS:
            preset = PRESETS[name_or_file]
            return _as_read(name_or_file, preset.formation), preset.n_robots, preset.name
        if name_or_file in builtin_names() or _looks_like_file(name_or_file):
            return _from_scenario(name_or_file)
        raise unknown_name(name_or_file, known_names(), "a built-in formation or a scenario file")


def resolve_after(name_or_file: str) -> tuple[Formation, int] | None:
    """The formation of a second stage (Table III's influx), or None when there is none.

    Returns:
        ``(formation, n_robots)`` after the stage change.
    """
    preset = PRESETS.get(name_or_file)
    if preset is None or preset.after is None:
        return None
    n_after = preset.n_robots_after if preset.n_robots_after is not None else preset.n_robots
    with user_input(name_or_file):
        return _as_read(name_or_file, preset.after), n_after


def resolve_surfaces(name_or_file: str) -> list[tuple[Formation, int]]:
    """The surfaces of a scenario's ``[[surfaces]]`` (several summed, (5)), each as
    ``(formation placed in the swarm's frame, robots)``; ``[]`` for a preset or one surface."""
    if name_or_file in PRESETS:
        return []
    with user_input(name_or_file):
        sc = load(name_or_file).scenario
        return list(zip(sc.surface_formations(), [s.robots for s in sc.surfaces], strict=True))


def resolve_scenario(name_or_file: str) -> Scenario | None:
    """The scenario that NAME_OR_FILE stands for (a built-in one, also where a preset has its
    name, or a scenario file), or None for a preset alone."""
    if name_or_file not in builtin_names() and not _looks_like_file(name_or_file):
        return None
    with user_input(name_or_file):
        return load(name_or_file).scenario
