"""``swarmband run NAME_OR_FILE --out DIR [--seed S] [--set section.key=value ...] [--force]``.

What it guarantees:

- ``DIR`` is checked before the simulation starts: a file, the current folder or a non-empty
  folder is refused (exit 2) unless ``--force``, which replaces a run folder whole; a run
  that would not fit in memory or on disk is refused with what to change.
- The folder is written beside ``DIR`` and moved there whole (:mod:`swarmband.io.staging`):
  a crash or SIGKILL leaves ``DIR`` as it was.
- Ctrl-C or SIGTERM during the simulation ends it at the next step; what was computed is
  written, marked ``"status": "interrupted"``, and the command exits 130 / 143.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from swarmband.cli import signals
from swarmband.cli.errors import PROG, InputError, end_interrupted
from swarmband.cli.folder import run_folder, staged

if TYPE_CHECKING:
    from rich.console import Console

    from swarmband.workflow import Prepared, RunResult


#: Seconds the first compiled step may take before the command says it is compiling.
COMPILE_NOTICE_AFTER = 2.0
#: How often the notice looks for a first Ctrl-C while the kernels compile (seconds).
_WATCH_EVERY = 0.2
#: Seconds of compiling after which the command says how to compile ahead of time.
STILL_COMPILING_AFTER = 60.0


class _CompileNotice:
    """One stderr line when the first step of a compiled run is slow: that is Numba compiling
    the kernels for this swarm (later runs load them from the cache, and say nothing).

    A first Ctrl-C (or SIGTERM) is honoured at the next step, which a compile can hold back
    for minutes on a slow machine: while it compiles, the notice says so at once, and how to
    stop now (a second signal, :mod:`swarmband.cli.signals`)."""

    def __init__(self, plan: Prepared) -> None:
        import threading

        from swarmband.sim import Engine

        self._done = threading.Event()
        self._timer: threading.Thread | None = None
        if Engine(plan.spec).compiled():
            self._timer = threading.Thread(target=self._watch, name="compile-notice", daemon=True)
            self._timer.start()

    def _watch(self) -> None:
        if self._done.wait(COMPILE_NOTICE_AFTER):
            return
        self._say()
        started, hinted = time.monotonic(), False
        while not self._done.wait(_WATCH_EVERY):
            if signals.received() is not None:
                self._say_stopping()
                return
            if not hinted and time.monotonic() - started >= STILL_COMPILING_AFTER:
                hinted = True
                took = STILL_COMPILING_AFTER + COMPILE_NOTICE_AFTER
                typer.echo(
                    f"{PROG}: still compiling after {took:.0f} s: a slow machine takes "
                    "minutes for a kernel's first use; `python -m "
                    "swarmband.sim.warm` compiles every kernel ahead of time",
                    err=True,
                )

    @staticmethod
    def _say() -> None:
        typer.echo(
            f"{PROG}: compiling the Numba kernels for this swarm (first use only; later runs "
            "load them from the cache) ...",
            err=True,
        )

    @staticmethod
    def _say_stopping() -> None:
        typer.echo(
            f"{PROG}: interrupted: the run stops once the kernels have compiled and keeps "
            "what it computed; press Ctrl-C again to stop now",
            err=True,
        )

    def done(self) -> None:
        """The first step is over (or the run is): say nothing more."""
        self._done.set()
        self._timer = None


def _simulate(plan: Prepared, show_progress: bool, console: Console) -> RunResult:
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    spec = plan.spec
    notice = _CompileNotice(plan)
    try:
        if not show_progress:
            return plan.run(lambda done, total: notice.done(), stop=signals.stopped)
        columns = (
            TextColumn("[bold]simulating"),
            BarColumn(),
            TextColumn("{task.percentage:>5.1f}%"),
            TextColumn("t = {task.fields[t]:.1f} s"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
        )
        with Progress(*columns, console=console, transient=True) as bar:
            task = bar.add_task("run", total=1, t=0.0)
            last = [0.0]

            def tick(done: int, total: int) -> None:
                notice.done()
                now = time.monotonic()
                if now - last[0] > 0.1 or done == total:  # redraw at most 10 times a second
                    last[0] = now
                    bar.update(task, completed=done, total=total, t=done * spec.dt)

            return plan.run(tick, stop=signals.stopped)
    finally:
        notice.done()


def _steps(k: int) -> str:
    return "1 recorded step" if k == 1 else f"{k} recorded steps"


def _warn(source: str, key: str, message: object) -> None:
    typer.echo(f"{PROG}: warning: {source}: {key}: {message}", err=True)


Scenario = Annotated[
    str, typer.Argument(help="A built-in scenario name (see 'swarmband list') or a .toml file.")
]
Figures = Annotated[bool, typer.Option("--figures/--no-figures", help="Draw the figures.")]
_Out = Annotated[
    str, typer.Option("--out", "-o", help="The run folder to write: new, or empty (see --force).")
]
_Seed = Annotated[int | None, typer.Option("--seed", min=0, help="Override sim.seed.")]
_Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a scenario key: section.key=value (repeatable)."),
]
_Force = Annotated[
    bool, typer.Option("--force", help="Replace the run folder at --out, if there is one, whole.")
]
_Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Print only the run folder's path.")]


def run(
    scenario: Scenario, out: _Out, seed: _Seed = None, overrides: _Overrides = None,
    figures: Figures = True, force: _Force = False, quiet: _Quiet = False,
) -> None:  # fmt: skip
    """Simulate a scenario and write its run folder (data, metrics and figures)."""
    from rich.console import Console

    from swarmband.io import FIGURES, disk
    from swarmband.workflow import prepare

    out_path = run_folder(out, force=force)
    plan = prepare(scenario, list(overrides or []), seed)  # checks the memory it needs too
    _check_plan(plan, figures)
    err = Console(stderr=True)
    signals.check()  # interrupted during start-up: nothing computed, nothing to write
    # From here on a first signal ends the simulation at its next step, and what was
    # computed is written whole (see swarmband.cli.signals).
    with staged(plan, out_path, force=force) as stage:
        try:
            result = _simulate(plan, show_progress=err.is_terminal and not quiet, console=err)
            result.write(out_path, figures=figures, stage=stage, interruptible=signals.raising)
        except OSError as e:
            if e.errno in disk.NO_SPACE:
                raise InputError(
                    "no space left on the disk while writing the run folder (nothing was "
                    "kept); free some space, or raise sim.record_every",
                    source=str(out_path),
                ) from None
            raise
    if quiet:
        typer.echo(str(out_path))
    else:
        drawn = [out_path / FIGURES / p.name for p in result.figure_paths(out_path)]
        _summary(result, out_path, drawn)
    if result.interrupted or signals.stopped():
        end_interrupted(f"{out_path} holds the {_steps(result.trajectory.n_steps)}")


def _check_plan(plan: Prepared, figures: bool) -> None:
    """Refuse a run whose figures would not fit in memory; say the scenario's warnings."""
    from swarmband.sim.resources import check_memory

    if figures:  # a large swarm's figures need memory of their own: refused before the run too
        try:
            check_memory(plan.spec, figures=True)
        except ValueError as e:
            raise InputError(str(e), source=plan.loaded.source, key="sim") from None
    for w in plan.warnings:
        _warn(plan.loaded.source, w.key, w.message)
    fs = plan.loaded.scenario.faults
    if fs is not None and (fs.kill or fs.partition or fs.attack):
        _warn(plan.loaded.source, "faults", "applies to 'swarmband swarm' only: not simulated")


def _summary(result: RunResult, out: Path, drawn: list[Path]) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    # User text (names, file paths, log lines) is never read as Rich markup.
    con = Console(file=sys.stdout, highlight=False, markup=False)
    traj = result.trajectory
    simulated = traj.t[-1] if traj.n_steps else 0.0
    table = Table(
        title=Text(result.name),
        caption=Text(f"{traj.n_robots} robots, {simulated:.1f} s simulated"),
    )
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in result.metrics.items():
        table.add_row(k, "n/a" if v != v else (f"{v:.4g}" if isinstance(v, float) else str(v)))
    con.print(table)
    for line in result.log:  # soft wrap: a path or a log line is never broken across lines
        con.print(f"  log: {line}", soft_wrap=True)
    con.print(f"run folder: {out}", soft_wrap=True)
    for p in drawn:
        con.print(f"  figure: {p}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    app.command("run", help="Simulate a scenario and write its run folder.")(run)
