"""``run_tune``: an Optuna study over a scenario's keys, each trial a set of seeded runs on Dask.

1. :func:`plan_tune` checks everything before any run: the parameters', objective's,
   goals' and seeds' form, the folder (new, empty, or this same study begun earlier), and
   both ends of every range and every choice against the scenario (each built as a run
   would be). The scenario with ``--set`` is resolved once (every key given, file names
   absolute): every trial starts from that text, never the file.
2. :meth:`TunePlan.run` starts the cluster, opens the study in the folder (Optuna's journal
   storage, ``DIR/study.journal``) and runs trials in batches: the sampler proposes a batch
   (as many trials as keep the workers busy over the seeds), every seed of every trial runs
   on the cluster (:func:`swarmband.sweep.tasks.run_one`), then each trial is told its
   value, the mean over the seeds of the objective's metric (:func:`judge`). A trial with
   a failed run or an undefined metric fails; a trial that breaks a goal in any seed is
   kept but does not win. ``stop()`` (Ctrl-C) cancels the batch out: its trials are
   recorded as interrupted and run again, first, by the next call; the finished ones stay.
3. The outputs (:mod:`~swarmband.tune.report`) are written at the end and on a stop.

Each batch's sampler is seeded from ``--seed`` and the number of trials finished before it,
so the same command (and the same number of workers, which sets the batch size) proposes
the same trials, interrupted and resumed or not. A later call with a larger ``--trials``
continues the study; its batches then fall otherwise than those of a study begun with that
count, so its new trials are not theirs.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import math
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict, Unpack

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.sweep.cluster import ClusterOptions, distributed, open_client
from swarmband.sweep.runner import blamed, check_writable, future_record, recorded_spec
from swarmband.sweep.spec import GoalsArg, OverridesArg, SeedsArg
from swarmband.sweep.tasks import one_line, prepare_resolved, run_one
from swarmband.tune import report
from swarmband.tune.space import (
    TUNE_FILE,
    Objective,
    Param,
    ParamsArg,
    TuneError,
    TuneSpec,
    make_tune_spec,
    parse_objective,
)

if TYPE_CHECKING:
    import pandas as pd

#: The study's journal (Optuna's journal storage) in the folder.
JOURNAL = "study.journal"
#: The scenario every trial starts from (``--set`` applied, every key resolved).
BASE_FILE = "scenario.toml"
STUDY_NAME = "swarmband-tune"
#: The constraint value of a goal whose metric is undefined (NaN) in some seed: broken.
UNDEFINED = 1e9
#: Seconds between looks at ``stop()`` while a batch runs.
POLL = 0.1
_LOCK = ".tune.lock"


def optuna_module() -> Any:
    """The ``optuna`` module, imported on first use (typed as Any: see
    :func:`swarmband.sweep.cluster.distributed`)."""
    try:
        import optuna
    except ImportError:
        raise TuneError("swarmband tune needs Optuna: pip install 'swarmband[tune]'") from None
    return optuna


@dataclass
class Outcome:
    """A trial judged from its runs (:func:`judge`).

    Attributes:
        value: the objective, the mean over the seeds of its metric (None when it failed).
        error: why the trial failed (a run's error, or an undefined objective), else None.
        means: each metric's mean over the seeds (NaN where a seed's is undefined).
        per_seed: each metric's value in each seed, in the order of the seeds.
        constraints: one per goal, <= 0 where every seed meets it (what Optuna's
            constrained samplers read).
        feasible: every seed meets every goal.
    """

    value: float | None
    error: str | None
    means: dict[str, float] = field(default_factory=dict)
    per_seed: dict[str, list[float]] = field(default_factory=dict)
    constraints: list[float] = field(default_factory=list)
    feasible: bool = False


def violation(op: str, target: float, x: np.ndarray) -> float:
    """How far the worst seed is from meeting ``metric op target`` (<= 0: every seed meets
    it); :data:`UNDEFINED` where a seed's value is NaN."""
    if np.isnan(x).any():
        return UNDEFINED
    if op == "<=":
        return float(np.max(x - target))
    if op == ">=":
        return float(np.max(target - x))
    return float(np.max(np.abs(x - target)))


