"""Loading scenarios: built-in names or TOML files, with ``--set section.key=value`` overrides."""

from __future__ import annotations

import copy
import re
import tomllib
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from swarmband.scenarios.errors import (
    OVERRIDE,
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
    named: str = OVERRIDE  # how errors name them: ``--set``, or the library's ``overrides``

    def blame(self, err: ScenarioError) -> ScenarioError:
        """``err`` (from :func:`build`, say) blaming ``--set`` where an override is at fault."""
        return blame_overrides(err, self.overrides, self.named)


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
    except RecursionError:  # tomllib recurses once per level of arrays and inline tables
        raise ScenarioError(source, "", f"cannot read it: {_TOO_DEEP}") from None
    return data, source, base


_TOO_DEEP = (
    "arrays or inline tables nested too deep (hundreds of levels; a scenario nests them "
    "three levels at most)"
)


def parse_override(item: str, named: str = OVERRIDE) -> tuple[tuple[str, ...], Any]:
    """``"section.key=value"`` -> (("section", "key"), value); the value is read as TOML
    (numbers, booleans, arrays, quoted strings) or else taken as a bare string. ``named``:
    how errors name the overrides (``--set``, or the library's ``overrides``)."""
    if "=" not in item:
        raise ScenarioError(named, item, "expected section.key=value")
    key, raw = item.split("=", 1)
    path = tuple(k.strip() for k in key.strip().split("."))
    if len(path) < 2 or any(not k for k in path):
        raise ScenarioError(named, key, "expected section.key=value, e.g. swarm.n_robots=20")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    except RecursionError:  # tomllib recurses once per level of arrays and inline tables
        raise ScenarioError(named, ".".join(path), f"the value has {_TOO_DEEP}") from None
    return path, value


def _field_kind(annotation: Any) -> tuple[str, type[BaseModel] | None]:
    """What a schema field holds: a ``"section"`` (and its model), an ``"array"`` of tables
    (and its entries' model), a ``"table"`` of any keys (``dict[str, float]``) or a
    ``"value"`` (numbers, strings, ``[x, y]`` lists)."""
    origin = typing.get_origin(annotation)
    union = origin in (typing.Union, types.UnionType)
    for arg in typing.get_args(annotation) if union else (annotation,):
        if typing.get_origin(arg) is dict:
            return "table", None
        inner = typing.get_args(arg)
        if typing.get_origin(arg) is list and inner and _is_model(inner[0]):
            return "array", inner[0]
        if _is_model(arg):
            return "section", arg
    return "value", None


def _is_model(x: Any) -> bool:
    return isinstance(x, type) and issubclass(x, BaseModel)


_INDEX = re.compile(r"[+-]?[0-9]+")  # what reads as an index, -1 included


def _indexed(data: dict[str, Any], path: tuple[str, ...], named: str) -> tuple[str | int, ...]:
    """``path`` checked against the schema and the scenario's entries, with its indices into
    arrays of tables as ints (``surfaces.1.R_star``: the second ``[[surfaces]]`` entry,
    counted from 0 as the errors count them; an entry the file has, none is added)."""
    full = ".".join(path)
    out: list[str | int] = []
    model: type[BaseModel] = Scenario
    node: Any = data
    i = 0
    while i < len(path) - 1:
        k, here = path[i], ".".join(path[: i + 1])
        field = model.model_fields.get(k)
        if field is None:
            raise ScenarioError(named, full, _no_such(model))
        kind, sub = _field_kind(field.annotation)
        node = node.get(k) if isinstance(node, dict) else None
        out.append(k)
        if kind == "table":  # swarm.params.max_reverse: any key, its checks follow
            if i + 2 < len(path):
                raise ScenarioError(
                    named, full, f"{here} is a table of values: set one, {here}.KEY=VALUE"
                )
            break
        if kind == "value":
            what = f"is a value, not a section: set {here}=VALUE, the whole value"
            raise ScenarioError(named, full, f"{here} {what}")
        if kind == "array":
            entries = node if isinstance(node, list) else []
            if i + 2 == len(path):
                raise ScenarioError(
                    named, full,
                    f"{here} is an array of tables: set a key of one entry ({here}.0.KEY=VALUE)",
                )  # fmt: skip
            if not entries:
                raise ScenarioError(named, full, f"the scenario has no [[{here}]] entries to set")
            index, n = path[i + 1], len(entries)
            span = "0" if n == 1 else f"0-{n - 1}"
            if not _INDEX.fullmatch(index):
                what = f"is an array of tables: name an entry by its index, {span}"
                raise ScenarioError(named, full, f"{here} {what}")
            if not 0 <= int(index) < n:
                what = f"has {n} entries: name one" if n > 1 else "has 1 entry: name it"
                raise ScenarioError(
                    named, full,
                    f"{here} {what} by its index, {span} (counted from 0, as the errors count "
                    f"them), not {index}",
                )  # fmt: skip
            out.append(int(index))
            node = entries[int(index)]
            i += 2
        else:
            i += 1
        assert sub is not None
        model = sub
    else:
        if path[-1] not in model.model_fields:
            raise ScenarioError(named, full, _no_such(model))
    out.append(path[-1])
    return tuple(out)


def _no_such(model: type[BaseModel]) -> str:
    """What to say of a key ``model`` lacks: its keys (the sections, at the top)."""
    if model is Scenario:
        sections = [k for k in Scenario.model_fields if model_at(Scenario, (k,))]
        return f"no such section; allowed: {', '.join(sections)}"
    return f"no such key; allowed: {', '.join(allowed_keys(model, ()))}"


def apply_overrides(
    data: dict[str, Any], overrides: list[str], named: str = OVERRIDE
) -> dict[str, Any]:
    """Set each override's key in the raw scenario data; a key the schema lacks is an error.

    A key may name an entry of an array of tables by its index: ``surfaces.1.R_star=20``,
    ``obstacles.0.radius=2`` (an entry the file has; none is added). ``named``: how errors
    name the overrides (``--set``, or the library's ``overrides``)."""
    for item in overrides:
        raw_path, value = parse_override(item, named)
        path = _indexed(data, raw_path, named)
        node: Any = data
        for at, k in enumerate(path[:-1]):
            nxt = node[k] if isinstance(k, int) else node.setdefault(k, {})
            if isinstance(nxt, list) and isinstance(path[at + 1], int):
                node = nxt  # an array of tables (checked by _indexed), its entry next
                continue
            if not isinstance(nxt, dict):
                raise ScenarioError(named, ".".join(raw_path), f"{k} is not a section")
            node = nxt
        node[path[-1]] = value
    return data


def load(
    name_or_file: str, overrides: list[str] | None = None, *, named: str = OVERRIDE
) -> Loaded:
    """Load and validate a built-in scenario or a TOML file.

    Args:
        name_or_file: a built-in scenario's name or a TOML file.
        overrides: ``section.key=value`` strings.
        named: how errors name the overrides: ``--set`` (the command line's), ``overrides``.

    Raises:
        ScenarioError: one line naming the file, the key path and what is allowed; where
            overrides are at fault (their own value, or a check across keys that they make
            fail), the source names them: ``--set KEY=VALUE (on FILE)``.
    """
    items = tuple(overrides or ())
    data, source, base = _read(name_or_file)
    data = apply_overrides(data, list(items), named)
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as e:
        err = from_validation(source, e, Scenario)
        raise _blame(err, _read(name_or_file)[0], items, named) from None
    return Loaded(sc, source, base, items, named)


def _blame(
    err: ScenarioError, raw: dict[str, Any], items: tuple[str, ...], named: str
) -> ScenarioError:
    """The overrides at fault for ``err`` (the scenario's ``raw`` data without them made it).

    See :func:`blame_overrides`.

    A check across keys blames the overrides it covers only where they cause it: not when the
    file alone fails the same way; and, of several, those without which it passes.
    """
    blamed = blame_overrides(err, items, named)
    if blamed is err or any(err.at[: len(override_path(it))] == override_path(it) for it in items):
        return blamed  # nobody's, or the override's own value

    def fails_the_same(subset: list[str]) -> bool:
        try:
            Scenario.model_validate(apply_overrides(copy.deepcopy(raw), subset, named))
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
    return blame_overrides(err, causes or covered, named)
