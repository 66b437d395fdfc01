"""Scenario errors as one line: the file, the key path, what is wrong and what is allowed."""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError


class ScenarioError(ValueError):
    """Bad scenario input. ``str()`` is the one-line message the command line prints."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source, self.key, self.message = source, key, message
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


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
    if kind == "missing":
        return ScenarioError(source, key, "missing required key")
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
        return ScenarioError(source, key, msg)
    got = e.get("input")
    shown = "" if isinstance(got, dict | list) else f"{got!r}: "
    return ScenarioError(source, key, f"{shown}{msg[0].lower()}{msg[1:]}")
