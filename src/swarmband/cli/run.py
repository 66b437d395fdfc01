"""``swarmband run NAME_OR_FILE --out DIR [--seed S] [--set section.key=value ...] [--force]``.

What it guarantees (DESIGN.md section 2):

- ``DIR`` is checked before the simulation starts: a file, the current folder or a non-empty
  folder is refused (exit 2) unless ``--force``, which replaces a run folder whole; a run
  that would not fit in memory or on disk is refused with what to change.
- The folder is written beside ``DIR`` and moved there whole (:mod:`swarmband.io.staging`):
  a crash or SIGKILL leaves ``DIR`` as it was.
- Ctrl-C or SIGTERM during the simulation ends it at the next step; what was computed is
  written, marked ``"status": "interrupted"``, and the command exits 130 / 143.
"""

from __future__ import annotations

import errno
import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from swarmband.cli import signals
from swarmband.cli.errors import PROG, InputError, user_input

if TYPE_CHECKING:
    from rich.console import Console

    from swarmband.io import StagedFolder
    from swarmband.sim import RunSpec, Trajectory

_NO_SPACE = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def _stop() -> bool:
    return signals.received() is not None


def _simulate(spec: RunSpec, show_progress: bool, console: Console) -> Trajectory:
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from swarmband.sim import Engine

    engine = Engine(spec)
    if not show_progress:
        return engine.run(stop=_stop)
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
            now = time.monotonic()
            if now - last[0] > 0.1 or done == total:  # redraw at most 10 times a second
                last[0] = now
                bar.update(task, completed=done, total=total, t=done * spec.dt)

        return engine.run(tick, stop=_stop)


def _warn(source: str, key: str, message: object) -> None:
    typer.echo(f"{PROG}: warning: {source}: {key}: {message}", err=True)


def _write(
    stage: StagedFolder,
    traj: Trajectory,
    scenario_toml: str,
    figures: bool,
    formation: Any,
    out: Path,
) -> tuple[dict[str, Any], list[Path], bool, list[str]]:
    """Fill the staged folder: data, figures, metrics.json last; returns (metrics, figures
    drawn, interrupted, log)."""
    import swarmband
    from swarmband.io import FIGURES, write_data, write_metrics
    from swarmband.metrics import all_metrics

    interrupted = bool(traj.meta.get("interrupted"))
    log = list(traj.meta.get("log", []))
    # A first signal here is only noted: the data is what was computed, so it is written whole.
    write_data(stage.path, traj, scenario_toml)
    metrics = all_metrics(traj) if traj.n_steps else {}
    drawn: list[Path] = []
    if figures and traj.n_steps and not (interrupted or _stop()):
        from swarmband.plot import draw_all  # Matplotlib only when figures are wanted

        try:
            with signals.raising():  # figures can be redrawn: a signal stops them at once
                drawn = draw_all(traj, stage.path / FIGURES, formation=formation)
            drawn = [out / FIGURES / p.name for p in drawn]  # where they are once in place
        except KeyboardInterrupt:  # drop the partial ones
            shutil.rmtree(stage.path / FIGURES, ignore_errors=True)
            (stage.path / FIGURES).mkdir()
            drawn = []
            log.append("interrupted while drawing the figures; the data is complete")
    interrupted = interrupted or _stop()
    if interrupted and figures and not drawn and traj.n_steps:
        log.append(f"figures not drawn: 'swarmband plot {out}' draws them")
    write_metrics(
        stage.path, traj, metrics, swarmband.__version__, interrupted=interrupted, log=log
    )
    stage.commit()
    return metrics, drawn, interrupted, log


