"""What a sweep runs: the scenario, the grid of overrides, the seeds; its goals; ``sweep.toml``.

A sweep is every combination of the grid's values (a *cell*) times every seed. A cell's runs
are named ``<cell>-seed<k>``, the name of its part file (``parts/<name>.json``) and, with
``--keep-runs``, of its run folder (``runs/<name>/``). ``sweep.toml`` records what the folder
holds, so that a second call with the same settings resumes it and one with other settings
is refused. Its goals (``--goal spacing_cv<=0.05``, :class:`Goal`) are recorded there too,
but they change no run: a call with other goals resumes the folder and replaces them.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from swarmband import metrics
from swarmband.errors import InvalidInput
from swarmband.scenarios import builtin_names, builtin_text
from swarmband.scenarios.loader import parse_override

#: The file that says what a sweep folder holds.
SWEEP_FILE = "sweep.toml"
#: At most this many seeds, and this many runs in one sweep (a typo like 0-1e9 is refused).
MAX_SEEDS = 1_000_000
MAX_RUNS = 10_000_000
#: Keys a sweep sets itself: ``sim.seed`` comes from ``--seeds``.
_RESERVED = {"sim.seed": "the seed comes from --seeds"}


class SweepError(InvalidInput):
    """Bad input to a sweep (its grid, seeds, overrides, goals or folder): one line."""


#: A goal's comparisons, as written in ``--goal``.
GOAL_OPS = ("<=", ">=", "==")
_GOAL_FORM = "expected METRIC<=NUMBER, METRIC>=NUMBER or METRIC==NUMBER (e.g. spacing_cv<=0.05)"
_GOAL_RE = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|==)\s*(\S*)\s*")
_NUMBER_RE = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


@dataclass(frozen=True)
class Goal:
    """What every run of a cell should achieve: ``metric op value``, e.g. ``spacing_cv<=0.05``.

    A run meets it when its metric compares so with ``value`` (``==`` exactly); an undefined
    metric (NaN: ``time_to_band`` when the swarm never settled) meets no goal.

    Attributes:
        metric: a name of :data:`swarmband.metrics.METRIC_NAMES`.
        op: ``"<="``, ``">="`` or ``"=="``.
        value: the number compared with.
        number: the number as written (``0.05``), for :attr:`expr`.
    """

    metric: str
    op: str
    value: float
    number: str

    @property
    def expr(self) -> str:
        """The goal as ``--goal`` writes it, without spaces: ``spacing_cv<=0.05``."""
        return f"{self.metric}{self.op}{self.number}"

    def meets(self, x: float) -> bool:
        """Whether one run's value meets the goal (NaN never does)."""
        if math.isnan(x):
            return False
        if self.op == "<=":
            return x <= self.value
        if self.op == ">=":
            return x >= self.value
        return x == self.value


def _metric_names() -> tuple[str, ...]:
    """The metrics a goal may name, read when it is checked (never a copy of the list)."""
    return tuple(metrics.METRIC_NAMES)


def _check_metric(name: str, where: str, known: Sequence[str] | None) -> None:
    names = _metric_names() if known is None else tuple(known)
    if name not in names:
        raise SweepError(f"{where}: {name!r} is not a metric; METRIC is one of {', '.join(names)}")


def parse_goal(item: str, *, known: Sequence[str] | None = None) -> Goal:
    """``"METRIC<=NUMBER"``, ``"METRIC>=NUMBER"`` or ``"METRIC==NUMBER"`` (``--goal``) -> a
    :class:`Goal`; spaces around the parts are allowed.

    Args:
        item: the goal's text.
        known: the metrics allowed (default: :data:`swarmband.metrics.METRIC_NAMES`, read
            now).

    Raises:
        SweepError: not that form, a number that is not a finite decimal number, or a
            metric that is not one of ``known``; one line, naming the goal and what is
            allowed.
    """
    where = f"--goal {item!r}"
    if _GOAL_RE.fullmatch(item) is None:
        names = ", ".join(_metric_names() if known is None else known)
        raise SweepError(f"{where}: {_GOAL_FORM}, METRIC one of {names}")
    goal = _split_goal(item)
    _check_metric(goal.metric, where, known)
    return goal


