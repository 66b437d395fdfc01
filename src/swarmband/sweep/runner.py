"""``run_sweep``: every grid cell x seed of a scenario on Dask, resumable, into one folder.

1. :func:`plan_sweep` checks everything before any run: the grid's, seeds' and goals'
   form, the folder (new, empty, or the same sweep begun earlier; its goals may differ,
   they change no run), and every grid value and every combination of them against the
   scenario (each loaded and built as a run would be), which resolves each cell's
   scenario once: the runs are given that text, not the file. Nothing is created on disk
   until it has passed.
2. :meth:`SweepPlan.run` checks that the folder can be written, writes ``sweep.toml``,
   reads back the runs finished earlier (``parts/``; with ``retry_failed``, those that
   failed are run again), submits the others to the cluster, and keeps each result as it
   arrives. A run that fails is recorded with its error; the others go on. ``stop()`` (the
   command line's Ctrl-C / SIGTERM) cancels what is left: the next call runs only that.
3. ``runs.parquet``, ``summary.json`` and ``summary.md`` (with which goals hold per cell,
   :mod:`~swarmband.sweep.goals`) are written from the parts, at the end and on a stop;
   when every run is in, the figures too (the distributions, and the
   snapshots of each cell's worst seed, run again on the cluster to draw it).
"""

from __future__ import annotations

import errno
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, Unpack

from swarmband.errors import InvalidInput
from swarmband.io import disk
from swarmband.scenarios import ScenarioError
from swarmband.sweep import goals as goals_report
from swarmband.sweep import report, store
from swarmband.sweep.cluster import ClusterOptions, distributed, open_client
from swarmband.sweep.spec import (
    SWEEP_FILE,
    GoalsArg,
    GridArg,
    OverridesArg,
    Run,
    SeedsArg,
    SweepError,
    SweepSpec,
    make_spec,
    resolved_digest,
    scenario_identity,
    value_text,
)
from swarmband.sweep.tasks import one_line, run_one, snapshot_png

if TYPE_CHECKING:
    import pandas as pd

# Dask's client and futures (typed as Any: see swarmband.sweep.cluster.distributed).
Client = Any
Future = Any

T = TypeVar("T")

#: Seconds between looks at ``stop()`` while no result arrives.
POLL = 0.1
RUNS = "runs"


@dataclass
class SweepProgress:
    """Where a sweep stands, as given to its ``progress`` callback.

    Attributes:
        total: runs in the sweep.
        done: runs finished (this call's and those read back from an earlier one).
        failed: of those, the runs recorded with an error.
        reused: runs read back from an earlier call (not run again).
        submitted: runs this call gave to the cluster.
    """

    total: int
    done: int = 0
    failed: int = 0
    reused: int = 0
    submitted: int = 0


@dataclass
class Notice:
    """A warning about the scenario for some grid cells: its key, what it says, and the
    cells it applies to."""

    key: str
    message: str
    cells: list[str] = field(default_factory=list)


