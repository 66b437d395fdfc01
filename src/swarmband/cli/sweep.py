"""``swarmband sweep SCENARIO --out DIR [--grid KEY=V1,V2,...]... [--seeds 0-99] [--goal EXPR]...``.

Every combination of the grid's values times every seed, on Dask (a local cluster of this
machine's cores, or ``--scheduler ADDRESS``): see :mod:`swarmband.sweep`. What it
guarantees:

- Every grid value and combination, and every ``--goal`` (``METRIC<=NUMBER``, ``>=``,
  ``==``, the metric one of :data:`swarmband.metrics.METRIC_NAMES`), is checked before
  anything runs (exit 2, one line, nothing written).
- ``DIR`` is new, empty, or this same sweep begun earlier: then only the missing runs run.
  A ``DIR`` holding another sweep (scenario, grid, seeds or ``--set``) is refused (exit 2);
  other goals are not another sweep: they replace the recorded ones and the summary's.
- The summary says per cell whether each goal holds (every successful run meets it),
  ``incomplete`` (failed or missing runs), and how many runs meet it.
- Ctrl-C or SIGTERM cancels the runs left, keeps the finished ones (``DIR/parts``), writes
  ``runs.parquet`` and the summary of what is in, and exits 130 / 143; the same command
  resumes; with ``--retry-failed`` it also runs again the runs recorded as failed.
- A sweep that ran to its end exits 0 only when every run succeeded and every goal holds:
  :data:`EXIT_RUNS_FAILED` (4) when a run failed or is missing, else
  :data:`EXIT_GOALS_MISSED` (3) when a goal is missed in a cell (see :data:`HELP`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from swarmband.cli import signals
from swarmband.cli.errors import PROG, InputError, end_interrupted
from swarmband.cli.run import Scenario

if TYPE_CHECKING:
    from rich.console import Console

    from swarmband.sweep import SweepOptions, SweepPlan, SweepProgress

#: Exit code of a sweep whose runs all succeeded where a goal is missed in some cell.
EXIT_GOALS_MISSED = 3
#: Exit code of a sweep with a failed run (or one missing, lost by the cluster), whatever
#: its goals.
EXIT_RUNS_FAILED = 4

HELP = (
    "Run a scenario over a grid of values and seeds on Dask.\n\n"
    "Exit codes: 0 every run succeeded and every --goal holds; "
    f"{EXIT_GOALS_MISSED} every run succeeded and a goal is missed in some cell; "
    f"{EXIT_RUNS_FAILED} a run failed or is missing (--retry-failed runs the failed ones "
    "again); 2 bad input, a folder that cannot be written or a full disk (one line on "
    "stderr; the finished runs are kept); 1 internal error; 130 / 143 interrupted (the same "
    "command resumes)."
)


def _run(plan: SweepPlan, show_progress: bool, console: Console, options: SweepOptions) -> Any:
    """Run the plan (stopped by a signal), with a progress bar on stderr when it is a terminal."""
    options["stop"] = signals.stopped
    if not show_progress:
        return plan.run(**options)
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("[bold]sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs, {task.fields[failed]} failed"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("sweep", total=None, failed=0)

        def tick(s: SweepProgress) -> None:
            bar.update(task, completed=s.done, total=s.total, failed=s.failed)

        options["progress"] = tick
        return plan.run(**options)


_Out = Annotated[
    str,
    typer.Option(
        "--out",
        "-o",
        help="The sweep's folder: new, empty, or this same sweep begun earlier (resumed).",
    ),
]
_Grid = Annotated[
    list[str] | None,
    typer.Option(
        "--grid",
        help="A scenario key and the values to sweep: section.key=V1,V2,... (repeatable; "
        "every combination runs).",
    ),
]
_Seeds = Annotated[str, typer.Option("--seeds", help="The seeds of each cell: 0-99, 0,3,7 or 5.")]
_Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a scenario key in every run: section.key=value."),
]
_Goal = Annotated[
    list[str] | None,
    typer.Option(
        "--goal",
        help="What every run of a cell should achieve: METRIC<=NUMBER, METRIC>=NUMBER or "
        "METRIC==NUMBER, e.g. spacing_cv<=0.05 (repeatable; METRIC: a metric column of "
        "runs.parquet). The summary says per cell which goals hold.",
    ),
]
#: ``--scheduler`` and ``--workers``, as the commands on Dask (``sweep``, ``tune``) take them.
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Run on an existing Dask scheduler (e.g. tcp://host:8786)."),
]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", min=1, help="Processes of the local cluster (default: cores)."),
]
_KeepRuns = Annotated[
    bool, typer.Option("--keep-runs", help="Also write each run's folder under DIR/runs/.")
]
_Figures = Annotated[bool, typer.Option("--figures/--no-figures", help="Draw DIR/figures/.")]
_RetryFailed = Annotated[
    bool,
    typer.Option(
        "--retry-failed",
        help="Resuming DIR: also run again the runs it records as failed (each keeps its "
        "error until its new result is in).",
    ),
]
_Quiet = Annotated[
    bool, typer.Option("--quiet", "-q", help="Print only the sweep folder's path.")
]


def sweep(
    scenario: Scenario, out: _Out, grid: _Grid = None, seeds: _Seeds = "0-9",
    overrides: _Overrides = None, goal: _Goal = None, scheduler: SchedulerOption = None,
    workers: WorkersOption = None, keep_runs: _KeepRuns = False, figures: _Figures = True,
    retry_failed: _RetryFailed = False, quiet: _Quiet = False,
) -> None:  # fmt: skip
    """Run a scenario over a grid of parameter values and seeds on Dask."""
    from rich.console import Console

    from swarmband.sweep import plan_sweep

    check_out_and_cluster(out, "sweep", workers, scheduler)
    plan = plan_sweep(
        scenario, out, list(grid or []), seeds, list(overrides or []),
        goals=list(goal) if goal else None,  # none given: a resumed sweep keeps its goals
    )
    for w in plan.warnings:
        cells = "" if not plan.spec.grid else f" (cells: {'; '.join(w.cells)})"
        typer.echo(f"{PROG}: warning: {scenario}: {w.key}: {w.message}{cells}", err=True)
    signals.check()  # interrupted while checking: nothing was written
    err = Console(stderr=True)
    options: SweepOptions = {
        "workers": workers, "scheduler": scheduler, "keep_runs": keep_runs, "figures": figures,
        "retry_failed": retry_failed,
    }  # fmt: skip
    df = _run(plan, err.is_terminal and not quiet, err, options)
    _end(df, Path(out), len(plan.spec.runs()), quiet)


def check_out_and_cluster(out: str, what: str, workers: int | None, scheduler: str | None) -> None:
    """``--out`` names a folder, and ``--workers`` comes without ``--scheduler``.

    Raises:
        InputError: either is not so (one line, exit 2).
    """
    if not out.strip():
        raise InputError(f"must not be empty: name the {what}'s folder", source="--out")
    if workers is not None and scheduler is not None:
        raise InputError("applies to the local cluster only; not with --scheduler",
                         source="--workers")  # fmt: skip


def _end(df: Any, path: Path, total: int, quiet: bool) -> None:
    """Say what the sweep holds (stdout) and end it: interrupted, or its outcome's exit code."""
    attrs = df.attrs
    failed = int((df["status"] == "error").sum()) if len(df) else 0
    if quiet:
        typer.echo(str(path))
    else:
        _report(path, len(df), total, attrs, failed)
        _report_goals(attrs)
    if attrs.get("interrupted") or signals.stopped():
        end_interrupted(f"{len(df)} of {total} runs are in {path}; the same command runs the "
                        "rest")
    code = _outcome(total - len(df), failed, attrs)
    if code:
        raise typer.Exit(code)


