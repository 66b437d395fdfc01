"""``swarmband tune SCENARIO --out DIR --param KEY=LOW:HIGH... --minimize METRIC [--goal ...]``.

An Optuna study over the scenario's keys on Dask: see :mod:`swarmband.tune`. What it
guarantees:

- Every ``--param``, the objective, every ``--goal``, the seeds and ``--set`` are checked
  before anything runs, and both ends of each range and every choice are built against the
  scenario (exit 2, one line, nothing written).
- ``DIR`` is new, empty, or this same study begun earlier: then only the trials it lacks
  run (``--trials`` counts the earlier ones). A ``DIR`` holding another study (scenario,
  parameters, objective, goals, seeds, ``--set`` or sampler) is refused (exit 2).
- Ctrl-C or SIGTERM cancels the trials out (they run again, first, on the next call), keeps
  the finished ones, writes the outputs of what is in and exits 130 / 143.
- A study that ran to its end exits 0 when a trial met every goal (``best.toml``),
  :data:`EXIT_NO_WINNER` (3) when none did, :data:`EXIT_ALL_FAILED` (4) when every trial
  failed.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from swarmband.cli import signals
from swarmband.cli.errors import PROG, InputError, end_interrupted
from swarmband.cli.run import Scenario
from swarmband.cli.sweep import SchedulerOption, WorkersOption, check_out_and_cluster

if TYPE_CHECKING:
    from rich.console import Console

    from swarmband.tune import TuneOptions, TunePlan, TuneProgress, TuneResult

#: Exit code of a study whose complete trials all broke a goal.
EXIT_NO_WINNER = 3
#: Exit code of a study in which every trial failed.
EXIT_ALL_FAILED = 4

HELP = (
    "Find the values of a scenario's keys that make its runs best: an Optuna study over "
    "the seeds, on Dask.\n\n"
    "Each trial runs the scenario with its values over --seeds; the objective is the mean "
    "of the metric; a trial wins only where every seed meets every --goal. The study is "
    "kept in --out: the same command resumes it.\n\n"
    f"Exit codes: 0 a trial met every goal (DIR/best.toml); {EXIT_NO_WINNER} no trial did; "
    f"{EXIT_ALL_FAILED} every trial failed; 2 bad input (one line on stderr, nothing run); "
    "1 internal error; 130 / 143 interrupted (the finished trials are kept; the same "
    "command resumes)."
)

_Out = Annotated[
    str,
    typer.Option("--out", "-o", help="The study's folder: new, empty, or this same study "
                 "begun earlier (resumed)."),
]  # fmt: skip
_Param = Annotated[
    list[str] | None,
    typer.Option(
        "--param",
        help="A scenario key and where to search it: KEY=LOW:HIGH (a number of the key's "
        "type), KEY=LOW:HIGH:log, or KEY=a,b,c (repeatable).",
    ),
]
_Minimize = Annotated[
    str | None, typer.Option("--minimize", help="The metric whose mean over the seeds to minimise.")
]
_Maximize = Annotated[
    str | None, typer.Option("--maximize", help="The metric whose mean over the seeds to maximise.")
]
_Goal = Annotated[
    list[str] | None,
    typer.Option(
        "--goal",
        help="What every seed of a winning trial meets: METRIC<=NUMBER, METRIC>=NUMBER or "
        "METRIC==NUMBER, e.g. band_fraction_final>=0.9 (repeatable).",
    ),
]
_Trials = Annotated[
    int,
    typer.Option("--trials", min=1, help="Trials the study should have (earlier calls' count)."),
]
_Seeds = Annotated[str, typer.Option("--seeds", help="The seeds of each trial: 0-4, 0,3,7 or 5.")]
_Sampler = Annotated[
    str,
    typer.Option("--sampler", help="tpe (told the goals), cmaes or random (Optuna's samplers)."),
]
_Seed = Annotated[int, typer.Option("--seed", min=0, help="The sampler's seed.")]
_Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a scenario key in every trial: section.key=value."),
]
_Figures = Annotated[bool, typer.Option("--figures/--no-figures", help="Draw DIR/figures/.")]
_Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Print only the study folder's path.")]


def _run(
    plan: TunePlan, show_progress: bool, console: Console, options: TuneOptions
) -> TuneResult:
    """Run the plan (stopped by a signal), with a progress bar on stderr on a terminal."""
    options["stop"] = signals.stopped
    if not show_progress:
        return plan.run(**options)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn("[bold]tune"), BarColumn(), MofNCompleteColumn(),
        TextColumn("trials, {task.fields[failed]} failed, best {task.fields[best]}"),
        TimeElapsedColumn(),
    )  # fmt: skip
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("tune", total=plan.trials, failed=0, best="-")

        def tick(s: TuneProgress) -> None:
            best = "-" if s["best"] is None else f"{s['best']:.4g}"
            bar.update(task, completed=s["done"], failed=s["failed"], best=best)

        options["progress"] = tick
        return plan.run(**options)


def tune(
    scenario: Scenario, out: _Out, param: _Param = None, minimize: _Minimize = None,
    maximize: _Maximize = None, goal: _Goal = None, trials: _Trials = 50, seeds: _Seeds = "0-4",
    workers: WorkersOption = None, scheduler: SchedulerOption = None, sampler: _Sampler = "tpe",
    seed: _Seed = 0, overrides: _Overrides = None, figures: _Figures = True, quiet: _Quiet = False,
) -> None:  # fmt: skip
    """Find the values of a scenario's keys that make its runs best (Optuna on Dask)."""
    from rich.console import Console

    from swarmband.tune import plan_tune

    check_out_and_cluster(out, "study", workers, scheduler)
    if not param:
        raise InputError("no parameter to tune: give one or more KEY=LOW:HIGH", source="--param")
    plan = plan_tune(
        scenario, out, list(param), minimize=minimize, maximize=maximize,
        goals=list(goal or []), trials=trials, seeds=seeds, overrides=list(overrides or []),
        sampler=sampler, seed=seed,
    )  # fmt: skip
    for key, message in plan.warnings:
        typer.echo(f"{PROG}: warning: {scenario}: {key}: {message}", err=True)
    if plan.spec.goals and plan.spec.sampler != "tpe":
        typer.echo(f"{PROG}: note: --sampler {plan.spec.sampler} samples without the goals; "
                   "they still decide which trial wins", err=True)  # fmt: skip
    signals.check()
    err = Console(stderr=True)
    options: TuneOptions = {"workers": workers, "scheduler": scheduler, "figures": figures}
    result = _run(plan, err.is_terminal and not quiet, err, options)
    _end(result, plan, quiet)


