"""``swarmband run NAME_OR_FILE --out DIR [--seed S] [--set section.key=value ...]``."""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

import swarmband
from swarmband.cli.errors import EXIT_INTERRUPTED, PROG
from swarmband.formations import DispersionWarning, check_dispersion
from swarmband.io import FIGURES, write_run
from swarmband.metrics import all_metrics
from swarmband.scenarios import build, load, resolved_toml
from swarmband.sim import Engine, RunSpec, Trajectory


def _simulate(spec: RunSpec, show_progress: bool, console: Console) -> Trajectory:
    engine = Engine(spec)
    if not show_progress:
        return engine.run()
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

        return engine.run(tick)


def run(
    scenario: Annotated[
        str, typer.Argument(help="A built-in scenario name (see 'swarmband list') or a .toml file.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The run folder to write.")],
    seed: Annotated[int | None, typer.Option("--seed", min=0, help="Override sim.seed.")] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a scenario key: section.key=value (repeatable)."),
    ] = None,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="Draw the figures.")
    ] = True,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Print only the run folder's path.")
    ] = False,
) -> None:
    """Simulate a scenario and write its run folder (data, metrics and figures)."""
    err = Console(stderr=True)
    loaded = load(scenario, list(overrides or []))
    sc = loaded.scenario
    spec = build(sc, loaded.source, loaded.base_dir, seed=seed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DispersionWarning)
        if sc.formation.dR_avoid_fill is None:  # else dR_avoid is re-chosen within the bound
            check_dispersion(sc.formation.formation(), sc.swarm.n_robots)
    for w in caught:
        typer.echo(f"{PROG}: warning: {loaded.source}: formation.dR_avoid: {w.message}", err=True)
    traj = _simulate(spec, show_progress=err.is_terminal and not quiet, console=err)
    metrics = all_metrics(traj) if traj.n_steps else {}
    write_run(out, traj, resolved_toml(sc, seed=spec.seed), metrics, swarmband.__version__)
    drawn: list[Path] = []
    if figures and traj.n_steps:
        from swarmband.plot import draw_all  # Matplotlib only when figures are wanted

        drawn = draw_all(traj, out / FIGURES, formation=sc.formation.formation())
    interrupted = bool(traj.meta.get("interrupted"))
    if quiet:
        typer.echo(str(out))
    else:
        _summary(sc.name or loaded.source, out, metrics, traj, drawn)
    if interrupted:
        typer.echo(f"{PROG}: interrupted: {out} holds the {traj.n_steps} recorded steps", err=True)
        raise typer.Exit(EXIT_INTERRUPTED)


def _summary(
    name: str, out: Path, metrics: dict[str, float], traj: Trajectory, drawn: list[Path]
) -> None:
    con = Console(file=sys.stdout, highlight=False)
    simulated = traj.t[-1] if traj.n_steps else 0.0
    table = Table(title=name, caption=f"{traj.n_robots} robots, {simulated:.1f} s simulated")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in metrics.items():
        table.add_row(k, "n/a" if v != v else (f"{v:.4g}" if isinstance(v, float) else str(v)))
    con.print(table)
    for line in traj.meta.get("log", []):
        con.print(f"  log: {line}")
    con.print(f"run folder: {out}")
    for p in drawn:
        con.print(f"  figure: {p}")


def register(app: typer.Typer) -> None:
    app.command("run", help="Simulate a scenario and write its run folder.")(run)