def _split_goal(item: str) -> Goal:
    """A goal's parts, its metric not checked.

    Raises:
        SweepError: not the form ``METRIC<=NUMBER`` (``>=``, ``==``), or not a number.
    """
    where = f"--goal {item!r}"
    m = _GOAL_RE.fullmatch(item)
    if m is None:
        raise SweepError(f"{where}: {_GOAL_FORM}")
    name, op, number = m.groups()
    if not _NUMBER_RE.fullmatch(number):
        raise SweepError(f"{where}: {number!r} is not a number; {_GOAL_FORM}")
    value = float(number)
    if not math.isfinite(value):  # 1e999
        raise SweepError(f"{where}: {number!r} is not a finite number; {_GOAL_FORM}")
    return Goal(name, op, value, number)


def _goal_of(metric: Any, op: Any, value: Any) -> Goal:
    """A goal given as ``(metric, op, number)``."""
    where = f"--goal {(metric, op, value)!r}"
    if not isinstance(metric, str):
        raise SweepError(f"{where}: the metric must be a name; {_GOAL_FORM}")
    if op not in GOAL_OPS:
        raise SweepError(f"{where}: {op!r} is not allowed: the comparison is <=, >= or ==")
    _check_metric(metric, where, None)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SweepError(f"{where}: {value!r} is not a number; {_GOAL_FORM}")
    if not math.isfinite(value):
        raise SweepError(f"{where}: {value!r} is not a finite number; {_GOAL_FORM}")
    number = str(value) if isinstance(value, int) else repr(float(value))
    return Goal(metric, str(op), float(value), number)


#: What a caller may give as a sweep's goals (see :func:`parse_goals`).
GoalsArg = str | Goal | Mapping[str, Sequence[Any]] | Sequence[Any] | None
#: A grid as callers give it: ``{"section.key": [values]}`` or ``["KEY=V1,V2", ...]``.
GridArg = Mapping[str, Sequence[Any]] | Sequence[str] | None
#: Seeds as callers give them: ``"0-99"``, ``"0,3,7"``, ``5`` or a list of seeds.
SeedsArg = str | int | Sequence[int]
#: Overrides as callers give them: ``{"section.key": value}`` or ``["KEY=VALUE", ...]``.
OverridesArg = Mapping[str, Any] | Sequence[str] | None


def parse_goals(goals: GoalsArg) -> tuple[Goal, ...]:
    """A sweep's goals from what a caller gives, checked before anything runs.

    Accepted: ``["spacing_cv<=0.05", "collisions<=0"]`` (as ``--goal``), one such string,
    ``[("spacing_cv", "<=", 0.05), ...]``, ``{"spacing_cv": ("<=", 0.05), ...}``, or
    :class:`Goal` objects; None or empty for no goals.

    Raises:
        SweepError: a malformed goal, an unknown metric, or the same goal twice.
    """
    if goals is None:
        return ()
    items: list[Any]
    if isinstance(goals, str | Goal):
        items = [goals]
    elif isinstance(goals, Mapping):
        items = []
        for k, v in goals.items():
            if isinstance(v, str) or not isinstance(v, Sequence) or len(v) != 2:
                raise SweepError(
                    f"--goal {k!r}: give {{metric: (op, number)}}, e.g. "
                    "{'spacing_cv': ('<=', 0.05)}, got " + repr(v)
                )
            items.append((k, *v))
    elif isinstance(goals, Sequence):
        items = list(goals)
    else:
        raise SweepError(f"goals: {goals!r} is not allowed: give a list of METRIC<=NUMBER strings")
    out: dict[tuple[str, str, float], Goal] = {}
    for item in items:
        if isinstance(item, Goal):
            _check_metric(item.metric, f"--goal {item.expr!r}", None)
            goal = item
        elif isinstance(item, str):
            goal = parse_goal(item)
        elif isinstance(item, tuple | list) and len(item) == 3:
            goal = _goal_of(*item)
        else:
            raise SweepError(
                f"goals: {item!r} is not allowed: give METRIC<=NUMBER strings (or "
                "(metric, op, number) tuples)"
            )
        key = (goal.metric, goal.op, goal.value)
        if key in out:
            first = out[key].expr
            again = "" if first == goal.expr else f" (as {first!r})"
            raise SweepError(f"--goal {goal.expr!r}: given twice{again}; give each goal once")
        out[key] = goal
    return tuple(out.values())


