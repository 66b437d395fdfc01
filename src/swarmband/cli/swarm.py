"""``swarmband swarm`` (a scenario as processes on Zenoh) and ``swarmband agent`` (one robot).

Both need the runtime extra (``pip install 'swarmband[runtime]'``: eclipse-zenoh, cryptography,
foxglove-sdk). The swarm key of ``swarmband agent`` comes from ``SWARMBAND_SWARM_KEY_FILE`` or
``SWARMBAND_SWARM_KEY``, never from an argument: a command line is readable by every user of the
machine. See docs/runtime.md.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from swarmband.cli import signals
from swarmband.cli.errors import DEBUG_ENV, EXIT_INTERNAL, PROG, InputError, end_interrupted
from swarmband.cli.folder import run_folder, staged
from swarmband.cli.writing import writing

if TYPE_CHECKING:
    from swarmband.runtime.faults import Faults

MCAP_FILE = "run.mcap"
RUNTIME_FILE = "runtime.json"


def need_runtime() -> None:
    """A clear line, not an ImportError, where the runtime extra is not installed."""
    import importlib.util

    missing = [
        m for m in ("zenoh", "cryptography", "foxglove") if importlib.util.find_spec(m) is None
    ]
    if missing:
        raise InputError(
            f"needs the runtime extra ({', '.join(missing)} not installed): "
            "pip install 'swarmband[runtime]'"
        )


# The help's panels (each a table of its own, so no option's columns squeeze another's help).
_OUTPUT = "Run folder"
_FAULTS = "Faults to inject"


def _fault(flag: str, metavar: str, help: str) -> Any:
    """A ``swarmband swarm`` option of the faults panel."""
    return typer.Option(flag, metavar=metavar, help=help, rich_help_panel=_FAULTS)


_Scenario = Annotated[
    str,
    typer.Argument(
        metavar="SCENARIO", help="A built-in scenario (see 'swarmband list') or a .toml file."
    ),
]
_Out = Annotated[
    str,
    typer.Option(
        "--out", "-o", metavar="DIR", help="The run folder to write: new, or empty.",
        rich_help_panel=_OUTPUT,
    ),
]  # fmt: skip
Seed = Annotated[int | None, typer.Option("--seed", min=0, metavar="N", help="Override sim.seed.")]
_Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY=VALUE", help="Override a scenario key: sim.duration=60."),
]
_Kill = Annotated[
    list[str] | None, _fault("--kill", "PERCENT%@TIME", "SIGKILL a share of the agents: 30%@60.")
]
_Loss = Annotated[
    float | None, _fault("--loss", "P", "Loss at each receiver, in [0, 1) (default: comms.loss).")
]
_Latency = Annotated[
    float | None,
    _fault("--latency", "SECONDS", "How long each message is held (default: comms.latency)."),
]
_Partition = Annotated[
    list[str] | None,
    _fault("--partition", "ROBOTS@START-END", "Cut robots off for a while: 0-4@30-50."),
]
_Attack = Annotated[
    list[str] | None,
    _fault("--attack", "COUNT@TIME", "Send COUNT bad messages of each kind at TIME: 1000@20."),
]
_SwarmTimeScale = Annotated[
    float,
    typer.Option(
        "--time-scale", metavar="X", help="Scenario seconds per wall second (1: real time)."
    ),
]
_Rate = Annotated[
    float | None,
    typer.Option(
        "--rate", metavar="HZ", help="Control steps per scenario second (default: 1 / sim.dt)."
    ),
]
_Clock = Annotated[
    str,
    typer.Option(
        "--clock", metavar="wall|sim",
        help="wall: every process steps on the wall clock (at --time-scale); sim: the "
        "launcher steps the swarm, as fast as the machine goes, no deadline missed.",
    ),
]  # fmt: skip
_Figures = Annotated[
    bool,
    typer.Option(
        "--figures/--no-figures", metavar="", help="Draw the figures.", rich_help_panel=_OUTPUT
    ),
]
_Force = Annotated[
    bool,
    typer.Option(
        "--force", metavar="", help="Replace the run folder at --out, if there is one.",
        rich_help_panel=_OUTPUT,
    ),
]  # fmt: skip


def swarm(
    scenario: _Scenario, out: _Out, seed: Seed = None, overrides: _Overrides = None,
    kill: _Kill = None, loss: _Loss = None, latency: _Latency = None,
    partition: _Partition = None, attack: _Attack = None, time_scale: _SwarmTimeScale = 1.0,
    rate: _Rate = None, clock: _Clock = "wall", figures: _Figures = True, force: _Force = False,
) -> None:  # fmt: skip
    """Run a scenario as processes: one agent per robot on Zenoh (loopback, peer mode), a
    centre publisher and a recorder; writes the run folder plus run.mcap and runtime.json."""
    need_runtime()
    from swarmband.runtime.controller import supported
    from swarmband.runtime.launch import SwarmOptions
    from swarmband.workflow import prepare

    _check_ranges(time_scale, clock, rate=rate, loss=loss, latency=latency)
    out_path = run_folder(out, force=force)
    plan = prepare(scenario, list(overrides or []), seed)
    supported(plan.spec)  # a convoy escort is refused before anything is started or said
    n = plan.spec.swarm.n
    faults = _faults(n, kill, loss, latency, partition, attack)
    options = SwarmOptions(time_scale=time_scale, faults=faults, rate=rate, clock=clock)
    signals.check()
    banner = (
        f"{PROG}: {n} agents of {plan.loaded.scenario.name}, {plan.spec.duration:g} s "
        + ("on the simulated clock" if clock == "sim" else f"at x{time_scale:g}")
    )
    run_and_write(plan, options, out_path, banner, figures=figures, force=force)


def run_and_write(
    plan: Any, options: Any, out_path: Path, banner: str, *, figures: bool, force: bool
) -> Any:
    """Run a prepared scenario as processes (``options``: a ``SwarmOptions``) and write its
    run folder, ``runtime.json`` and ``run.mcap`` (staged beside ``out_path``, moved there
    whole); say what it achieved and end as ``swarmband swarm`` does. Returns the run."""
    from swarmband.io.mcap import write_mcap

    with staged(plan, out_path, force=force) as stage:
        typer.echo(banner, err=True)
        done = _run_with_progress(plan, options)
        with writing(out_path, no_space="nothing of the run was kept; free some space"):
            (stage.path / RUNTIME_FILE).write_text(
                json.dumps(done.runtime, indent=2) + "\n", encoding="utf-8"
            )
            if done.result.trajectory.n_steps:
                write_mcap(stage.path / MCAP_FILE, done.result.trajectory)
            done.result.write(
                out_path, figures=figures, stage=stage, interruptible=signals.raising
            )
    _report(done, out_path)
    return done


def _check_ranges(
    time_scale: float, clock: str, *, rate: float | None, loss: float | None,
    latency: float | None,
) -> None:  # fmt: skip
    """The ranges first (runtime.limits, the library's too): nonsense starts nothing."""
    from swarmband.runtime.clock import check_clock
    from swarmband.runtime.limits import check_latency, check_loss, check_rate, check_time_scale

    check_time_scale(time_scale, "--time-scale")
    check_clock(clock)
    for check, flag, value in (
        (check_rate, "--rate", rate), (check_loss, "--loss", loss),
        (check_latency, "--latency", latency),
    ):  # fmt: skip
        if value is not None:
            check(value, flag)


def _faults(
    n: int, kill: list[str] | None, loss: float | None, latency: float | None,
    partition: list[str] | None, attack: list[str] | None,
) -> Faults:  # fmt: skip
    """The faults of the command line, for a swarm of ``n`` robots."""
    from swarmband.runtime.faults import Attack, Faults, Kill
    from swarmband.scenarios.faults import Partition

    return Faults(
        kills=tuple(Kill.parse(k) for k in kill or []),
        loss=loss,
        latency=latency,
        partitions=tuple(Partition.parse(p, n) for p in partition or []),
        attacks=tuple(Attack.parse(a) for a in attack or []),
    )


def _report(done: Any, out_path: Path) -> None:
    """What the swarm achieved (stdout), its warnings and its end (stderr, the exit code)."""
    m = done.result.metrics
    typer.echo(str(out_path))
    keys = ("band_fraction_final", "time_to_band", "spacing_cv", "collisions")
    typer.echo("  " + ", ".join(f"{k} = {m[k]:.3g}" for k in keys if k in m))
    rt = done.runtime
    typer.echo(
        f"  {rt['processes']} agent processes ({rt['agents_reported']} reported), "
        f"{rt['deadline_miss_fraction']:.1%} of control steps missed, "
        f"messages dropped: {sum(rt['drops'].values())}"
    )
    if rt.get("degraded"):  # status "degraded": the run is kept, its numbers are suspect
        typer.echo(f"{PROG}: warning: {rt['degraded']}; see {out_path / RUNTIME_FILE}", err=True)
    if done.failure is not None:  # status "failed": exit 1 as an internal error, in one line
        if os.environ.get(DEBUG_ENV, "") not in ("", "0") and done.error is not None:
            traceback.print_exception(done.error, file=sys.stderr)
        typer.echo(
            f"{PROG}: internal error: {done.failure}; {out_path} holds what was recorded", err=True
        )
        signals.mark_reported()
        raise typer.Exit(EXIT_INTERNAL)
    if done.result.interrupted or signals.stopped():
        end_interrupted(f"{out_path} holds what was recorded")


def _run_with_progress(plan: Any, options: Any) -> Any:
    """``run_swarm`` with a progress bar of scenario time on a terminal (stderr)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from swarmband.runtime.launch import run_swarm

    err = Console(stderr=True)
    if not err.is_terminal:
        return run_swarm(plan, options, stop=signals.stopped)
    columns = (
        TextColumn("[bold]running"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}%"),
        TextColumn("t = {task.fields[t]:.1f} s"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=err, transient=True) as bar:
        task = bar.add_task("swarm", total=plan.spec.duration or 1.0, t=0.0)

        def tick(t: float, total: float) -> None:
            bar.update(task, completed=t, t=t)

        return run_swarm(plan, options, stop=signals.stopped, progress=tick)


# The options `agent` and `center` share: how a process reaches the swarm, and its clock.
Connect = Annotated[
    list[str] | None,
    typer.Option(
        "--connect", metavar="ENDPOINT", help="A Zenoh endpoint to reach the swarm: tcp/HOST:PORT."
    ),
]
Listen = Annotated[
    list[str] | None,
    typer.Option(
        "--listen", metavar="ENDPOINT", help="A Zenoh endpoint to listen on (tcp/127.0.0.1:0)."
    ),
]
SwarmName = Annotated[
    str, typer.Option("--swarm", metavar="NAME", help="The swarm's name (the same for all).")
]
Epoch = Annotated[
    float | None,
    typer.Option(
        "--epoch", metavar="UNIX_S", help="Wall-clock time of scenario time 0 (default: now)."
    ),
]
TimeScale = Annotated[
    float, typer.Option("--time-scale", metavar="X", help="Scenario seconds per wall second.")
]
Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY=VALUE", help="Override a scenario key (repeatable)."),
]


def agent(
    scenario: Annotated[
        str,
        typer.Argument(
            metavar="SCENARIO", help="The swarm's scenario (name or .toml), every agent's."
        ),
    ],
    robot: Annotated[int, typer.Option("--robot", min=0, metavar="ID", help="This robot's id.")],
    connect: Connect = None, listen: Listen = None, swarm_name: SwarmName = "swarm",
    epoch: Epoch = None, time_scale: TimeScale = 1.0, seed: Seed = None,
    overrides: Overrides = None,
    stats: Annotated[
        Path | None,
        typer.Option("--stats", metavar="FILE", help="Write the agent's counters (JSON) here."),
    ] = None,
    adapter: Annotated[
        str | None,
        typer.Option(
            "--adapter",
            metavar="MODULE:NAME",
            help="The vehicle to drive, MODULE:NAME or FILE.py:NAME, called as "
            "NAME(spec=..., robot=...) (default: the scenario's vehicle, simulated).",
        ),
    ] = None,
) -> None:  # fmt: skip
    """Run one robot: its controller on Zenoh, driving the built-in simulated vehicle or a
    real one through --adapter (swarmband.runtime.adapter; see docs/runtime.md). The swarm
    key comes from SWARMBAND_SWARM_KEY_FILE or SWARMBAND_SWARM_KEY; only peers holding it
    can connect (Zenoh's user-password authentication, derived from the key)."""
    need_runtime()
    from swarmband.runtime.adapter import load_adapter
    from swarmband.runtime.agent import AgentConfig, run_agent
    from swarmband.runtime.auth import SwarmKey
    from swarmband.runtime.limits import check_time_scale
    from swarmband.workflow import prepare

    check_time_scale(time_scale, "--time-scale")
    key = SwarmKey.from_env()
    plan = prepare(scenario, list(overrides or []), seed)
    if robot >= plan.spec.swarm.n:
        raise InputError(f"--robot {robot}: the swarm has robots 0 to {plan.spec.swarm.n - 1}")
    vehicle = None if adapter is None else load_adapter(adapter, plan.spec, robot)
    cfg = AgentConfig(
        robot=robot, swarm=swarm_name, connect=tuple(connect or ()),
        listen=tuple(listen or ("tcp/127.0.0.1:0",)),
        epoch=epoch if epoch is not None else time.time(), time_scale=time_scale,
        stats=stats, seed=plan.spec.seed,
    )  # fmt: skip
    st = run_agent(plan.spec, cfg, key, vehicle)
    typer.echo(json.dumps({"robot": st.robot, "steps": st.steps, "ended": st.ended}))


def center(
    scenario: Annotated[
        str,
        typer.Argument(metavar="SCENARIO", help="The swarm's scenario (name or .toml)."),
    ],
    connect: Connect = None, listen: Listen = None, swarm_name: SwarmName = "swarm",
    epoch: Epoch = None, time_scale: TimeScale = 1.0, overrides: Overrides = None,
) -> None:  # fmt: skip
    """Publish the formation centre of a scenario (fixed, waypoints, a GPX track) until the
    scenario's end (Section VI-A): the centre publisher of a swarm whose agents run elsewhere.
    The swarm key comes from SWARMBAND_SWARM_KEY_FILE or SWARMBAND_SWARM_KEY; only peers
    holding it can connect."""
    need_runtime()
    from swarmband.runtime.auth import SwarmKey
    from swarmband.runtime.center import CenterPublisher
    from swarmband.runtime.limits import check_time_scale
    from swarmband.runtime.session import open_session
    from swarmband.workflow import prepare

    check_time_scale(time_scale, "--time-scale")
    key = SwarmKey.from_env()
    plan = prepare(scenario, list(overrides or []))
    t0 = epoch if epoch is not None else time.time()
    session = open_session(
        list(listen or ("tcp/127.0.0.1:0",)), list(connect or ()), key=key, swarm=swarm_name
    )
    try:
        pub = CenterPublisher(session, plan.spec, swarm_name, key, t0, time_scale)
        pub.start()
        end = t0 + plan.spec.duration / time_scale + 1.0
        while time.time() < end and pub.running() and not signals.stopped():
            time.sleep(0.05)
        pub.close()
    finally:
        session.close()
    typer.echo(json.dumps({"center": "published", "messages": pub.sent}))
    if signals.stopped():
        end_interrupted()


def register(app: typer.Typer) -> None:
    app.command("swarm")(swarm)
    app.command("agent")(agent)
    app.command("center")(center)
