"""Layer 7: the main workflow in one call, ``swarmband.simulate(name_or_file, ...)``.

>>> import swarmband as sb
>>> r = sb.simulate("paper-circle", overrides={"sim.duration": 2.0}, seed=1)
>>> sorted(r.metrics)[:2]
['band_fraction_final', 'center_lag']

Load and validate the scenario, apply the overrides, build the run, simulate, and get a
:class:`RunResult` that owns its metrics, figures, table and run folder. :func:`prepare`
stops before simulating, for callers that check things first (the command line checks the
run folder and the memory the run needs).
"""

from __future__ import annotations

import json
import numbers
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import tomli_w

from swarmband.errors import InvalidInput
from swarmband.formations import DispersionWarning, check_dispersion
from swarmband.scenarios import Loaded, ScenarioError, StartOverlapWarning, build, load
from swarmband.scenarios.errors import overrides_name
from swarmband.sim import Engine, RunSpec, StepBackend
from swarmband.sim.resources import check_memory
from swarmband.workflow.result import PLOT_KINDS, RunResult

Overrides = Mapping[str, Any] | Sequence[str] | None


def _toml_value(value: Any) -> str:
    """A Python value as a TOML value on one line (tables inline: ``{ max_reverse = 0.5 }``)."""
    if isinstance(value, Mapping):
        inner = ", ".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + inner + " }" if inner else "{}"
    if isinstance(value, list | tuple) and any(isinstance(v, Mapping) for v in value):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return str(tomli_w.dumps({"v": value}).split("=", 1)[1].strip())


def _plain(value: Any) -> Any:
    """NumPy's scalars and arrays as the Python values they hold (``np.int64(12)`` -> 12,
    ``np.bool_(True)`` -> True, an array -> its nested list), in lists and tables too."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _override_items(overrides: Overrides, named: str) -> list[str]:
    """``{"sim.duration": 10}`` or ``["sim.duration=10"]`` -> the loader's ``key=value``
    strings (Python values written as TOML); ``named``: how errors name the overrides."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        items = []
        for key, value in overrides.items():
            if not isinstance(key, str):
                raise InvalidInput(f"{named}: key {key!r} must be a 'section.key' string")
            try:
                text = _toml_value(_plain(value))
            except TypeError:
                raise InvalidInput(
                    f"{named}: {key} = {value!r} is not allowed: must be a number, boolean, "
                    "string or a list of them"
                ) from None
            except RecursionError:  # a list inside itself, or nested hundreds deep
                raise InvalidInput(
                    f"{named}: {key}: the value is nested too deep (or holds itself): must be "
                    "a number, boolean, string or a list of them"
                ) from None
            items.append(f"{key}={text}")
        return items
    if isinstance(overrides, str):
        raise InvalidInput(f"{named} must be a mapping {{'section.key': value}} or a list")
    return [str(o) for o in overrides]


def _seed(seed: Any) -> int | None:
    """The ``seed`` argument checked: None, or an integer >= 0 (NumPy's too; no bool)."""
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, numbers.Integral):
        raise InvalidInput(
            f"seed must be an integer >= 0 (it replaces sim.seed) or None, got {seed!r}"
        )
    if seed < 0:
        raise InvalidInput(f"seed must be an integer >= 0 (it replaces sim.seed), got {seed}")
    return int(seed)


@dataclass
class Notice:
    """A warning about a scenario: the key it concerns and what it says."""

    key: str
    message: str


@dataclass
class Prepared:
    """A scenario loaded and built, ready to simulate.

    Attributes:
        loaded: the validated scenario and where it came from.
        spec: what the engine will run.
        warnings: what the scenario should be told (dR_avoid above the bound (29), robots
            starting on top of each other), each with its key path.
    """

    loaded: Loaded
    spec: RunSpec
    warnings: list[Notice] = field(default_factory=list)

    def run(
        self,
        progress: Callable[[int, int], None] | None = None,
        stop: Callable[[], bool] | None = None,
        *,
        backend: str | StepBackend | None = None,
    ) -> RunResult:
        """Simulate (see :meth:`swarmband.sim.Engine.run` for ``progress`` and ``stop``).

        ``backend``: the step backend, a name (``"numpy"``, ``"compiled"``, ``"resident"``)
        or a backend object; None: chosen from the scenario (``sim.kernel``).

        Raises:
            InvalidInput: a backend that does not support the run, with the reason.
        """
        traj = Engine(self.spec, backend).run(progress, stop=stop)
        return RunResult(self.loaded, self.spec, traj, list(traj.meta.get("log", [])))


