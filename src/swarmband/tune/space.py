"""What a study searches and for what: its parameters (``--param``), its objective, its goals,
and ``tune.toml``, which records them so that the same command resumes the study.

A parameter is a scenario key and where to look:

- ``KEY=LOW:HIGH``: a number between LOW and HIGH, both included, of the key's own type:
  an integer for ``swarm.n_robots=8:20``, a float for ``formation.dR_avoid=2:12`` (the
  scenario's schema says which);
- ``KEY=LOW:HIGH:log``: the same, drawn on a log scale (LOW > 0);
- ``KEY=a,b,c``: one of the listed values (numbers, strings or booleans, as TOML reads them).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import tomli_w

from swarmband.errors import InvalidInput
from swarmband.sweep.spec import (
    GoalsArg,
    OverridesArg,
    SeedsArg,
    SweepError,
    make_spec,
    parse_value,
    seeds_text,
    split_outside,
    value_text,
)

#: The file that says what a study folder holds.
TUNE_FILE = "tune.toml"
#: The samplers ``--sampler`` names (Optuna's TPE, CMA-ES and random sampling).
SAMPLERS = ("tpe", "cmaes", "random")
#: The directions of an objective.
DIRECTIONS = ("minimize", "maximize")

Kind = Literal["float", "int", "categorical"]


class TuneError(InvalidInput):
    """Bad input to a study (its parameters, objective, goals, seeds or folder): one line."""


@dataclass(frozen=True)
class Param:
    """One scenario key a study searches.

    Attributes:
        key: ``section.key`` (``formation.dR_avoid``).
        kind: ``"float"``, ``"int"`` or ``"categorical"``.
        low, high: the range of a number, both included (None for a categorical one).
        log: draw the number on a log scale.
        choices: the values of a categorical parameter (empty for a number).
    """

    key: str
    kind: Kind
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    choices: tuple[Any, ...] = ()

    @property
    def text(self) -> str:
        """The parameter as ``--param`` writes it: ``formation.dR_avoid=2.0:12.0``."""
        if self.kind == "categorical":
            return f"{self.key}={','.join(value_text(v) for v in self.choices)}"
        tail = ":log" if self.log else ""
        return f"{self.key}={value_text(self.low)}:{value_text(self.high)}{tail}"

    def edges(self) -> tuple[Any, ...]:
        """The values checked against the scenario before anything runs: the two ends of a
        range, or every choice."""
        return self.choices if self.kind == "categorical" else (self.low, self.high)

    def distribution(self) -> Any:
        """The Optuna distribution of this parameter."""
        from optuna.distributions import (
            CategoricalDistribution,
            FloatDistribution,
            IntDistribution,
        )

        if self.kind == "categorical":
            return CategoricalDistribution(list(self.choices))
        if self.kind == "int":
            return IntDistribution(int(self.low), int(self.high), log=self.log)  # type: ignore[arg-type]
        return FloatDistribution(float(self.low), float(self.high), log=self.log)  # type: ignore[arg-type]

    def record(self) -> dict[str, Any]:
        """The parameter as ``tune.toml`` holds it."""
        if self.kind == "categorical":
            return {"key": self.key, "kind": self.kind, "choices": list(self.choices)}
        return {"key": self.key, "kind": self.kind, "low": self.low, "high": self.high,
                "log": self.log}  # fmt: skip


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _range(key: str, parts: list[str], where: str) -> Param:
    """``LOW:HIGH`` or ``LOW:HIGH:log`` as a :class:`Param`."""
    form = f"{where}: expected KEY=LOW:HIGH, KEY=LOW:HIGH:log or KEY=a,b,c"
    if len(parts) not in (2, 3) or any(not p.strip() for p in parts):
        raise TuneError(form)
    log = len(parts) == 3
    if log and parts[2].strip() != "log":
        raise TuneError(f"{where}: {parts[2].strip()!r} is not allowed after the range: only 'log'")
    low, high = (parse_value(key, p, where) for p in parts[:2])
    for v in (low, high):
        if not _is_number(v) or not math.isfinite(v):
            raise TuneError(f"{where}: {value_text(v)!r} is not a finite number; give "
                            "KEY=LOW:HIGH with numbers")  # fmt: skip
    if low == high:
        raise TuneError(f"{where}: an empty range ({value_text(low)} to itself): give LOW < HIGH")
    if low > high:
        raise TuneError(f"{where}: a reversed range ({value_text(low)} > {value_text(high)}): "
                        "give LOW < HIGH")  # fmt: skip
    if log and low <= 0:
        raise TuneError(f"{where}: a log range must be above 0 (LOW = {value_text(low)})")
    kind: Kind = "int" if isinstance(low, int) and isinstance(high, int) else "float"
    if kind == "float":
        low, high = float(low), float(high)
    return Param(key, kind, low, high, log)


def _choices(key: str, raw: str, where: str) -> Param:
    values = []
    for text in split_outside(raw):
        if not text.strip():
            raise TuneError(f"{where}: an empty value; expected KEY=a,b,c")
        v = parse_value(key, text, where)
        if not isinstance(v, bool | int | float | str) or (
            isinstance(v, float) and not math.isfinite(v)
        ):
            raise TuneError(f"{where}: {value_text(v)!r} cannot be a choice: give numbers, "
                            "strings or booleans")  # fmt: skip
        values.append(v)
    if len(values) < 2:
        raise TuneError(f"{where}: one value is nothing to tune: give two or more (a,b) or a "
                        "range LOW:HIGH (or set it with --set)")  # fmt: skip
    seen = [(type(v) is bool, v) for v in values]
    if len(set(seen)) != len(seen):
        raise TuneError(f"{where}: a value is given twice")
    return Param(key, "categorical", choices=tuple(values))


def parse_param(item: str) -> Param:
    """``KEY=LOW:HIGH``, ``KEY=LOW:HIGH:log`` or ``KEY=a,b,c`` (``--param``) -> a :class:`Param`.

    Raises:
        TuneError: no ``=``, a key that is not ``section.key``, an empty or reversed range,
            a bound that is not a finite number, a log range that reaches 0, one choice
            only, or a choice twice; one line naming the parameter.
    """
    where = f"--param {item}"
    if "=" not in item:
        raise TuneError(f"{where}: expected KEY=LOW:HIGH, KEY=LOW:HIGH:log or KEY=a,b,c, e.g. "
                        "formation.dR_avoid=2:12")  # fmt: skip
    key, raw = (s.strip() for s in item.split("=", 1))
    try:
        parts = list(split_outside(raw, ":"))
        return _range(key, parts, where) if len(parts) > 1 else _choices(key, raw, where)
    except SweepError as e:
        raise TuneError(str(e)) from None


#: Parameters as callers give them: ``["KEY=LOW:HIGH", ...]`` or ``{"KEY": (low, high)}``,
#: ``{"KEY": (low, high, "log")}``, ``{"KEY": [a, b, c]}``.
ParamsArg = Sequence[str | Param] | Mapping[str, Any]


def _param_of(key: str, v: Any) -> Param:
    """A parameter given from Python: a tuple is a range, a list the choices."""
    if isinstance(v, Param):
        return v
    if isinstance(v, tuple) and len(v) in (2, 3):
        tail = [] if len(v) == 2 else [str(v[2])]
        return parse_param(f"{key}={':'.join([value_text(v[0]), value_text(v[1]), *tail])}")
    if isinstance(v, list) and v:
        return parse_param(f"{key}={','.join(value_text(x) for x in v)}")
    raise TuneError(f"--param {key}: {v!r} is not allowed: give (low, high), (low, high, 'log') "
                    "or a list of choices")  # fmt: skip


def parse_params(params: ParamsArg) -> tuple[Param, ...]:
    """A study's parameters from what a caller gives (see :data:`ParamsArg`), each key once.

    Raises:
        TuneError: a malformed parameter (see :func:`parse_param`), a key twice, or none.
    """
    items: list[Param] = []
    if isinstance(params, Mapping):
        items = [_param_of(str(k), v) for k, v in params.items()]
    elif isinstance(params, str):
        items = [parse_param(params)]
    else:
        items = [p if isinstance(p, Param) else parse_param(p) for p in params]
    if not items:
        raise TuneError("--param: no parameter to tune: give one or more KEY=LOW:HIGH")
    keys = [p.key for p in items]
    for k in keys:
        if keys.count(k) > 1:
            raise TuneError(f"--param {k}: given twice; give each key once")
    return tuple(items)


@dataclass(frozen=True)
class Objective:
    """What a study optimises: the mean over the seeds of one metric.

    Attributes:
        metric: a name of :data:`swarmband.metrics.METRIC_NAMES`.
        direction: ``"minimize"`` or ``"maximize"``.
    """

    metric: str
    direction: str

    @property
    def text(self) -> str:
        """``--minimize spacing_cv``."""
        return f"--{self.direction} {self.metric}"

    def better(self, a: float, b: float) -> bool:
        """Whether value ``a`` beats ``b``."""
        return a < b if self.direction == "minimize" else a > b


def parse_objective(minimize: str | None, maximize: str | None) -> Objective:
    """The objective from ``--minimize METRIC`` or ``--maximize METRIC`` (exactly one).

    Raises:
        TuneError: neither or both given, or a metric that is not one.
    """
    from swarmband import metrics

    if (minimize is None) == (maximize is None):
        what = "neither" if minimize is None else "both"
        raise TuneError(f"--minimize / --maximize: {what} given; give exactly one METRIC, e.g. "
                        "--minimize spacing_cv")  # fmt: skip
    direction, metric = ("minimize", minimize) if minimize is not None else ("maximize", maximize)
    assert metric is not None
    names = tuple(metrics.METRIC_NAMES)
    if metric not in names:
        raise TuneError(f"--{direction} {metric!r}: not a metric; METRIC is one of "
                        f"{', '.join(names)}")  # fmt: skip
    return Objective(metric, direction)


@dataclass(frozen=True)
class TuneSpec:
    """What a study folder holds (``tune.toml``): the same settings resume it, others are
    refused.

    Attributes:
        scenario: the name the runs load (a built-in name or an absolute file path).
        digest: SHA-256 of the scenario with ``--set`` applied, fully resolved (what every
            trial starts from); a comment edit of the file changes nothing.
        params: the parameters searched.
        objective: the metric and its direction.
        goals: what every seed of a winning trial meets.
        seeds: the seeds each trial runs.
        overrides: ``--set``, for every trial.
        sampler: ``"tpe"``, ``"cmaes"`` or ``"random"``.
        seed: the sampler's seed.
    """

    scenario: str
    digest: str
    params: tuple[Param, ...]
    objective: Objective
    goals: tuple[Any, ...]
    seeds: list[int]
    overrides: dict[str, Any] = field(default_factory=dict)
    sampler: str = "tpe"
    seed: int = 0

    def to_toml(self) -> str:
        """``tune.toml``'s text."""
        data = {
            "tune": {"version": 1, "scenario": self.scenario, "digest": self.digest,
                     "seeds": seeds_text(self.seeds), "sampler": self.sampler,
                     "seed": self.seed, self.objective.direction: self.objective.metric,
                     "goals": [g.expr for g in self.goals]},
            "set": self.overrides,
            "params": [p.record() for p in self.params],
        }  # fmt: skip
        return "# What this study folder holds: swarmband tune resumes it only so.\n" + (
            tomli_w.dumps(data)
        )

    @classmethod
    def from_toml(cls, text: str) -> TuneSpec:
        """The spec ``tune.toml`` records (see :meth:`to_toml`)."""
        from swarmband.sweep.spec import parse_goals, parse_seeds

        data = tomllib.loads(text)
        t = data["tune"]
        params = []
        for p in data["params"]:
            if p["kind"] == "categorical":
                params.append(Param(p["key"], "categorical", choices=tuple(p["choices"])))
            else:
                params.append(Param(p["key"], p["kind"], p["low"], p["high"], p["log"]))
        direction = "minimize" if "minimize" in t else "maximize"
        return cls(
            t["scenario"], t["digest"], tuple(params), Objective(t[direction], direction),
            parse_goals(t["goals"]), parse_seeds(t["seeds"]), dict(data.get("set", {})),
            t["sampler"], int(t["seed"]),
        )  # fmt: skip

    def differences(self, other: TuneSpec) -> list[str]:
        """What makes ``other`` another study than this one, each as one phrase."""
        out = []
        if (self.scenario, self.digest) != (other.scenario, other.digest):
            out.append(f"its scenario is {self.scenario} (with its --set) as it was then")
        if [p.record() for p in self.params] != [p.record() for p in other.params]:
            out.append(f"its parameters are {' '.join(p.text for p in self.params)}")
        if self.objective != other.objective:
            out.append(f"its objective is {self.objective.text}")
        if [g.expr for g in self.goals] != [g.expr for g in other.goals]:
            goals = " ".join(f"--goal {g.expr}" for g in self.goals) or "no --goal"
            out.append(f"its goals are {goals}")
        if self.seeds != other.seeds:
            out.append(f"its seeds are {seeds_text(self.seeds)}")
        if self.overrides != other.overrides:
            out.append("its --set is " + (" ".join(
                f"{k}={value_text(v)}" for k, v in self.overrides.items()) or "(none)"))
        if (self.sampler, self.seed) != (other.sampler, other.seed):
            out.append(f"its sampler is --sampler {self.sampler} --seed {self.seed}")
        return out