@dataclass(frozen=True)
class Cell:
    """One combination of the grid's values.

    Attributes:
        index: its place in the grid's order (the first key varies slowest).
        values: ``{key: value}`` for every grid key, in the grid's order.
        name: a file-name-safe label, ``c<index>-<leaf>=<value>-...``.
    """

    index: int
    values: dict[str, Any]
    name: str

    @property
    def label(self) -> str:
        """The values as people read them: ``swarm.n_robots=5, formation.gamma=0.5``."""
        return ", ".join(f"{k}={value_text(v)}" for k, v in self.values.items()) or "(no grid)"


@dataclass(frozen=True)
class Run:
    """One run of a sweep: a cell and a seed."""

    cell: Cell
    seed: int

    @property
    def name(self) -> str:
        return f"{self.cell.name}-seed{self.seed}"


@dataclass(frozen=True)
class SweepSpec:
    """The settings of a sweep, as ``sweep.toml`` records them.

    Attributes:
        scenario: a built-in name, or the absolute path of a scenario file (the workers
            read it there: on a cluster it must be at that path on every worker).
        grid: ``{"section.key": [value, ...]}``, in the order given.
        seeds: the seeds, each run once per cell.
        overrides: ``{"section.key": value}`` applied to every run (``--set``).
        digest: SHA-256 of the scenario's text, as it was read when the sweep was checked.
        resolved: SHA-256 of every cell's fully resolved scenario (:func:`resolved_digest`),
            what the runs are given: a sweep is resumed only where they are the same (a
            folder begun before it was recorded compares :attr:`digest` instead).
        goals: what every run of a cell should achieve, judged in the summary. They change
            no run: :meth:`differences` ignores them, and a sweep resumed with other goals
            records those.
    """

    scenario: str
    grid: dict[str, list[Any]]
    seeds: list[int]
    overrides: dict[str, Any] = field(default_factory=dict)
    digest: str = ""
    goals: tuple[Goal, ...] = ()
    resolved: str = ""

    def cells(self) -> list[Cell]:
        """Every combination of the grid's values (one cell, with no values, for no grid)."""
        keys = list(self.grid)
        leaves = _leaf_names(keys)
        combos = itertools.product(*(self.grid[k] for k in keys))
        out = []
        for i, combo in enumerate(combos):
            values = dict(zip(keys, combo, strict=True))
            parts = [f"c{i}"] + [f"{leaves[k]}={value_text(v)}" for k, v in values.items()]
            out.append(Cell(i, values, _safe_name("-".join(parts))))
        return out

    def runs(self) -> list[Run]:
        """Every run, cell by cell, seed by seed."""
        return [Run(c, s) for c in self.cells() for s in self.seeds]

    def run_overrides(self, cell: Cell) -> dict[str, Any]:
        """The overrides of one cell's runs: ``--set`` and the cell's grid values."""
        return {**self.overrides, **cell.values}

    def to_toml(self) -> str:
        data: dict[str, Any] = {
            "scenario": self.scenario,
            "scenario_sha256": self.digest,
            "resolved_sha256": self.resolved,
            "seeds": list(self.seeds),
            "overrides": dict(self.overrides),
            "goals": [g.expr for g in self.goals],
            "grid": {k: list(v) for k, v in self.grid.items()},
        }
        head = (
            "# swarmband sweep: what this folder holds. The same command resumes it; one with\n"
            "# another scenario, grid, seeds or --set is refused. Other --goal values resume\n"
            "# it too (goals change no run): they replace the goals here and the summary.\n"
        )
        return head + tomli_w.dumps(data)

    @classmethod
    def from_toml(cls, text: str) -> SweepSpec:
        data = tomllib.loads(text)
        return cls(
            scenario=str(data["scenario"]),
            grid={str(k): list(v) for k, v in dict(data.get("grid", {})).items()},
            seeds=[int(s) for s in data["seeds"]],
            overrides=dict(data.get("overrides", {})),
            digest=str(data.get("scenario_sha256", "")),
            goals=_recorded_goals(data.get("goals", [])),
            resolved=str(data.get("resolved_sha256", "")),
        )

    def differences(self, other: SweepSpec) -> list[str]:
        """What differs between two sweeps' settings (empty: the same sweep). The order of
        the grid's keys and values and of the seeds does not matter; nor do the goals
        (they change no run). The scenarios are compared by what their runs are given
        (:attr:`resolved`) where both record it, else by their text; ``other`` not yet
        resolved is compared by that later."""
        out = []
        if self.scenario != other.scenario:
            out.append(f"scenario {other.scenario!r} (it holds {self.scenario!r})")
        elif self.resolved and other.resolved:
            if self.resolved != other.resolved:
                out.append(
                    f"the scenario {self.scenario} has changed since (its runs would differ: "
                    "the file was edited, or this swarmband resolves it otherwise)"
                )
        elif not self.resolved and self.digest != other.digest:
            out.append(f"the scenario file {self.scenario} has changed since")
        if _canonical_grid(self.grid) != _canonical_grid(other.grid):
            out.append(f"grid {_grid_text(other.grid)} (it holds {_grid_text(self.grid)})")
        if sorted(set(self.seeds)) != sorted(set(other.seeds)):
            out.append(f"seeds {seeds_text(other.seeds)} (it holds {seeds_text(self.seeds)})")
        if _canonical(self.overrides) != _canonical(other.overrides):
            out.append(f"--set {_set_text(other.overrides)} (it holds {_set_text(self.overrides)})")
        return out


