"""Loading scenarios: built-in names or TOML files, with ``--set section.key=value`` overrides."""

from __future__ import annotations

import copy
import tomllib
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from swarmband.scenarios.errors import (
    ScenarioError,
    allowed_keys,
    blame_overrides,
    from_validation,
    model_at,
    override_path,
)
from swarmband.scenarios.schema import Scenario

_BUILTIN = "swarmband.scenarios.builtin"


@dataclass(frozen=True)
class Loaded:
    """A validated scenario and where it came from."""

    scenario: Scenario
    source: str  # the file path, or "builtin:NAME"
    base_dir: Path  # where relative file names in it are resolved
    overrides: tuple[str, ...] = ()  # the ``section.key=value`` overrides applied

    def blame(self, err: ScenarioError) -> ScenarioError:
        """``err`` (from :func:`build`, say) blaming ``--set`` where an override is at fault."""
        return blame_overrides(err, self.overrides)


def builtin_names() -> list[str]:
    """The built-in scenario names, sorted."""
    files = resources.files(_BUILTIN).iterdir()
    return sorted(f.name[:-5] for f in files if f.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    return resources.files(_BUILTIN).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def _read(name_or_file: str) -> tuple[dict[str, Any], str, Path]:
    p = Path(name_or_file)
    if name_or_file in builtin_names():
        text, source, base = builtin_text(name_or_file), f"builtin:{name_or_file}", Path.cwd()
    elif p.suffix == ".toml" or p.exists():
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ScenarioError(str(p), "", "no such scenario file") from None
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(str(p), "", f"cannot read it ({e.__class__.__name__})") from None
        source, base = str(p), p.resolve().parent
    else:
        raise ScenarioError(
            name_or_file,
            "",
            f"unknown scenario; built-in: {', '.join(builtin_names())}, or a .toml file",
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(source, "", f"malformed TOML ({e})") from None
    return data, source, base


def parse_override(item: str) -> tuple[tuple[str, ...], Any]:
    """``"section.key=value"`` -> (("section", "key"), value); the value is read as TOML
    (numbers, booleans, arrays, quoted strings) or else taken as a bare string."""
    if "=" not in item:
        raise ScenarioError("--set", item, "expected section.key=value")
    key, raw = item.split("=", 1)
    path = tuple(k.strip() for k in key.strip().split("."))
    if len(path) < 2 or any(not k for k in path):
        raise ScenarioError("--set", key, "expected section.key=value, e.g. swarm.n_robots=20")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def _free_table(path: tuple[str | int, ...]) -> bool:
    """Whether ``path`` names a field that is a table of any keys (``dict[str, float]``)."""
    model = model_at(Scenario, path[:-1])
    name = path[-1]
    field = None if model is None or isinstance(name, int) else model.model_fields.get(name)
    return field is not None and typing.get_origin(field.annotation) is dict


def _indexed(data: dict[str, Any], path: tuple[str, ...]) -> tuple[str | int, ...]:
    """``path`` with its indices into arrays of tables as ints (``surfaces.1.R_star``: the
    second ``[[surfaces]]`` entry, counted from 0 as the errors count them)."""
    out: list[str | int] = []
    node: Any = data
    for depth, k in enumerate(path[:-1]):
        where = ".".join(path[:depth])
        if k.isdigit() and not isinstance(node, dict) and not node:  # absent, or empty
            raise ScenarioError(
                "--set", ".".join(path), f"the scenario has no [[{where}]] entries to set"
            )
        if isinstance(node, list):
            if not k.isdigit():
                what = f"is an array of tables: name an entry by its index, 0-{len(node) - 1}"
                raise ScenarioError("--set", ".".join(path), f"{where} {what}")
            if int(k) >= len(node):
                what = f"has {len(node)} entries: name one by its index, 0-{len(node) - 1}"
                raise ScenarioError("--set", ".".join(path), f"{where} {what}")
            out.append(int(k))
            node = node[int(k)]
            continue
        out.append(k)
        node = node.get(k) if isinstance(node, dict) else None
    if isinstance(node, list):
        where = ".".join(path[:-1])
        raise ScenarioError(
            "--set", ".".join(path),
            f"{where} is an array of tables: set a key of one entry ({where}.0.KEY=VALUE)",
        )  # fmt: skip
    out.append(path[-1])
    return tuple(out)


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Set each override's key in the raw scenario data; a key the schema lacks is an error.

    A key may name an entry of an array of tables by its index: ``surfaces.1.R_star=20``,
    ``obstacles.0.radius=2`` (an entry the file has; none is added)."""
    for item in overrides:
        raw_path, value = parse_override(item)
        path = _indexed(data, raw_path)
        model = model_at(Scenario, path[:-1])
        if len(path) >= 3 and _free_table(path[:-1]):
            pass  # a key of a free-form table (swarm.params.max_reverse): its checks follow
        elif model is None or path[-1] not in model.model_fields:
            allowed = allowed_keys(Scenario, path[:-1])
            where = ".".join(raw_path)
            if allowed:
                what = f"no such key; allowed: {', '.join(allowed)}"
            else:
                sections = [k for k in Scenario.model_fields if model_at(Scenario, (k,))]
                what = f"no such section; allowed: {', '.join(sections)}"
            raise ScenarioError("--set", where, what)
        node: Any = data
        for at, k in enumerate(path[:-1]):
            nxt = node[k] if isinstance(k, int) else node.setdefault(k, {})
            if isinstance(nxt, list) and isinstance(path[at + 1], int):
                node = nxt  # an array of tables (checked by _indexed), its entry next
                continue
            if not isinstance(nxt, dict):
                raise ScenarioError("--set", ".".join(raw_path), f"{k} is not a section")
            node = nxt
        node[path[-1]] = value
    return data


def load(name_or_file: str, overrides: list[str] | None = None) -> Loaded:
    """Load and validate a built-in scenario or a TOML file.

    Raises:
        ScenarioError: one line naming the file, the key path and what is allowed; where
            overrides are at fault (their own value, or a check across keys that they make
            fail), the source names them: ``--set KEY=VALUE (on FILE)``.
    """
    items = tuple(overrides or ())
    data, source, base = _read(name_or_file)
    data = apply_overrides(data, list(items))
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as e:
        err = from_validation(source, e, Scenario)
        raise _blame(err, _read(name_or_file)[0], items) from None
    return Loaded(sc, source, base, items)


def _blame(err: ScenarioError, raw: dict[str, Any], items: tuple[str, ...]) -> ScenarioError:
    """The overrides at fault for ``err`` (the scenario's ``raw`` data without them made it).

    See :func:`blame_overrides`.

    A check across keys blames the overrides it covers only where they cause it: not when the
    file alone fails the same way; and, of several, those without which it passes.
    """
    blamed = blame_overrides(err, items)
    if blamed is err or any(err.at[: len(override_path(it))] == override_path(it) for it in items):
        return blamed  # nobody's, or the override's own value

    def fails_the_same(subset: list[str]) -> bool:
        try:
            Scenario.model_validate(apply_overrides(copy.deepcopy(raw), subset))
        except ValidationError as e:
            again = from_validation(err.source, e, Scenario)
            return (again.key, again.message) == (err.key, err.message)
        except ScenarioError:
            return False
        return False

    if fails_the_same([]):
        return err  # the scenario itself, whatever the overrides
    covered = [it for it in items if blame_overrides(err, [it]) is not err]
    causes = [it for it in covered if not fails_the_same([o for o in items if o != it])]
    return blame_overrides(err, causes or covered)
