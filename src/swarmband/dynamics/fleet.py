"""Heterogeneous fleets: every robot has its own vehicle model and parameters.

A :class:`Fleet` groups its robots by model once, at construction, and stacks each group's
parameters into one per-robot params object; :meth:`Fleet.step` then calls each model's
vectorised ``step`` on its group (a loop over at most three model kinds, never over robots).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, NamedTuple, get_args

import numpy as np
import numpy.typing as npt

from swarmband.dynamics import ackermann, holonomic, unicycle
from swarmband.dynamics._common import ModelParams, check_dt, check_inputs
from swarmband.errors import InvalidInput
from swarmband.fields._types import ArrayLike, FloatArray

__all__ = ["MODEL_NAMES", "Fleet", "ModelName", "params_class"]

ModelName = Literal["holonomic", "unicycle", "ackermann"]
MODEL_NAMES: tuple[ModelName, ...] = get_args(ModelName)


class _Model(NamedTuple):
    params: type[ModelParams]
    step: Callable[[ArrayLike, ArrayLike, float, Any], FloatArray]


_MODELS: dict[str, _Model] = {
    "holonomic": _Model(holonomic.HolonomicParams, holonomic.step),
    "unicycle": _Model(unicycle.UnicycleParams, unicycle.step),
    "ackermann": _Model(ackermann.AckermannParams, ackermann.step),
}


def _check_model(name: object) -> ModelName:
    if name not in _MODELS:
        allowed = ", ".join(repr(m) for m in MODEL_NAMES)
        raise InvalidInput(f"model = {name!r} is not allowed: must be one of {allowed}")
    return name  # type: ignore[return-value]  # checked against MODEL_NAMES just above


def params_class(model: str) -> type[ModelParams]:
    """The params dataclass of a model name (``'holonomic'`` -> ``HolonomicParams``, ...)."""
    return _MODELS[_check_model(model)].params


def _stack(cls: type[ModelParams], robots: Sequence[ModelParams]) -> ModelParams:
    """One params object for a group from the robots' own (scalar-valued) params."""
    values: dict[str, Any] = {}
    for name in cls.field_names():
        column = []
        for p in robots:
            v = getattr(p, name)
            if isinstance(v, np.ndarray):
                raise InvalidInput(
                    f"per-robot params must hold one value per field; {cls.__name__}.{name} "
                    f"holds an array of shape {v.shape}"
                )
            column.append(v)
        arr = np.asarray(column, dtype=np.float64)
        values[name] = float(arr[0]) if np.all(arr == arr[0]) else arr
    return cls(**values)