def _outcome(missing: int, failed: int, attrs: dict[str, Any]) -> int:
    """The exit code of a sweep that ran to its end, with one line on stderr when not 0."""
    if failed or missing:
        what = f"{failed} runs failed" + (f", {missing} are missing" if missing else "")
        typer.echo(
            f"{PROG}: {what} (summary.md has the errors); the same command runs the missing "
            f"ones, with --retry-failed the failed ones too (exit {EXIT_RUNS_FAILED})",
            err=True,
        )
        return EXIT_RUNS_FAILED
    cells = attrs.get("all_hold") or {}
    missed = sum(1 for v in cells.values() if v is False)
    if missed:
        typer.echo(
            f"{PROG}: goals missed in {missed} of {len(cells)} cells (summary.md) "
            f"(exit {EXIT_GOALS_MISSED})",
            err=True,
        )
        return EXIT_GOALS_MISSED
    return 0


def _report(out: Path, n_in: int, total: int, attrs: dict[str, Any], failed: int) -> None:
    from rich.console import Console

    con = Console(file=sys.stdout, highlight=False, markup=False)
    earlier = attrs.get("reused", 0)
    ran = n_in - earlier
    con.print(
        f"{n_in} of {total} runs in {out}: {ran} ran now, {earlier} from an earlier call, "
        f"{failed} failed",
        soft_wrap=True,
    )
    for name in ("runs.parquet", "summary.md", "summary.json"):
        if (out / name).exists():
            con.print(f"  {out / name}", soft_wrap=True)
    figs = out / "figures"
    if figs.is_dir():
        for p in sorted(figs.iterdir()):
            con.print(f"  figure: {p}", soft_wrap=True)


def _report_goals(attrs: dict[str, Any]) -> None:
    """One line on the goals: in how many cells they all hold, are missed, are undecided."""
    goals, cells = attrs.get("goals") or [], attrs.get("all_hold") or {}
    if not goals:
        return
    held = sum(1 for v in cells.values() if v is True)
    missed = sum(1 for v in cells.values() if v is False)
    undecided = len(cells) - held - missed
    text = f"goals ({', '.join(goals)}): all hold in {held} of {len(cells)} cells"
    text += f", missed in {missed}" + (f", incomplete in {undecided}" if undecided else "")
    typer.echo(text + " (summary.md)")


def register(app: typer.Typer) -> None:
    app.command("sweep", help=HELP)(sweep)
