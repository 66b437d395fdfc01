"""Scenario errors as one line: the file, the key path, what is wrong and what is allowed."""

from __future__ import annotations

import reprlib
import types
import typing
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

from pydantic import BaseModel, ValidationError

from swarmband.errors import InvalidInput

OVERRIDE = "--set"  # how the command line names the overrides
LIBRARY_OVERRIDES = "overrides"  # how the library names them: simulate(..., overrides=...)

# How the front end in charge names the overrides in its errors: the command line says
# ``--set`` (:func:`overrides_named`, around every command), the library ``overrides``.
_NAMED: ContextVar[str] = ContextVar("swarmband_overrides_named", default=LIBRARY_OVERRIDES)


def overrides_name() -> str:
    """How errors name the overrides here: ``overrides``, or ``--set`` under the CLI."""
    return _NAMED.get()


@contextmanager
def overrides_named(name: str) -> Iterator[None]:
    """Name the overrides ``name`` (``--set``) in the errors raised inside the block."""
    token = _NAMED.set(name)
    try:
        yield
    finally:
        _NAMED.reset(token)


class ScenarioError(InvalidInput):
    """Bad scenario input. ``str()`` is the one-line message the command line prints.

    Args:
        source: the file or ``builtin:NAME``; ``--set`` (or ``overrides``, as the library
            names them) for an override that cannot be read, ``--set KEY=VALUE (on FILE)``
            for the overrides at fault.
        key: the key path of the value at fault (``formation.dR_in``), or "".
        message: what is wrong and what is allowed.
        at: the key path of the check that failed, when it differs from ``key``: a check
            of a whole section (``("formation",)``) that names one of its keys.
    """

    def __init__(
        self, source: str, key: str, message: str, at: tuple[str, ...] | None = None
    ) -> None:
        self.source, self.key, self.message = source, key, message
        self.at = at if at is not None else tuple(key.split(".")) if key else ()
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


def num(x: float) -> str:
    """A bound as people write it: 0, 0.5, 1.5, 1000, 1e6, 1e9, 1e-6."""
    if float(x).is_integer() and abs(x) < 1e5:
        return str(int(x))
    text = f"{x:g}"
    mantissa, e, exp = text.partition("e")
    return f"{mantissa}e{int(exp)}" if e else text


def shown(v: Any) -> str:
    """A value as the scenario file spells it: true / false, numbers, quoted strings."""
    if isinstance(v, bool):
        return "true" if v else "false"
    try:
        text = repr(list(v) if isinstance(v, tuple) else v)
    except RecursionError:  # a value nested too deep for repr: its first levels
        text = reprlib.repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _submodel(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside an annotation like ``X | None`` or ``list[X]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType, list, tuple):
        for arg in typing.get_args(annotation):
            m = _submodel(arg)
            if m is not None:
                return m
    return None


def model_at(root: type[BaseModel], path: tuple[str | int, ...]) -> type[BaseModel] | None:
    """The section model reached by following a key path (list indices skipped)."""
    model: type[BaseModel] | None = root
    for part in path:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        model = _submodel(field.annotation)
    return model


def allowed_keys(root: type[BaseModel], path: tuple[str | int, ...]) -> list[str]:
    model = model_at(root, path)
    return list(model.model_fields) if model is not None else []


def from_validation(source: str, err: ValidationError, root: type[BaseModel]) -> ScenarioError:
    """The first problem of a pydantic ValidationError, as a ScenarioError."""
    errs = err.errors()
    # A misspelt key shows up twice: as unknown and as its correct name missing; name it.
    e = next((x for x in errs if x["type"] == "extra_forbidden"), errs[0])
    loc: tuple[str | int, ...] = tuple(e["loc"])
    key = ".".join(str(p) for p in loc)
    kind = e["type"]
    if kind == "extra_forbidden":
        allowed = allowed_keys(root, loc[:-1])
        return ScenarioError(source, key, f"unknown key; allowed: {', '.join(allowed)}")
    if kind == "missing" and loc and isinstance(loc[-1], int):  # a short [x, y]
        key = ".".join(str(p) for p in loc[:-1])
        return ScenarioError(source, key, f"too few items: item {loc[-1]} is missing")
    if kind == "missing":
        return ScenarioError(source, key, "missing required key")
    at = tuple(str(p) for p in loc)
    msg = str(e["msg"])
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
        # A cross-field check names its key first: "dR_in = 5 is not allowed ..." or, with a
        # colon, "events.0.values: R_star = -5 ...": point at it.
        first, _, rest = msg.partition(" ")
        name = first.removesuffix(":")
        if name.split(".")[0] in allowed_keys(root, loc) and (not loc or loc[-1] != name):
            key = f"{key}.{name}" if key else name
            if first.endswith(":"):
                msg = rest
        return ScenarioError(source, key, msg, at)
    got = shown(e.get("input"))
    if kind in _TYPES:
        return ScenarioError(source, key, f"must be {_TYPES[kind]}, got {got}", at)
    if kind in _BOUNDS and _BOUNDS[kind][0] in (e.get("ctx") or {}):
        name, words = _BOUNDS[kind]
        limit = num(e["ctx"][name])
        return ScenarioError(source, key, f"must be {words} {limit}, got {got}", at)
    if kind in ("too_long", "too_short") and "max_length" in (e.get("ctx") or {}):
        n = e["ctx"]["max_length"]
        return ScenarioError(source, key, f"must have {n} items, got {got}", at)
    if msg.startswith("Input should be "):
        return ScenarioError(source, key, f"must be {msg[16:]}, got {got}", at)
    return ScenarioError(source, key, f"{got}: {msg[0].lower()}{msg[1:]}", at)


# What a strict type error says is allowed (pydantic's error type -> the allowed type).
_TYPES = {
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
    "finite_number": "a finite number",
}
_BOUNDS = {
    "greater_than": ("gt", "greater than"),
    "greater_than_equal": ("ge", "greater than or equal to"),
    "less_than": ("lt", "less than"),
    "less_than_equal": ("le", "less than or equal to"),
}


def override_path(item: str) -> tuple[str | int, ...]:
    """The key path of a ``section.key=value`` override (an index into an array of tables,
    ``surfaces.1.R_star``, as an int, as pydantic's error locations have it)."""
    parts = (k.strip() for k in item.split("=", 1)[0].strip().split("."))
    return tuple(int(k) if k.isdigit() else k for k in parts)


def blame_overrides(
    err: ScenarioError, overrides: Iterable[str], named: str = OVERRIDE
) -> ScenarioError:
    """``err`` with the overrides at fault as its source, ``--set KEY=VALUE (on FILE)``
    (``named``: how the overrides are named, ``--set`` or ``overrides``).

    A value that came from an override (the check's key path at or inside the overridden
    key) is that override's fault; a check of a section holding overridden keys (its key
    path a prefix of theirs) blames those overrides. Else ``err`` itself is returned.
    """
    items = [(override_path(item), item.strip()) for item in overrides]
    at = err.at
    inside = [item for path, item in items if at[: len(path)] == path]
    # the last override of a key is the one in force
    blamed = inside[-1:] or [item for path, item in items if path[: len(at)] == at]
    if not blamed:
        return err
    sep = f" {named} " if named == OVERRIDE else ", "  # as each front end writes them
    cut = [b if len(b) <= 80 else b[:77] + "..." for b in blamed]  # a line, not a screenful
    source = f"{named} {sep.join(cut)} (on {err.source})"
    return ScenarioError(source, err.key, err.message, at)