def run(
    scenario: Annotated[
        str, typer.Argument(help="A built-in scenario name (see 'swarmband list') or a .toml file.")
    ],
    out: Annotated[
        str,
        typer.Option("--out", "-o", help="The run folder to write: new, or empty (see --force)."),
    ],
    seed: Annotated[int | None, typer.Option("--seed", min=0, help="Override sim.seed.")] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a scenario key: section.key=value (repeatable)."),
    ] = None,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="Draw the figures.")
    ] = True,
    force: Annotated[
        bool,
        typer.Option("--force", help="Replace the run folder at --out, if there is one, whole."),
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Print only the run folder's path.")
    ] = False,
) -> None:
    """Simulate a scenario and write its run folder (data, metrics and figures)."""
    from rich.console import Console

    from swarmband.formations import DispersionWarning, check_dispersion
    from swarmband.io import StagedFolder, check_out
    from swarmband.scenarios import ScenarioError, StartOverlapWarning, build, load, resolved_toml
    from swarmband.sim.resources import check_disk, check_memory

    if not out.strip():  # Path("") would be the current folder
        raise InputError("must not be empty: name the run folder to write", source="--out")
    out_path = Path(out)
    check_out(out_path, force=force)  # before any work: no simulation for a folder refused
    loaded = load(scenario, list(overrides or []))
    sc = loaded.scenario
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DispersionWarning)
        warnings.simplefilter("always", StartOverlapWarning)
        try:
            spec = build(sc, loaded.source, loaded.base_dir, seed=seed)
        except ScenarioError as e:  # blame --set where an override is at fault
            raise loaded.blame(e) from None
        if sc.formation.dR_avoid_fill is None:  # else dR_avoid is re-chosen within the bound
            check_dispersion(sc.formation.formation(), sc.swarm.n_robots)
    for w in caught:
        if issubclass(w.category, DispersionWarning):
            _warn(loaded.source, "formation.dR_avoid", w.message)
        elif issubclass(w.category, StartOverlapWarning):
            _warn(loaded.source, getattr(w.message, "key", "init"), w.message)
    with user_input(loaded.source):
        try:
            check_memory(spec)
        except ValueError as e:
            raise InputError(str(e), source=loaded.source, key="sim") from None
    toml = resolved_toml(sc, seed=spec.seed, base_dir=loaded.base_dir)
    err = Console(stderr=True)
    signals.check()  # interrupted during start-up: nothing computed, nothing to write
    # From here on a signal ends the simulation at its next step, and what was computed is
    # written (see swarmband.cli.signals).
    stage = StagedFolder(out_path, force=force)
    try:
        try:
            check_disk(spec, stage.path.parent)
        except ValueError as e:
            raise InputError(str(e), source=loaded.source, key="sim") from None
        traj = _simulate(spec, show_progress=err.is_terminal and not quiet, console=err)
        metrics, drawn, interrupted, log = _write(
            stage, traj, toml, figures, sc.formation.formation(), out_path
        )
    except OSError as e:
        stage.discard()
        if e.errno in _NO_SPACE:
            raise InputError(
                "no space left on the disk while writing the run folder (nothing was "
                "kept); free some space, or raise sim.record_every",
                source=str(out_path),
            ) from None
        raise
    except BaseException:
        stage.discard()
        raise
    if quiet:
        typer.echo(str(out_path))
    else:
        _summary(sc.name or loaded.source, out_path, metrics, traj, drawn, log)
    if interrupted or _stop():
        typer.echo(
            f"{PROG}: interrupted: {out_path} holds the {traj.n_steps} recorded steps", err=True
        )
        signals.mark_reported()
        raise typer.Exit(signals.exit_code())


def _summary(
    name: str,
    out: Path,
    metrics: dict[str, float],
    traj: Trajectory,
    drawn: list[Path],
    log: list[str],
) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    # User text (names, file paths, log lines) is never read as Rich markup.
    con = Console(file=sys.stdout, highlight=False, markup=False)
    simulated = traj.t[-1] if traj.n_steps else 0.0
    table = Table(
        title=Text(name), caption=Text(f"{traj.n_robots} robots, {simulated:.1f} s simulated")
    )
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in metrics.items():
        table.add_row(k, "n/a" if v != v else (f"{v:.4g}" if isinstance(v, float) else str(v)))
    con.print(table)
    for line in log:  # soft wrap: a path or a log line is never broken across lines
        con.print(f"  log: {line}", soft_wrap=True)
    con.print(f"run folder: {out}", soft_wrap=True)
    for p in drawn:
        con.print(f"  figure: {p}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    app.command("run", help="Simulate a scenario and write its run folder.")(run)