def judge(spec: TuneSpec, records: list[dict[str, Any]]) -> Outcome:
    """A trial's value, goals and metrics from its runs' records (one per seed, in the order
    of ``spec.seeds``, as :func:`swarmband.sweep.tasks.run_one` returns them)."""
    for seed, r in zip(spec.seeds, records, strict=True):
        if r["status"] != "ok":
            return Outcome(None, f"seed {seed}: {r['error']}")
    names = list(records[0]["metrics"])
    per_seed = {m: [float(r["metrics"].get(m, math.nan)) for r in records] for m in names}
    means = {m: float(np.mean(v)) for m, v in per_seed.items()}
    metric = spec.objective.metric
    x = np.asarray(per_seed.get(metric, [math.nan]), dtype=np.float64)
    cons = [violation(g.op, g.value, np.asarray(per_seed[g.metric])) for g in spec.goals]
    feasible = all(all(g.meets(v) for v in per_seed[g.metric]) for g in spec.goals)
    if np.isnan(x).any():
        seeds = ", ".join(str(s) for s, v in zip(spec.seeds, x, strict=True) if math.isnan(v))
        return Outcome(None, f"{metric} is undefined (NaN) in seed {seeds}", means, per_seed,
                       cons, False)  # fmt: skip
    return Outcome(float(np.mean(x)), None, means, per_seed, cons, feasible)


class TuneProgress(TypedDict):
    """Where a study stands, as given to its ``progress`` callback: ``total`` trials wanted,
    ``done`` finished (this call's and earlier ones'), ``failed`` of those, ``best`` the
    best value so far (None before a trial wins)."""

    total: int
    done: int
    failed: int
    best: float | None


class TuneOptions(ClusterOptions, total=False):
    """How a study runs (the keywords of :func:`run_tune` and :meth:`TunePlan.run`).

    Keys:
        workers, scheduler: the cluster (:class:`~swarmband.sweep.cluster.ClusterOptions`).
        figures: draw ``DIR/figures/``; default True.
        progress: called with a :class:`TuneProgress` after each batch.
        stop: polled while a batch runs; True cancels it (the next call runs it again).
    """

    progress: Callable[[TuneProgress], None] | None


@dataclass
class TuneResult:
    """What a study found (also in ``DIR``).

    Attributes:
        best: the winning trial's values, ``{"section.key": value}`` (None: no trial met
            every goal).
        best_value: its objective, the mean over the seeds.
        best_trial: its trial number.
        trials: ``trials.parquet`` as a DataFrame, one row per trial.
        out: the study's folder.
        ran: trials finished by this call.
        interrupted: ``stop()`` ended the call before every trial ran.
    """

    best: dict[str, Any] | None
    best_value: float | None
    best_trial: int | None
    trials: pd.DataFrame
    out: Path
    ran: int = 0
    interrupted: bool = False


def finished(trial: Any) -> bool:
    """A trial that counts towards ``--trials``: complete, or failed with its error (not
    one interrupted, which runs again)."""
    return report.state_of(trial) in ("complete", "failed")


def best_trial(study: Any, objective: Objective) -> Any | None:
    """The complete trial that meets every goal with the best value (the first such on a
    tie), or None."""
    best = None
    for t in study.get_trials(deepcopy=False):
        if t.state.name != "COMPLETE" or not t.user_attrs.get("feasible", False):
            continue
        if best is None or objective.better(t.value, best.value):
            best = t
    return best