def _end(result: TuneResult, plan: TunePlan, quiet: bool) -> None:
    """Say what the study found (stdout) and end it: interrupted, or its outcome's code."""
    df, out = result.trials, Path(result.out)
    states = df["state"].value_counts().to_dict() if len(df) else {}
    done = states.get("complete", 0) + states.get("failed", 0)
    if quiet:
        typer.echo(str(out))
    else:
        _report(result, plan, done, states)
    if result.interrupted or signals.stopped():
        end_interrupted(f"{done} of {plan.trials} trials are in {out}; the same command runs "
                        "the rest")
    if result.best is not None:
        return
    if not states.get("complete", 0):
        typer.echo(f"{PROG}: every trial failed (summary.md has the errors) "
                   f"(exit {EXIT_ALL_FAILED})", err=True)  # fmt: skip
        raise typer.Exit(EXIT_ALL_FAILED)
    typer.echo(f"{PROG}: no trial met every goal (summary.md) (exit {EXIT_NO_WINNER})", err=True)
    raise typer.Exit(EXIT_NO_WINNER)


def _report(result: TuneResult, plan: TunePlan, done: int, states: dict[str, int]) -> None:
    from rich.console import Console

    from swarmband.tune.report import BEST_FILE, SUMMARY_MD, TRIALS_FILE

    con = Console(file=sys.stdout, highlight=False, markup=False)
    out, spec = Path(result.out), plan.spec
    con.print(f"{done} of {plan.trials} trials in {out}: {result.ran} ran now, "
              f"{states.get('failed', 0)} failed", soft_wrap=True)  # fmt: skip
    if result.best is not None:
        con.print(f"best: trial {result.best_trial}: mean {spec.objective.metric} = "
                  f"{result.best_value:.6g}", soft_wrap=True)  # fmt: skip
        for k, v in result.best.items():
            con.print(f"  {k} = {v:.6g}" if isinstance(v, float) else f"  {k} = {v}",
                      soft_wrap=True)  # fmt: skip
    for name in (BEST_FILE, TRIALS_FILE, SUMMARY_MD):
        if (out / name).exists():
            con.print(f"  {out / name}", soft_wrap=True)
    for f in result.trials.attrs.get("figures", []):
        con.print(f"  figure: {f}", soft_wrap=True)
    for n in result.trials.attrs.get("notes", []):
        con.print(f"  {n}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    app.command("tune", help=HELP)(tune)