def _recorded_goals(items: Any) -> tuple[Goal, ...]:
    """The goals ``sweep.toml`` records, read as written. Any metric name is taken (one
    recorded before a metric was renamed) and an entry that cannot be read is left out:
    the goals change no run, and a call that resumes the folder gives its own."""
    out = []
    for item in items if isinstance(items, list) else []:
        try:
            out.append(_split_goal(str(item)))
        except SweepError:
            continue
    return tuple(out)


def value_text(v: Any) -> str:
    """A grid value as TOML writes it (``0.5``, ``true``, ``"x"`` without quotes, ``[1, 2]``)."""
    if isinstance(v, str):
        return v
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def _leaf_names(keys: list[str]) -> dict[str, str]:
    """Each key's last part (``gamma`` for ``formation.gamma``), or the whole key where two
    keys share their last part."""
    leaves = [k.rsplit(".", 1)[-1] for k in keys]
    pairs = zip(keys, leaves, strict=True)
    return {k: (leaf if leaves.count(leaf) == 1 else k) for k, leaf in pairs}


def _safe_name(text: str, limit: int = 96) -> str:
    name = re.sub(r"[^A-Za-z0-9._=+-]+", "_", text).strip("_")
    return name[:limit]


def _canonical(x: Any) -> Any:
    """A value compared by content (ints and equal floats alike, dicts by key)."""
    if isinstance(x, Mapping):
        return sorted((str(k), _canonical(v)) for k, v in x.items())
    if isinstance(x, list | tuple):
        return [_canonical(v) for v in x]
    if isinstance(x, bool) or not isinstance(x, int | float):
        return repr(x)
    return repr(float(x))


def _canonical_grid(grid: Mapping[str, list[Any]]) -> list[tuple[str, list[str]]]:
    return sorted((k, sorted(repr(_canonical(v)) for v in vs)) for k, vs in grid.items())


def _grid_text(grid: Mapping[str, list[Any]]) -> str:
    if not grid:
        return "(none)"
    return " ".join(f"{k}={','.join(value_text(v) for v in vs)}" for k, vs in grid.items())


def _set_text(overrides: Mapping[str, Any]) -> str:
    if not overrides:
        return "(none)"
    return " ".join(f"{k}={value_text(v)}" for k, v in overrides.items())


def seeds_text(seeds: Sequence[int]) -> str:
    """Seeds written compactly: ``0-99``, ``0,3,7``."""
    s = sorted(set(seeds))
    parts: list[str] = []
    i = 0
    while i < len(s):
        j = i
        while j + 1 < len(s) and s[j + 1] == s[j] + 1:
            j += 1
        parts.append(str(s[i]) if i == j else f"{s[i]}-{s[j]}")
        i = j + 1
    return ",".join(parts)