def _sampler(spec: TuneSpec, offset: int) -> Any:
    """The sampler of the batch after ``offset`` finished trials, seeded from both."""
    optuna = optuna_module()
    seed = int.from_bytes(hashlib.sha256(f"{spec.seed}:{offset}".encode()).digest()[:4], "big")
    if spec.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if spec.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.TPESampler(seed=seed)  # it reads the trials' constraints (the goals)


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold the folder for this call: a second ``swarmband tune`` on it is refused."""
    with open(out / _LOCK, "a+b") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise TuneError(f"--out {out}: another swarmband tune is running on this study; "
                            "wait for it or choose another --out") from None  # fmt: skip
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@contextlib.contextmanager
def _quiet_optuna() -> Iterator[None]:
    """Optuna's own log lines (one per trial) off for the block."""
    optuna = optuna_module()
    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(before)


@dataclass
class TunePlan:
    """A study checked and ready to run (see :func:`plan_tune`).

    Attributes:
        spec: its settings.
        out: its folder.
        trials: how many trials the study should have finished (earlier calls' count).
        base: the scenario every trial starts from, resolved TOML.
        resuming: whether ``out`` holds this study begun earlier.
        warnings: what the scenario should be told, as ``(key, message)``.
    """

    spec: TuneSpec
    out: Path
    trials: int
    base: str
    resuming: bool
    warnings: list[tuple[str, str]] = field(default_factory=list)

    @property
    def source(self) -> str:
        return Path(self.spec.scenario).name

    def trial_scenario(self, values: dict[str, Any]) -> str:
        """The resolved scenario of a trial's values (raises ScenarioError where the
        scenario refuses them together)."""
        from swarmband.scenarios import resolved_toml

        plan = prepare_resolved(self.base, self.spec.seeds[0], self.source, values)
        return resolved_toml(plan.loaded.scenario)

    def run(self, **options: Unpack[TuneOptions]) -> TuneResult:
        """Run the trials the study lacks and write the outputs (see :func:`run_tune`).

        Raises:
            TuneError: ``out`` cannot be written, or another call holds it.
        """
        check_writable(self.out)
        should_stop = options.get("stop") or (lambda: False)
        with _quiet_optuna():
            if should_stop():
                return self._finish(None, 0, True, options)
            if self.resuming:  # all its trials in already: no cluster to start
                with _locked(self.out):
                    study = self._open()
                    if sum(finished(t) for t in study.get_trials(deepcopy=False)) >= self.trials:
                        return self._finish(study, 0, False, options)
            with open_client(options.get("workers"), options.get("scheduler")) as client:
                self.out.mkdir(parents=True, exist_ok=True)
                with _locked(self.out):
                    study = self._open()
                    ran, stopped = self._loop(client, study, options, should_stop)
                    return self._finish(study, ran, stopped, options)

    def _open(self) -> Any:
        """The study in the folder (made on the first call), its interrupted trials queued
        to run again."""
        from swarmband.sweep.store import write_atomic

        optuna = optuna_module()
        out = self.out
        if not (out / TUNE_FILE).is_file():
            write_atomic(out / BASE_FILE, self.base.encode())
            write_atomic(out / TUNE_FILE, self.spec.to_toml().encode())
        storage = optuna.storages.JournalStorage(
            optuna.storages.journal.JournalFileBackend(str(out / JOURNAL))
        )
        study = optuna.create_study(
            storage=storage, study_name=STUDY_NAME, load_if_exists=True,
            direction=self.spec.objective.direction,
        )  # fmt: skip
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)  # a call that was killed
            study.enqueue_trial(t.params)
        return study

    def _loop(
        self, client: Any, study: Any, options: TuneOptions, should_stop: Callable[[], bool]
    ) -> tuple[int, bool]:
        """Run batches until the study has its trials or ``stop()``; (trials run, stopped)."""
        spec = self.spec
        workers = max(1, sum(client.nthreads().values()))
        per_batch = max(1, math.ceil(workers / len(spec.seeds)))
        dists = {p.key: p.distribution() for p in spec.params}
        tell = options.get("progress") or (lambda s: None)
        ran = 0
        while True:
            trials = study.get_trials(deepcopy=False)
            done = [t for t in trials if finished(t)]
            best = best_trial(study, spec.objective)
            tell(TuneProgress(total=self.trials, done=len(done),
                              failed=sum(t.state.name == "FAIL" for t in done),
                              best=None if best is None else best.value))  # fmt: skip
            if len(done) >= self.trials:
                return ran, False
            if should_stop():
                return ran, True
            study.sampler = _sampler(spec, len(done))
            batch = [study.ask(dists) for _ in range(min(per_batch, self.trials - len(done)))]
            if self._batch(client, study, batch, should_stop):
                return ran, True
            ran += len(batch)

    def _batch(
        self, client: Any, study: Any, batch: list[Any], should_stop: Callable[[], bool]
    ) -> bool:
        """Run one batch of trials and tell each its outcome, in order; True if stopped
        (its trials are recorded as interrupted and queued to run again)."""
        optuna = optuna_module()
        spec = self.spec
        futures: dict[int, list[Any]] = {}
        refused: dict[int, str] = {}
        for trial in batch:
            try:
                text = self.trial_scenario(dict(trial.params))
            except InvalidInput as e:  # these values together are no valid scenario
                refused[trial.number] = f"the scenario refuses these values: {one_line(e)}"
                continue
            futures[trial.number] = [
                client.submit(run_one, text, s, None, spec.scenario, pure=False)
                for s in spec.seeds
            ]
        pending = [f for fs in futures.values() for f in fs]
        dd = distributed()
        try:
            while not all(f.done() for f in pending):
                if should_stop():
                    for trial in batch:
                        trial.set_user_attr("interrupted", True)
                        study.tell(trial, state=optuna.trial.TrialState.FAIL)
                        study.enqueue_trial(dict(trial.params))
                    return True
                with contextlib.suppress(dd.TimeoutError, TimeoutError):
                    dd.wait(pending, timeout=POLL)
        finally:
            left = [f for f in pending if not f.done()]
            if left:
                client.cancel(left)
        for trial in batch:
            if trial.number in refused:
                trial.set_user_attr("error", refused[trial.number])
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
                continue
            records = [future_record(f) or _lost() for f in futures[trial.number]]
            self._tell(study, trial, judge(spec, records), records)
        return False

    def _tell(self, study: Any, trial: Any, o: Outcome, records: list[dict[str, Any]]) -> None:
        optuna = optuna_module()
        trial.set_user_attr("elapsed_s", float(sum(r.get("elapsed_s") or 0.0 for r in records)))
        trial.set_user_attr("metrics", {m: _json(v) for m, v in o.means.items()})
        trial.set_user_attr("per_seed", {m: [_json(x) for x in v] for m, v in o.per_seed.items()})
        if o.error is not None:
            trial.set_user_attr("error", o.error)
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            return
        for g, c in zip(self.spec.goals, o.constraints, strict=True):
            trial.set_constraint(g.expr, c)
        trial.set_user_attr("feasible", o.feasible)
        study.tell(trial, o.value)

    def _finish(
        self, study: Any, ran: int, stopped: bool, options: TuneOptions
    ) -> TuneResult:
        """Write the outputs of what the study holds and say what it found."""
        if study is None:
            import pandas as pd

            return TuneResult(None, None, None, pd.DataFrame(), self.out, 0, stopped)
        best = best_trial(study, self.spec.objective)
        df = report.write_outputs(
            self.out, study, self.spec, best,
            None if best is None else self.trial_scenario(dict(best.params)),
            figures=options.get("figures", True), target=self.trials,
        )  # fmt: skip
        return TuneResult(
            None if best is None else dict(best.params),
            None if best is None else float(best.value),
            None if best is None else int(best.number), df, self.out, ran, stopped,
        )  # fmt: skip