def make_tune_spec(
    scenario: str, params: ParamsArg, objective: Objective, goals: GoalsArg, seeds: SeedsArg,
    overrides: OverridesArg, sampler: str, seed: int,
) -> TuneSpec:  # fmt: skip
    """A study's settings from what a caller gives, checked for form (the values are checked
    against the scenario by :func:`swarmband.tune.study.plan_tune`); ``digest`` is left empty.

    Raises:
        TuneError: a malformed parameter, goal, seed list or ``--set``; a key both tuned
            and set; an unknown sampler; a sampler seed that is not an integer >= 0.
    """
    ps = parse_params(params)
    try:  # the sweep's rules for seeds, --set and goals, and its reserved keys
        sweep = make_spec(scenario, {p.key: list(p.edges()) for p in ps}, seeds, overrides, goals)
    except SweepError as e:
        text = str(e).replace("--grid ", "--param ").replace("in a sweep", "in a study")
        raise TuneError(text) from None
    if sampler not in SAMPLERS:
        raise TuneError(f"--sampler {sampler!r}: not allowed: one of {', '.join(SAMPLERS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise TuneError(f"--seed {seed!r}: must be an integer >= 0")
    return TuneSpec(sweep.scenario, "", ps, objective, sweep.goals, sweep.seeds,
                    dict(sweep.overrides), sampler, seed)  # fmt: skip