def parse_seeds(
    text: str | int | Sequence[int], *, flag: str = "--seeds", noun: str = "seed"
) -> list[int]:
    """``"0-99"``, ``"0,3,7"``, ``"5"`` (or a mix, ``"0-9,20"``), an int or a list of ints
    -> the seeds, in order. ``flag`` and ``noun`` name them in the errors (``--robots``,
    ``robot`` for a list of robot ids).

    Raises:
        SweepError: not that form, a negative seed, an empty range, a seed given twice
            (``0,0`` or ``0-5,3``), or more than :data:`MAX_SEEDS` seeds.
    """
    if isinstance(text, bool):
        raise SweepError(f"{flag}: {text!r} is not allowed: give {noun}s like 0-99, 0,3,7 or 5")
    items: list[int] = []
    if isinstance(text, int):
        if text < 0:
            raise SweepError(f"{noun}s: {text!r} is not allowed: must be a non-negative integer")
        items = [text]
    elif isinstance(text, str):
        for part in text.split(","):
            part = part.strip()
            m = re.fullmatch(r"(\d+)\s*-\s*(\d+)", part)
            if m:
                a, b = int(m.group(1)), int(m.group(2))
                if b < a:
                    raise SweepError(f"{flag}: {part!r} is an empty range: write A-B with A <= B")
                if b - a + 1 > MAX_SEEDS:
                    raise SweepError(f"{flag}: {part!r} is more than {MAX_SEEDS:,} {noun}s")
                items.extend(range(a, b + 1))
            elif re.fullmatch(r"\d+", part):
                items.append(int(part))
            else:
                raise SweepError(
                    f"{flag}: {text!r} is not allowed: give {noun}s like 0-99, 0,3,7 or 5 "
                    "(non-negative integers)"
                )
    else:
        for s in text:
            if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                raise SweepError(f"{noun}s: {s!r} is not allowed: must be a non-negative integer")
            items.append(int(s))
    if not items:
        raise SweepError(f"{flag}: no {noun}s given")
    seen: dict[int, None] = {}
    for s in items:  # each seed is one run per cell: a repeat would silently be dropped
        if s in seen:
            given = f" in {text!r}" if isinstance(text, str) else ""
            raise SweepError(f"{flag}: {noun} {s} is given twice{given}; give each {noun} once")
        seen[s] = None
        if len(seen) > MAX_SEEDS:
            raise SweepError(f"{flag}: more than {MAX_SEEDS:,} {noun}s are not allowed")
    return list(seen)


def split_outside(raw: str, sep: str = ",") -> Iterator[str]:
    """Split ``1,2,[3,4],"a,b"`` at the ``sep`` characters outside brackets and quotes."""
    depth, quote, start = 0, "", 0
    for i, ch in enumerate(raw):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == sep and depth == 0:
            yield raw[start:i]
            start = i + 1
    yield raw[start:]


def parse_grid_item(item: str) -> tuple[str, list[Any]]:
    """``"KEY=V1,V2,..."`` (``--grid``) -> (key, values); each value is read as TOML, as
    ``--set`` reads its value (``5``, ``0.5``, ``true``, ``[1, 2]``, a bare string).

    Raises:
        SweepError: no ``=``, a key that is not ``section.key``, or an empty value.
    """
    if "=" not in item:
        raise SweepError(f"--grid {item}: expected KEY=V1,V2,... e.g. swarm.n_robots=5,10,25")
    key, raw = item.split("=", 1)
    key = key.strip()
    values = []
    for text in split_outside(raw):
        if not text.strip():
            raise SweepError(f"--grid {item}: an empty value; expected KEY=V1,V2,...")
        values.append(parse_value(key, text, f"--grid {item}"))
    return key, values