class Fleet:
    """The vehicles of a swarm: a model and parameters per robot.

    Args:
        models: ``[n]`` model names, each ``'holonomic'``, ``'unicycle'`` or ``'ackermann'``.
        params: ``[n]`` per-robot params objects (each of its robot's model's class, with
            scalar fields), or None for every model's defaults.

    Build one more conveniently with :meth:`uniform`, :meth:`from_models` or
    :meth:`from_specs`.
    """

    def __init__(
        self, models: Sequence[str], params: Sequence[ModelParams] | None = None
    ) -> None:
        names = tuple(_check_model(m) for m in models)
        n = len(names)
        if params is not None and len(params) != n:
            raise InvalidInput(f"params has {len(params)} entries but models has {n}")
        groups: dict[ModelName, tuple[npt.NDArray[np.intp], ModelParams]] = {}
        model_arr = np.asarray(names, dtype=object)
        for model in MODEL_NAMES:
            idx = np.flatnonzero(model_arr == model)
            if idx.size == 0:
                continue
            cls = _MODELS[model].params
            if params is None:
                group = cls()
            else:
                robots = [params[int(i)] for i in idx]
                for i, p in zip(idx, robots, strict=True):
                    if type(p) is not cls:
                        raise InvalidInput(
                            f"robot {i} is a {model!r} but its params are a "
                            f"{type(p).__name__}, not a {cls.__name__}"
                        )
                group = _stack(cls, robots)
            groups[model] = (idx, group)
        self._models = names
        self._groups = groups

    @classmethod
    def _from_groups(
        cls, models: tuple[ModelName, ...],
        groups: dict[ModelName, tuple[npt.NDArray[np.intp], ModelParams]],
    ) -> Fleet:
        fleet = cls.__new__(cls)
        fleet._models = models
        fleet._groups = groups
        return fleet

    @classmethod
    def from_models(cls, models: Sequence[str], **shared: ArrayLike) -> Fleet:
        """A fleet from a list of model names and parameters shared by name.

        Each keyword applies to every robot whose model has a parameter of that name (so
        ``max_speed`` reaches all of them and ``wheelbase`` only the Ackermann vehicles); a
        keyword that no model in the fleet has is an error. A value is a scalar, or an
        ``[n]`` array with one value per robot of the whole fleet.
        """
        names = tuple(_check_model(m) for m in models)
        n = len(names)
        known = {f for m in set(names) for f in _MODELS[m].params.field_names()}
        unknown = sorted(set(shared) - known)
        if unknown:
            present = ", ".join(sorted(set(names))) or "none"
            raise InvalidInput(
                f"unknown vehicle parameter(s) {', '.join(unknown)} for the models in this "
                f"fleet ({present}); allowed: {', '.join(sorted(known))}"
            )
        values: dict[str, FloatArray] = {}
        for key, raw in shared.items():
            arr = np.asarray(raw, dtype=np.float64)
            if arr.ndim not in (0, 1) or (arr.ndim == 1 and arr.shape[0] != n):
                raise InvalidInput(
                    f"{key} must be a scalar or have one value per robot ([{n}]), "
                    f"got shape {arr.shape}"
                )
            values[key] = arr
        model_arr = np.asarray(names, dtype=object)
        groups: dict[ModelName, tuple[npt.NDArray[np.intp], ModelParams]] = {}
        for model in MODEL_NAMES:
            idx = np.flatnonzero(model_arr == model)
            if idx.size == 0:
                continue
            pcls = _MODELS[model].params
            kwargs: dict[str, Any] = {}
            for key in pcls.field_names():
                if key in values:
                    arr = values[key]
                    kwargs[key] = float(arr) if arr.ndim == 0 else arr[idx]
            groups[model] = (idx, pcls(**kwargs))
        return cls._from_groups(names, groups)

    @classmethod
    def uniform(cls, n: int, model: str, **params: ArrayLike) -> Fleet:
        """``n`` robots of one model; each keyword a scalar or an ``[n]`` per-robot array."""
        if int(n) != n or n < 0:
            raise InvalidInput(f"n = {n!r} is not allowed: must be an integer >= 0")
        m = _check_model(model)
        allowed = _MODELS[m].params.field_names()
        unknown = sorted(set(params) - set(allowed))
        if unknown:
            raise InvalidInput(
                f"unknown {m} parameter(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}"
            )
        return cls.from_models([m] * int(n), **params)

    @classmethod
    def from_specs(cls, specs: Sequence[Mapping[str, Any]]) -> Fleet:
        """A fleet from one mapping per robot: ``{"model": "ackermann", "wheelbase": 0.3}``.

        ``"model"`` is required; every other key must be a parameter of that model (unknown
        keys are errors, not ignored) and holds one scalar.
        """
        models: list[str] = []
        robots: list[ModelParams] = []
        for i, spec in enumerate(specs):
            if "model" not in spec:
                raise InvalidInput(f"robot {i}: spec {dict(spec)!r} has no 'model' key")
            model = _check_model(spec["model"])
            pcls = _MODELS[model].params
            kwargs = {k: v for k, v in spec.items() if k != "model"}
            unknown = sorted(set(kwargs) - set(pcls.field_names()))
            if unknown:
                raise InvalidInput(
                    f"robot {i}: unknown {model} parameter(s) {', '.join(unknown)}; "
                    f"allowed: model, {', '.join(pcls.field_names())}"
                )
            models.append(model)
            robots.append(pcls(**kwargs))
        return cls(models, robots)

    @property
    def n(self) -> int:
        """The number of robots."""
        return len(self._models)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        counts = ", ".join(f"{m}={idx.size}" for m, (idx, _) in self._groups.items())
        return f"Fleet(n={self.n}, {counts})"

    @property
    def models(self) -> tuple[ModelName, ...]:
        """``[n]`` each robot's model name."""
        return self._models

    @property
    def kinds(self) -> tuple[ModelName, ...]:
        """The model names present, in the order of :data:`MODEL_NAMES`."""
        return tuple(self._groups)

    def indices(self, model: str) -> npt.NDArray[np.intp]:
        """The indices of the robots of one model (empty if there are none)."""
        m = _check_model(model)
        if m not in self._groups:
            return np.zeros(0, dtype=np.intp)
        return self._groups[m][0].copy()

    def params(self, model: str) -> ModelParams:
        """The params of one model's group, per-robot arrays in the order of :meth:`indices`.

        Raises:
            KeyError: no robot of the fleet has that model.
        """
        m = _check_model(model)
        if m not in self._groups:
            raise KeyError(f"the fleet has no {m!r} robots")
        return self._groups[m][1]

    def robot_params(self, i: int) -> ModelParams:
        """Robot ``i``'s own params (scalar fields)."""
        m = self._models[i]
        idx, group = self._groups[m]
        return group.take(int(np.flatnonzero(idx == i)[0]))

    def _per_robot(self, name: str) -> FloatArray:
        out = np.empty(self.n, dtype=np.float64)
        for idx, group in self._groups.values():
            out[idx] = group.per_robot(name, idx.size)
        return out

    @property
    def max_speed(self) -> FloatArray:
        """``[n]`` m/s, each robot's speed limit."""
        return self._per_robot("max_speed")

    @property
    def gain(self) -> FloatArray:
        """``[n]`` m/s per unit field vector, each robot's speed gain."""
        return self._per_robot("gain")

    def step(
        self,
        state: ArrayLike,
        u_desired: ArrayLike,
        dt: float,
        active: ArrayLike | None = None,
    ) -> FloatArray:
        """Advance every robot ``dt`` seconds with its own model.

        Args:
            state: ``[n, 4]`` states ``(x, y, theta, v)``.
            u_desired: ``[n, 2]`` field vectors, world frame.
            dt: seconds, > 0.
            active: optional ``[n]`` booleans; inactive robots (failed, not yet joined) keep
                their state unchanged.

        Returns:
            ``[n, 4]`` new states (a new array).
        """
        d = check_dt(dt)
        s, u = check_inputs(state, u_desired)
        if s.shape[0] != self.n:
            raise InvalidInput(f"state has {s.shape[0]} robots but the fleet has {self.n}")
        if active is None:
            mask = np.ones(self.n, dtype=bool)
        else:
            mask = np.asarray(active, dtype=bool)
            if mask.shape != (self.n,):
                raise InvalidInput(f"active must have shape [{self.n}], got {mask.shape}")
        new = s.copy()
        for model, (idx, group) in self._groups.items():
            sel = mask[idx]
            if not np.any(sel):
                continue
            if np.all(sel):
                new[idx] = _MODELS[model].step(s[idx], u[idx], d, group)
            else:
                rows = idx[sel]
                new[rows] = _MODELS[model].step(s[rows], u[rows], d, group.take(sel))
        return new