def prepare(name_or_file: str, overrides: Overrides = None, seed: int | None = None) -> Prepared:
    """Load, validate and build a scenario run, without simulating it.

    Args:
        name_or_file: a built-in scenario name (``swarmband list``) or a TOML file.
        overrides: ``{"section.key": value}`` (or ``["section.key=value", ...]``).
        seed: overrides ``sim.seed``.

    Raises:
        ScenarioError: bad input, naming the file (or ``overrides``, on the command line
            ``--set``, for an override at fault), the key path and what is allowed; also a
            run that would not fit in memory.
        InvalidInput: a ``seed`` that is not an integer >= 0, an override that is no value
            TOML can hold.
    """
    named = overrides_name()
    seed = _seed(seed)
    loaded = load(name_or_file, _override_items(overrides, named), named=named)
    sc = loaded.scenario
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DispersionWarning)
        warnings.simplefilter("always", StartOverlapWarning)
        try:
            spec = build(sc, loaded.source, loaded.base_dir, seed=seed)
        except ScenarioError as e:  # blame --set where an override is at fault
            raise loaded.blame(e) from None
        if not sc.surfaces and sc.formation.dR_avoid_fill is None:  # else re-chosen in it
            check_dispersion(sc.formation.formation(), sc.swarm.n_robots)
    told = []
    for i, (f, s) in enumerate(zip(sc.surface_formations(), sc.surfaces, strict=True)):
        with warnings.catch_warnings(record=True) as each:  # (5): each surface's own bound
            warnings.simplefilter("always", DispersionWarning)
            check_dispersion(f, s.robots)
        told += [Notice(f"surfaces.{i}.dR_avoid", str(w.message)) for w in each]
    for w in caught:
        if issubclass(w.category, DispersionWarning):
            told.append(Notice("formation.dR_avoid", str(w.message)))
        elif issubclass(w.category, StartOverlapWarning):
            told.append(Notice(str(getattr(w.message, "key", "init")), str(w.message)))
    try:
        check_memory(spec)
    except ValueError as e:
        raise ScenarioError(loaded.source, "sim", str(e)) from None
    return Prepared(loaded, spec, told)


def simulate(
    name_or_file: str,
    overrides: Overrides = None,
    seed: int | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    backend: str | StepBackend | None = None,
) -> RunResult:
    """Simulate a scenario: the library's main workflow in one call.

    Args:
        name_or_file: a built-in scenario name (``swarmband list``) or a TOML file.
        overrides: ``{"section.key": value}``, e.g. ``{"swarm.n_robots": 20}`` (NumPy's
            numbers and arrays are taken as the Python values they hold).
        seed: overrides ``sim.seed``: an integer >= 0.
        progress: called after each step with (steps done, steps in all).
        backend: the step backend, a name (``"numpy"``, ``"compiled"``, ``"resident"``) or
            a backend object (:mod:`swarmband.sim.backends`); None: chosen from the
            scenario's ``sim.kernel``.

    Returns:
        The :class:`RunResult`: ``.metrics``, ``.to_pandas()``, ``.plot()``, ``.write(DIR)``.

    Raises:
        InvalidInput: bad input (a ``ValueError``; a ``ScenarioError`` for the scenario and
            the overrides), one line naming the argument or the file (``overrides`` for an
            override at fault), the key and value; a ``backend`` that does not support the
            run, with the reason.
    """
    return prepare(name_or_file, overrides, seed).run(progress, backend=backend)


__all__ = ["PLOT_KINDS", "Notice", "Prepared", "RunResult", "prepare", "simulate"]