def parse_value(key: str, text: str, where: str) -> Any:
    """One value of ``key`` written as on the command line, read as TOML (``5``, ``0.5``,
    ``true``, ``[1, 2]``, a bare string).

    Raises:
        SweepError: a key that is not ``section.key``, or no value TOML can hold; the
            message begins with ``where``.
    """
    try:
        _, value = parse_override(f"{key}={text}")
    except InvalidInput as e:
        raise SweepError(f"{where}: {getattr(e, 'message', e)}") from None
    return value


def parse_set_item(item: str) -> tuple[str, Any]:
    """``"section.key=value"`` (``--set``) -> (key, value), the value read as TOML."""
    if "=" not in item:
        raise SweepError(f"--set {item}: expected section.key=value")
    key, raw = item.split("=", 1)
    return key.strip(), parse_value(key.strip(), raw, f"--set {item}")


def make_spec(
    scenario: str, grid: GridArg, seeds: SeedsArg, overrides: OverridesArg, goals: GoalsArg = None
) -> SweepSpec:
    """The sweep's settings from what a caller gives (mappings, or the command line's
    ``KEY=...`` strings), checked for form; the values are checked against the scenario by
    :func:`swarmband.sweep.validate`. ``goals``: as :func:`parse_goals` takes them.

    Raises:
        SweepError: a malformed grid, seed list, override or goal (or a goal's unknown
            metric); a key in both the grid and ``--set``; ``sim.seed`` (it comes from the
            seeds); too many runs.
    """
    g: dict[str, list[Any]] = {}
    if isinstance(grid, str):
        raise SweepError("grid must be a mapping {'section.key': [values]} or KEY=V1,V2 strings")
    if isinstance(grid, Mapping):
        for k, vs in grid.items():
            if isinstance(vs, str) or not isinstance(vs, Sequence):
                raise SweepError(f"--grid {k}: the values must be a list, got {vs!r}")
            g[str(k)] = list(vs)
    elif grid is not None:
        for item in grid:
            k, vs = parse_grid_item(item)
            if k in g:
                raise SweepError(f"--grid {k}: given twice; list all its values in one --grid")
            g[k] = vs
    for k, vs in g.items():
        if not vs:
            raise SweepError(f"--grid {k}: no values")
        texts = [repr(_canonical(v)) for v in vs]
        if len(set(texts)) != len(texts):
            raise SweepError(f"--grid {k}: a value is given twice")
    o: dict[str, Any] = {}
    if isinstance(overrides, str):
        raise SweepError("overrides must be a mapping {'section.key': value} or a list")
    if isinstance(overrides, Mapping):
        o = {str(k): v for k, v in overrides.items()}
    elif overrides is not None:
        for item in overrides:
            k, v = parse_set_item(item)
            o[k] = v
    for k in [*g, *o]:
        if k in _RESERVED:
            raise SweepError(f"{k}: may not be set in a sweep: {_RESERVED[k]}")
    both = sorted(set(g) & set(o))
    if both:
        raise SweepError(f"--grid {both[0]}: also given with --set; give it in one of them")
    seed_list = parse_seeds(seeds)
    n_runs = math.prod(len(v) for v in g.values()) * len(seed_list)
    if n_runs > MAX_RUNS:
        raise SweepError(f"the sweep has {n_runs:,} runs, at most {MAX_RUNS:,} are allowed")
    goal_list = parse_goals(goals)
    name, digest = scenario_identity(scenario)
    return SweepSpec(name, g, seed_list, o, digest, goal_list)


def resolved_digest(scenarios: Mapping[str, str]) -> str:
    """SHA-256 of the cells' resolved scenarios (``{cell name: TOML}``), whatever the order
    of the grid's values."""
    h = hashlib.sha256()
    for text in sorted(scenarios.values()):
        h.update(hashlib.sha256(text.encode()).digest())
    return h.hexdigest()


def scenario_identity(scenario: str) -> tuple[str, str]:
    """(the name the workers load: a built-in name or an absolute file path, the SHA-256 of
    the scenario's text). A file that cannot be read is left to the loader to report."""
    if scenario in builtin_names():
        return scenario, hashlib.sha256(builtin_text(scenario).encode()).hexdigest()
    p = Path(scenario)
    try:
        return str(p.resolve()), hashlib.sha256(p.read_bytes()).hexdigest()
    except OSError:
        return scenario, ""