def _json(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _lost() -> dict[str, Any]:
    return {"status": "error", "error": "the run was lost by the cluster", "metrics": {},
            "elapsed_s": None}  # fmt: skip


def _number_kind(annotation: Any) -> str | None:
    """``"float"`` where a schema field's type admits a float, ``"int"`` where it admits an
    integer only, else None (its unions, ``Annotated`` and ``list[...]`` looked through)."""
    seen: set[Any] = set()

    def walk(t: Any) -> None:
        args = typing.get_args(t)
        if typing.get_origin(t) is typing.Annotated:
            walk(args[0])
        elif args and typing.get_origin(t) is not typing.Literal:
            for a in args:
                walk(a)
        else:
            seen.add(t)

    walk(annotation)
    if float in seen:
        return "float"
    return "int" if int in seen else None


def key_kind(key: str) -> str | None:
    """Whether the scenario key ``section.key`` (``surfaces.0.dR_avoid``) holds a float or
    an integer, from the scenario's schema (None: neither, or no such key)."""
    from pydantic import BaseModel

    from swarmband.scenarios.schema import Scenario

    model: Any = Scenario
    annotation: Any = None
    for part in key.split("."):
        if part.isdigit() and annotation is not None:
            continue  # an entry of an array of tables: the model of its items
        fields = getattr(model, "model_fields", None)
        if fields is None or part not in fields:
            return None
        annotation = fields[part].annotation
        inner = [a for a in (annotation, *typing.get_args(annotation))
                 if isinstance(a, type) and issubclass(a, BaseModel)]  # fmt: skip
        model = inner[0] if inner else None
    return _number_kind(annotation)


def typed_as_key(p: Param) -> Param:
    """A range of its key's type: floats for a float key (``formation.dR_avoid=1:16``),
    integers for an integer key (``swarm.n_robots=8:20``); as written for another key.

    Raises:
        TuneError: a range with a fractional bound on an integer key.
    """
    kind = None if p.kind == "categorical" else key_kind(p.key)
    if kind is None or p.low is None or p.high is None:
        return p
    if kind == "float":
        return replace(p, kind="float", low=float(p.low), high=float(p.high))
    if not (float(p.low).is_integer() and float(p.high).is_integer()):
        raise TuneError(f"--param {p.text}: {p.key} is an integer: give integer bounds")
    return replace(p, kind="int", low=int(p.low), high=int(p.high))


def _check_folder(out: Path, spec: TuneSpec) -> bool:
    """Whether ``out`` holds this study begun earlier (False: new or empty).

    Raises:
        TuneError: ``out`` is a file, a folder of something else, or holds another study.
    """
    # (a call stopped before it wrote tune.toml leaves only its lock: an empty folder)
    old = recorded_spec(out, TUNE_FILE, "study", TuneSpec.from_toml, TuneError,
                        frozenset({_LOCK}))
    if old is None:
        return False
    diffs = old.differences(spec)
    if diffs:
        raise TuneError(f"--out {out}: holds another study: {'; '.join(diffs)}; choose another "
                        "--out (or the same settings, to resume it)")  # fmt: skip
    return True


def plan_tune(
    scenario: str, out: str | Path, params: ParamsArg, *, minimize: str | None = None,
    maximize: str | None = None, goals: GoalsArg = None, trials: int = 50,
    seeds: SeedsArg = "0-4", overrides: OverridesArg = None, sampler: str = "tpe",
    seed: int = 0,
) -> TunePlan:  # fmt: skip
    """Check a study before running anything (nothing is written): see :func:`run_tune`.

    Raises:
        TuneError: a malformed parameter, objective, goal, seed list, ``--set``, sampler or
            trial count; a folder that is not this study's.
        ScenarioError: a scenario or ``--set`` that is not valid, or an end of a range or a
            choice the scenario refuses (named as ``--param KEY=...``).
    """
    from swarmband.scenarios import resolved_toml
    from swarmband.sweep.spec import scenario_identity
    from swarmband.workflow import prepare

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise TuneError(f"--trials {trials!r}: must be an integer >= 1")
    objective = parse_objective(minimize, maximize)
    spec = make_tune_spec(scenario, params, objective, goals, seeds, overrides, sampler, seed)
    name, _ = scenario_identity(scenario)
    first = prepare(scenario, spec.overrides, spec.seeds[0])
    base = resolved_toml(first.loaded.scenario, base_dir=first.loaded.base_dir)
    typed = tuple(typed_as_key(p) for p in spec.params)
    spec = TuneSpec(name, hashlib.sha256(base.encode()).hexdigest(), typed, objective,
                    spec.goals, spec.seeds, spec.overrides, spec.sampler, spec.seed)  # fmt: skip
    source = Path(name).name
    for p in spec.params:  # both ends of each range and every choice, each alone
        for v in p.edges():
            try:
                prepare_resolved(base, spec.seeds[0], source, {p.key: v})
            except InvalidInput as e:
                raise blamed(e, f"--param {p.text}") from None
    out = Path(out)
    resuming = _check_folder(out, spec)
    told = [(w.key, w.message) for w in first.warnings]
    return TunePlan(spec, out, trials, base, resuming, told)


def run_tune(
    scenario: str, out: str | Path, params: ParamsArg, *, minimize: str | None = None,
    maximize: str | None = None, goals: GoalsArg = None, trials: int = 50,
    seeds: SeedsArg = "0-4", overrides: OverridesArg = None, sampler: str = "tpe",
    seed: int = 0, **options: Unpack[TuneOptions],
) -> TuneResult:  # fmt: skip
    """Search a scenario's keys for the values that make its runs best, on Optuna over Dask.

    >>> r = run_tune("examples/tune-ellipse.toml", "studies/ellipse",
    ...              {"formation.dR_avoid": (1.0, 16.0), "formation.perp_until": (5.0, 60.0)},
    ...              minimize="spacing_cv", goals=["band_fraction_final>=0.9"],
    ...              trials=40, seeds="0-4")  # doctest: +SKIP
    >>> r.best, r.best_value  # doctest: +SKIP

    Args:
        scenario: a built-in name or a scenario file.
        out: the study's folder: new, empty, or this same study begun earlier (resumed:
            only the trials it lacks run).
        params: ``{"section.key": (low, high)}`` (a number; integers when both are ints),
            ``(low, high, "log")``, or ``[a, b, c]`` (a choice); or ``["KEY=LOW:HIGH",
            "KEY=LOW:HIGH:log", "KEY=a,b,c"]`` as ``--param``.
        minimize, maximize: the metric whose mean over the seeds is the objective (exactly
            one; :data:`swarmband.metrics.METRIC_NAMES`).
        goals: ``["band_fraction_final>=0.9", ...]`` as the sweep's goals: a trial wins only
            where every seed meets every goal.
        trials: how many trials the study should have finished, earlier calls' included.
        seeds: the seeds each trial runs (``"0-4"``).
        overrides: ``{"section.key": value}`` for every trial (``--set``).
        sampler: ``"tpe"`` (Optuna's TPE, told the goals as constraints), ``"cmaes"`` or
            ``"random"`` (these two sample without the goals; they still pick the winner).
        seed: the sampler's seed.
        options: ``workers``, ``scheduler``, ``figures``, ``progress``, ``stop`` (see
            :class:`TuneOptions`).

    Returns:
        A :class:`TuneResult`: the best values and their objective (None when no trial met
        every goal), and the trials as a DataFrame.

    Raises:
        TuneError, ScenarioError: bad input (see :func:`plan_tune`), before anything runs.
    """
    if options.get("workers") is not None and options.get("scheduler") is not None:
        raise TuneError("--workers: applies to the local cluster only; not with --scheduler")
    plan = plan_tune(
        scenario, out, params, minimize=minimize, maximize=maximize, goals=goals,
        trials=trials, seeds=seeds, overrides=overrides, sampler=sampler, seed=seed,
    )  # fmt: skip
    return plan.run(**options)


__all__ = [
    "Outcome",
    "TuneOptions",
    "TunePlan",
    "TuneProgress",
    "TuneResult",
    "best_trial",
    "judge",
    "plan_tune",
    "run_tune",
]