def recorded_spec(
    out: Path, marker: str, what: str, parse: Callable[[str], T],
    error: type[InvalidInput] = SweepError, ignored: frozenset[str] = frozenset(),
) -> T | None:  # fmt: skip
    """What a folder begun earlier holds: ``parse`` of the text of ``out/marker``
    (``sweep.toml``, ``tune.toml``); None for a new folder or an empty one (``ignored`` names
    do not count).

    Raises:
        ``error``: ``out`` names no folder, is a file, is a folder of something else, or its
            marker cannot be read or parsed; one line naming ``--out`` and ``what`` it is for.
    """
    if str(out) in ("", "."):
        raise error(f"--out {str(out)!r}: must name a folder for the {what}")
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise error(f"--out {out}: exists and is not a folder; choose another --out")
    if not out.is_dir():
        return None
    f = out / marker
    if not f.is_file():
        if any(p.name not in ignored for p in out.iterdir()):
            raise error(f"--out {out}: exists and is not a {what} folder (it has no {marker}); "
                        "choose another --out")  # fmt: skip
        return None
    try:
        return parse(f.read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise error(f"--out {out}: cannot read its {marker} ({e})") from None


def _check_folder(out: Path, spec: SweepSpec) -> SweepSpec | None:
    """The sweep begun earlier in ``out`` (None for a new or empty folder).

    Raises:
        SweepError: ``out`` is a file, a folder of something else, or holds another sweep
            (other goals do not make another sweep: they change no run).
    """
    old = recorded_spec(out, SWEEP_FILE, "sweep", SweepSpec.from_toml)
    if old is None:
        return None
    _refuse_other(out, old, spec)
    return old


def check_writable(out: Path) -> None:
    """Whether the sweep's folder can be written, before anything runs (``out``, or the
    nearest folder above it, where it will be made).

    Raises:
        SweepError: it cannot be written there, one line saying why.
    """
    why = disk.unwritable(out)
    if why is not None:
        raise SweepError(f"--out {out}: cannot write there ({why})")


def _refuse_other(out: Path, old: SweepSpec, spec: SweepSpec) -> None:
    """Raises SweepError where ``spec`` is not the sweep ``out`` holds (``old``)."""
    diffs = old.differences(spec)
    if diffs:
        raise SweepError(
            f"--out {out}: holds another sweep: {'; '.join(diffs)}; choose another --out "
            "(or the same settings, to resume it)"
        )


def blamed(err: InvalidInput, where: str) -> ScenarioError:
    """A scenario error caused by values a command line gave, naming them as it did
    (``--grid KEY=VALUE``, ``--param KEY=LOW:HIGH``)."""
    if isinstance(err, ScenarioError):
        return ScenarioError(where, err.key, err.message, err.at)
    return ScenarioError(where, "", " ".join(str(err).split()))


def validate(spec: SweepSpec) -> list[Notice]:
    """Load and build the scenario with every grid value, and every combination of them, as
    its runs will (:func:`swarmband.workflow.prepare`), without running anything.

    Returns:
        The scenario's warnings (dR_avoid above the bound (29), ...), with their cells.

    Raises:
        ScenarioError: the scenario or ``--set`` is at fault (as ``swarmband run`` says it),
            or a grid value or combination (named as ``--grid KEY=VALUE``).
    """
    return resolve(spec)[0]


def resolve(spec: SweepSpec) -> tuple[list[Notice], dict[str, str]]:
    """:func:`validate`, and each cell's scenario fully resolved: the scenario file, ``--set``
    and the cell's values as one TOML text with every key given and file names absolute
    (:func:`swarmband.scenarios.resolved_toml`, what a run folder's ``scenario.toml``
    holds). The runs are given that text, never the file: one edited while its sweep runs
    changes none of them.

    Returns:
        (the warnings, as :func:`validate`; ``{cell name: resolved TOML}``).

    Raises:
        ScenarioError: as :func:`validate`.
    """
    from swarmband.scenarios import resolved_toml
    from swarmband.workflow import Prepared, prepare

    def resolved(plan: Prepared) -> str:
        return resolved_toml(plan.loaded.scenario, base_dir=plan.loaded.base_dir)

    seed = spec.seeds[0]
    base = prepare(spec.scenario, spec.overrides, seed)  # the scenario and --set alone
    told: dict[tuple[str, str], Notice] = {}

    def note(plan_warnings: list[Any], where: str) -> None:
        for w in plan_warnings:
            told.setdefault((w.key, w.message), Notice(w.key, w.message)).cells.append(where)

    for key, values in spec.grid.items():  # each value alone: the error names it exactly
        for v in values:
            try:
                prepare(spec.scenario, {**spec.overrides, key: v}, seed)
            except InvalidInput as e:
                raise blamed(e, f"--grid {key}={value_text(v)}") from None
    cells = spec.cells()
    scenarios: dict[str, str] = {}
    if not spec.grid:
        note(base.warnings, "(no grid)")
        scenarios[cells[0].name] = resolved(base)
    for cell in cells if spec.grid else []:  # then together (checks across keys)
        try:
            plan = prepare(spec.scenario, spec.run_overrides(cell), seed)
        except InvalidInput as e:
            together = " ".join(f"{k}={value_text(v)}" for k, v in cell.values.items())
            raise blamed(e, f"--grid {together}") from None
        note(plan.warnings, cell.label)
        scenarios[cell.name] = resolved(plan)
    return list(told.values()), scenarios


def _read_once(spec: SweepSpec) -> None:
    """Raises SweepError where the scenario file is no longer the text the sweep read first
    (``spec.digest``): edited while its cells were resolved, they may mix two versions."""
    name, digest = scenario_identity(spec.scenario)
    if digest != spec.digest:
        raise SweepError(
            f"{name}: changed while the sweep was being checked; run the command again"
        )


class SweepOptions(ClusterOptions, total=False):
    """How a sweep runs: the keywords of :func:`run_sweep` and :meth:`SweepPlan.run`.

    Keys:
        workers, scheduler: the cluster (:class:`~swarmband.sweep.cluster.ClusterOptions`);
            with a scheduler and ``keep_runs``, ``out`` must be at the same path on its
            workers (the scenario is sent to them resolved, its GPS tracks read at their
            absolute paths).
        keep_runs: also write each run's folder, ``out/runs/<cell>-seed<k>/`` (data and
            metrics; ``swarmband plot`` draws its figures); default False.
        figures: draw ``out/figures/`` when every run is in; default True.
        retry_failed: also run again the runs the folder records as failed (each keeps
            its recorded error until its new result is in); default False.
        progress: called with a :class:`SweepProgress` as runs finish.
        stop: polled while runs are out; True cancels what is left (kept runs stay on
            disk, and the next call runs the rest).
    """

    keep_runs: bool
    retry_failed: bool
    progress: Callable[[SweepProgress], None] | None


@dataclass
class SweepPlan:
    """A sweep checked and ready to run (see :func:`plan_sweep`).

    Attributes:
        spec: its settings (those of the folder, when it resumes one).
        out: its folder.
        warnings: what the scenario should be told, per grid cell.
        resuming: whether ``out`` holds this sweep begun earlier.
        goals_changed: whether it resumes one whose ``sweep.toml`` records other goals
            (they are replaced there, and the summary judges the new ones).
    """

    spec: SweepSpec
    out: Path
    warnings: list[Notice]
    resuming: bool
    goals_changed: bool = False
    scenarios: dict[str, str] = field(default_factory=dict)
    record_again: bool = False

    def run(self, **options: Unpack[SweepOptions]) -> pd.DataFrame:
        """Run what is missing and write the results (see :func:`run_sweep`, and
        :class:`SweepOptions` for the options).

        Raises:
            SweepError: ``out`` cannot be written (checked before the cluster starts), or
                the disk fills up (the runs kept so far stay; the same call resumes).
        """
        spec, out = self.spec, self.out
        check_writable(out)
        done = store.read_parts(out, spec)
        try:
            return self._run(done, options)
        except OSError as e:
            if e.errno not in disk.NO_SPACE and e.errno != errno.EROFS:
                raise
            reason = disk.reason(e)
            kept = len(store.read_parts(out, spec))
            raise SweepError(
                f"--out {out}: cannot write the sweep's results: {reason}; the {kept} of "
                f"{len(spec.runs())} runs finished are kept in {out / store.PARTS}: make "
                "room and run the same command to resume"
            ) from None

    def _run(self, done: dict[str, dict[str, Any]], options: SweepOptions) -> pd.DataFrame:
        spec, out = self.spec, self.out
        keep_runs, figures = options.get("keep_runs", False), options.get("figures", True)
        should_stop = options.get("stop") or (lambda: False)
        failed_before: dict[str, dict[str, Any]] = {}
        # Failed runs to run again: each keeps its recorded error until its new result is in.
        if options.get("retry_failed", False):
            failed_before = {n: b for n, b in done.items() if b["status"] == "error"}
            for n in failed_before:
                del done[n]
        runs = spec.runs()
        todo = [r for r in runs if r.name not in done]
        state = SweepProgress(
            total=len(runs), done=len(done), reused=len(done),
            failed=sum(1 for b in done.values() if b["status"] == "error"),
        )  # fmt: skip
        tell = options.get("progress") or (lambda s: None)
        tell(state)
        stopped = False
        drawn: list[Path] = []
        try:
            if (todo or figures) and not should_stop():  # the client before DIR is made
                with open_client(options.get("workers"), options.get("scheduler")) as client:
                    self._make_folder(keep_runs)
                    stopped = should_stop() or self._submit(
                        client, todo, done, state, tell, should_stop, keep_runs
                    )
                    complete = len(done) == len(runs)
                    if complete and figures and not stopped:
                        stopped = self._snapshots(client, done, should_stop, drawn)
            else:
                self._make_folder(keep_runs)
                stopped = should_stop()
        finally:
            for n, b in failed_before.items():  # not run again (stopped): still a failure
                done.setdefault(n, b)
        complete = len(done) == len(runs)
        table = store.build_table(spec, done)
        store.write_table(out, table)
        df = table.to_pandas()
        summary = report.summarise(spec, df, complete=complete)
        summary = goals_report.add_goals(summary, spec, df)
        goals_report.write_summary(out, summary)
        if complete and figures:
            fig = report.distributions_figure(spec, df)
            (out / report.FIGURES).mkdir(exist_ok=True)
            png = io.BytesIO()
            fig.savefig(png, format="png", dpi=report.DPI)
            store.write_atomic(out / report.FIGURES / report.DISTRIBUTIONS, png.getvalue())
        df.attrs.update(
            out=str(out), submitted=state.submitted, reused=state.reused, complete=complete,
            interrupted=stopped, figures=[str(p) for p in drawn],
            goals=list(summary["goals"]),
            all_hold={c["cell"]: c["all_hold"] for c in summary["cells"]},
            retried=len(failed_before),
        )  # fmt: skip
        return df

    def _make_folder(self, keep_runs: bool) -> None:
        """Create the sweep's folder, its ``sweep.toml`` (written again when the goals changed),
        then ``parts/`` (and ``runs/``): a folder left without ``sweep.toml`` (a full disk)
        is empty, and the same call resumes it."""
        out = self.out
        out.mkdir(parents=True, exist_ok=True)
        if self.goals_changed or self.record_again or not (out / SWEEP_FILE).is_file():
            store.write_atomic(out / SWEEP_FILE, self.spec.to_toml().encode())
        (out / store.PARTS).mkdir(exist_ok=True)
        if keep_runs:
            (out / RUNS).mkdir(exist_ok=True)

    def _submit(
        self,
        client: Client,
        todo: list[Run],
        done: dict[str, dict[str, Any]],
        state: SweepProgress,
        tell: Callable[[SweepProgress], None],
        should_stop: Callable[[], bool],
        keep_runs: bool,
    ) -> bool:
        """Run ``todo`` on the cluster, keeping each result as it arrives; True if stopped."""
        spec, out = self.spec, self.out
        futures: dict[Future, Run] = {}
        for r in todo:
            run_dir = str((out / RUNS / r.name).absolute()) if keep_runs else None
            fut = client.submit(
                run_one, self.scenarios[r.cell.name], r.seed, run_dir, spec.scenario, pure=False
            )
            futures[fut] = r
        state.submitted = len(futures)
        tell(state)
        pending = distributed().as_completed(list(futures))
        try:
            while not pending.is_empty():
                if should_stop():
                    return True
                batch = pending.next_batch(block=False)
                if not batch:
                    time.sleep(POLL)
                    continue
                for fut in batch:
                    record = future_record(fut)
                    if record is None:  # cancelled (a scheduler lost it): left missing
                        continue
                    r = futures[fut]
                    store.write_part(out, r, record)
                    done[r.name] = {**record, "seed": r.seed}
                    state.done += 1
                    state.failed += record["status"] == "error"
                    tell(state)
                    if should_stop():
                        return True
            return False
        finally:
            left = [f for f in futures if not f.done()]
            if left:  # stopped or failed: nothing more is wanted from the cluster
                client.cancel(left)

    def _snapshots(
        self,
        client: Client,
        done: dict[str, dict[str, Any]],
        should_stop: Callable[[], bool],
        drawn: list[Path],
    ) -> bool:
        """Draw each cell's worst seed (run again on the cluster); True if stopped."""
        import pandas as pd

        spec, folder = self.spec, self.out / report.FIGURES
        folder.mkdir(exist_ok=True)
        runs = {r.name: r for r in spec.runs()}
        df = pd.DataFrame([
            {"cell": runs[n].cell.name, "seed": runs[n].seed, "status": b["status"],
             report.WORST_BY: _nan(b.get("metrics", {}).get(report.WORST_BY))}
            for n, b in done.items()
        ])  # fmt: skip
        futures: dict[Future, Path] = {}
        for cell in spec.cells():
            seed = report.worst_seed(df[df["cell"] == cell.name])
            if seed is None:
                continue
            name = Path(spec.scenario).name
            title = f"{name}: {cell.label}, seed {seed} (worst {report.WORST_BY})"
            fut = client.submit(
                snapshot_png, self.scenarios[cell.name], seed, title, spec.scenario, pure=False
            )
            futures[fut] = folder / f"worst-{cell.name}.png"
        try:
            for fut, path in futures.items():
                while not fut.done():
                    if should_stop():
                        return True
                    time.sleep(POLL)
                if fut.status == "finished":  # a failed redraw is left out, the data stays
                    store.write_atomic(path, fut.result())
                    drawn.append(path)
            return False
        finally:
            left = [f for f in futures if not f.done()]
            if left:
                client.cancel(left)


def _nan(v: Any) -> float:
    return float("nan") if v is None else float(v)


def future_record(fut: Future) -> dict[str, Any] | None:
    """A finished future's record; a task that raised (its worker died, say) as an error."""
    if fut.status == "finished":
        record: dict[str, Any] = fut.result()
        return record
    if fut.status == "error":
        exc = fut.exception()
        return {
            "status": "error",
            "error": f"the task failed on the cluster: {one_line(exc)}",
            "metrics": {},
            "elapsed_s": None,
        }
    return None


def plan_sweep(
    scenario: str, out: str | Path, grid: GridArg = None, seeds: SeedsArg = (0,),
    overrides: OverridesArg = None, goals: GoalsArg = None,
) -> SweepPlan:  # fmt: skip
    """Check a sweep before running anything (nothing is written): the settings' form, the
    goals, the folder, and every grid value and combination against the scenario.

    ``goals``: ``["spacing_cv<=0.05", ...]`` as ``--goal`` (see
    :func:`swarmband.sweep.spec.parse_goals` for the other forms). A folder that holds this
    sweep with other goals is resumed: the plan's goals replace them (None, the default,
    keeps the recorded goals; ``[]`` clears them).

    Each cell's scenario is resolved here, once (:func:`resolve`): the runs are given it,
    never the file, and ``sweep.toml`` records its digest, so that a folder is resumed only
    with a scenario whose runs are the same.

    Raises:
        SweepError: a malformed grid, seed list, ``--set`` or goal (or a goal's unknown
            metric); a folder that is not this sweep's; a scenario file edited while it
            was being checked.
        ScenarioError: a scenario, ``--set`` or grid value that is not valid.
    """
    spec = make_spec(scenario, grid, seeds, overrides, goals)
    out = Path(out)
    old = _check_folder(out, spec)
    changed = False
    if old is not None:  # the folder's order of cells and seeds, this call's goals
        if goals is None:  # none given: the recorded goals stay
            spec = replace(spec, goals=old.goals)
        changed = [g.expr for g in old.goals] != [g.expr for g in spec.goals]
    plan_spec = spec if old is None else replace(old, goals=spec.goals)
    warnings, scenarios = resolve(plan_spec)
    _read_once(spec)  # the cells all come from the text that was read first
    resolved = resolved_digest(scenarios)
    if old is not None:  # now compared by what the runs are given (a comment edit is none)
        _refuse_other(out, old, replace(spec, resolved=resolved))
    return SweepPlan(
        replace(plan_spec, resolved=resolved), out, warnings, resuming=old is not None,
        goals_changed=changed, scenarios=scenarios,
        record_again=old is not None and not old.resolved,
    )  # fmt: skip


def run_sweep(
    scenario: str, out: str | Path, grid: GridArg = None, seeds: SeedsArg = (0,),
    overrides: OverridesArg = None, goals: GoalsArg = None, **options: Unpack[SweepOptions],
) -> pd.DataFrame:  # fmt: skip
    """Run a scenario for every combination of the grid's values and every seed, on Dask.

    >>> df = run_sweep("paper-circle", "sweeps/n", grid={"swarm.n_robots": [5, 10]},
    ...                seeds="0-9", overrides={"sim.duration": 30})  # doctest: +SKIP

    Args:
        scenario: a built-in name or a scenario file.
        out: the sweep's folder: new, empty, or this same sweep begun earlier (then only
            the runs it lacks are run).
        grid: ``{"section.key": [values]}`` (or ``["KEY=V1,V2", ...]`` as ``--grid``).
        seeds: ``"0-99"``, ``"0,3,7"``, ``5`` or a list of seeds.
        overrides: ``{"section.key": value}`` for every run (or ``["KEY=VALUE", ...]``).
        goals: what every run of a cell should achieve, ``["spacing_cv<=0.05",
            "collisions<=0", "time_to_band<=60"]`` (``METRIC<=NUMBER``, ``>=`` or ``==``;
            or ``[("spacing_cv", "<=", 0.05)]``, ``{"spacing_cv": ("<=", 0.05)}``). The
            summary says per cell whether each holds (every successful run meets it; NaN
            does not), or ``incomplete`` (failed or missing runs), and how many runs meet
            it. Recorded in ``sweep.toml``; other goals resume the folder and replace them.
        options: how it runs: ``workers``, ``scheduler``, ``keep_runs``, ``figures``,
            ``retry_failed``, ``progress``, ``stop`` (see :class:`SweepOptions`).

    Returns:
        ``runs.parquet`` as a DataFrame: one row per finished run. ``df.attrs`` holds
        ``submitted`` (runs given to the cluster by this call), ``reused`` (read back from
        an earlier call), ``retried`` (failed runs run again), ``complete``,
        ``interrupted``, ``out``, ``figures``, ``goals`` (their expressions) and
        ``all_hold`` (``{cell: True | False | None}``, None when the cell is incomplete or
        there are no goals).

    Raises:
        SweepError, ScenarioError: bad input (see :func:`plan_sweep`), before any run;
            both ``workers`` and ``scheduler``; a scheduler that cannot be reached or is
            not a Dask scheduler; ``out`` that cannot be written (before any run) or a
            disk that fills up (the finished runs are kept).
    """
    if options.get("workers") is not None and options.get("scheduler") is not None:
        raise SweepError("--workers: applies to the local cluster only; not with --scheduler")
    return plan_sweep(scenario, out, grid, seeds, overrides, goals).run(**options)
