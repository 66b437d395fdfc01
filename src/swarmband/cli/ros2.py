"""``swarmband ros2`` (drive ROS 2 robots: every robot's controller from the runtime, on its
``odom`` and ``cmd_vel`` topics over DDS) and ``swarmband ros2-sim`` (a stand-in fleet
behind the same topics). Both need the ros2 extra (Cyclone DDS) and the runtime's; see
docs/ros2.md.

What ``swarmband ros2`` guarantees about stopping: every robot is sent a zero ``Twist`` when
the run ends, on Ctrl-C or SIGTERM, when its odom is older than ``--odom-timeout`` (until it
comes back) and when its agent dies; robots whose odom never arrives are named before
anything starts (one line, exit 2, after ``--wait`` seconds).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from swarmband.cli import signals
from swarmband.cli.errors import PROG, InputError, end_interrupted
from swarmband.cli.folder import run_folder
from swarmband.cli.run import Scenario

if TYPE_CHECKING:
    from swarmband.ros2.dds import Names
    from swarmband.workflow import Prepared

#: The vehicle adapter every agent of ``swarmband ros2`` drives.
ADAPTER = "swarmband.ros2.adapter:Ros2Vehicle"

_Namespace = Annotated[
    str, typer.Option("--namespace", metavar="NS", help="The robots' ROS 2 namespace: "
                      "/NS/robot<i>/odom and /NS/robot<i>/cmd_vel (default: none).")
]  # fmt: skip
_RobotName = Annotated[
    str,
    typer.Option("--robot-name", metavar="NAME", help="How robot i is named under the namespace, "
                 "with {i} for its number: robot{i} (/NS/robot3/odom) or cf{i}."),
]  # fmt: skip
_Robots = Annotated[
    str | None,
    typer.Option("--robots", metavar="IDS", help="The ROS robot numbers to drive, 0-5 or 0,2,7: "
                 "one robot of the scenario each (sets swarm.n_robots; default: the "
                 "scenario's robots, 0 to N-1)."),
]  # fmt: skip
_Seed = Annotated[int | None, typer.Option("--seed", min=0, help="Override sim.seed.")]
_Overrides = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY=VALUE", help="Override a scenario key (repeatable)."),
]


def _need_ros2() -> None:
    import importlib.util

    from swarmband.cli.swarm import need_runtime

    need_runtime()
    if importlib.util.find_spec("cyclonedds") is None:
        raise InputError("needs the ros2 extra (cyclonedds not installed): "
                         "pip install 'swarmband[ros2]'")  # fmt: skip


def _robot_ids(robots: str | None) -> list[int] | None:
    from swarmband.sweep.spec import SweepError, parse_seeds

    if robots is None:
        return None
    try:
        return parse_seeds(robots, flag="--robots", noun="robot")
    except SweepError as e:
        raise InputError(str(e).removeprefix("--robots: "), source="--robots") from None


def _prepare(scenario: str, robots: str | None, seed: int | None,
             overrides: list[str] | None) -> tuple[Prepared, list[int]]:  # fmt: skip
    """The scenario with ``--robots`` (its count as swarm.n_robots) and the ROS ids."""
    from swarmband.runtime.controller import supported
    from swarmband.workflow import prepare

    ids = _robot_ids(robots)
    items = list(overrides or [])
    if ids is not None:
        items.append(f"swarm.n_robots={len(ids)}")
    plan = prepare(scenario, items, seed)
    supported(plan.spec)
    return plan, ids if ids is not None else list(range(plan.spec.swarm.n))


class _Stopper:
    """Zero Twists from this process: for a robot whose agent died, and for all at the end."""

    def __init__(self, where: Names, ids: list[int]) -> None:
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        from swarmband.ros2 import dds
        from swarmband.ros2.messages import Twist

        self.ids = ids
        self._dp = dds.participant()
        topics = [dds.dds_topic(where.topic(k, "cmd_vel")) for k in ids]
        self._w = [DataWriter(self._dp, Topic(self._dp, t, Twist), qos=dds.command_qos())
                   for t in topics]  # fmt: skip
        self.sent: dict[int, int] = {}

    def stop(self, i: int, repeats: int = 3) -> None:
        from swarmband.ros2.messages import STOP

        for _ in range(repeats):
            self._w[i].write(STOP)
        self.sent[self.ids[i]] = self.sent.get(self.ids[i], 0) + repeats

    def stop_all(self) -> None:
        from swarmband.ros2 import dds

        for i in range(len(self.ids)):
            self.stop(i)
        for w in self._w:  # (before this process and its participant end)
            dds.acknowledged(w)


def _await_odom(where: Names, ids: list[int], wait: float) -> None:
    """Every robot's odom within ``wait`` seconds, or one line naming those without."""
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from swarmband.ros2 import dds
    from swarmband.ros2.messages import Odometry

    dp = dds.participant()
    topics = {k: where.topic(k, "odom") for k in ids}
    typer.echo(f"{PROG}: waiting up to {wait:g} s for the odom of {len(ids)} robots "
               f"({topics[ids[0]]}, ..., domain {dds.domain_id()})", err=True)  # fmt: skip
    readers = {k: DataReader(dp, Topic(dp, dds.dds_topic(t), Odometry), qos=dds.odometry_qos())
               for k, t in topics.items()}  # fmt: skip
    missing = set(ids)
    end = time.monotonic() + wait
    while missing and time.monotonic() < end and not signals.stopped():
        for k in list(missing):
            if readers[k].take(N=8):
                missing.discard(k)
        time.sleep(0.05)
    signals.check()
    if missing:
        names = ", ".join(topics[k] for k in sorted(missing))
        raise InputError(
            f"no odom from robot {', '.join(str(k) for k in sorted(missing))} within {wait:g} s "
            f"({names}); is the fleet up, on ROS_DOMAIN_ID={dds.domain_id()}?",
            source="--wait",
        )


def ros2(
    scenario: Scenario,
    out: Annotated[str, typer.Option("--out", "-o", help="The run folder to write: new, or "
                                     "empty (see --force).")],
    namespace: _Namespace = "", robot_name: _RobotName = "robot{i}", robots: _Robots = None,
    seed: _Seed = None, overrides: _Overrides = None,
    odom_timeout: Annotated[float, typer.Option(
        "--odom-timeout", min=0.05, max=60.0, help="Seconds without odom after which a robot "
        "is sent zero (until its odom comes back).")] = 1.0,
    wait: Annotated[float, typer.Option(
        "--wait", min=0.1, max=600.0, help="Seconds to wait for every robot's first odom.")] = 10.0,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Draw the figures.")]
    = True,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing run folder.")]
    = False,
) -> None:  # fmt: skip
    """Drive ROS 2 robots: every robot's controller as its own process (signed Zenoh between
    them), its pose from /NS/robot<i>/odom and its command to /NS/robot<i>/cmd_vel over DDS
    (ROS_DOMAIN_ID, CYCLONEDDS_URI); writes the run folder from the poses as heard."""
    _need_ros2()
    from swarmband.cli.swarm import run_and_write
    from swarmband.ros2 import dds
    from swarmband.runtime.launch import SwarmOptions

    where = dds.names(namespace, robot_name)
    dds.domain_id()  # a bad ROS_DOMAIN_ID before anything starts
    out_path = run_folder(out, force=force)
    plan, ids = _prepare(scenario, robots, seed, overrides)
    _await_odom(where, ids, wait)
    os.environ.update({  # what each agent's Ros2Vehicle reads (its process inherits them)
        "SWARMBAND_ROS2_NAMESPACE": where.namespace, "SWARMBAND_ROS2_ROBOT_NAME": where.robot,
        "SWARMBAND_ROS2_IDS": ",".join(map(str, ids)),
        "SWARMBAND_ROS2_ODOM_TIMEOUT": repr(odom_timeout),
    })  # fmt: skip
    stopper = _Stopper(where, ids)
    options = SwarmOptions(adapter=ADAPTER, on_exit=lambda i, code: stopper.stop(i), mesh=True)
    shown = f"{where.namespace}/{where.robot.replace('{i}', '<i>')}, domain {dds.domain_id()}"
    banner = (f"{PROG}: {len(ids)} robots of {plan.loaded.scenario.name} on ROS 2 ({shown}), "
              f"{plan.spec.duration:g} s")  # fmt: skip
    try:
        run_and_write(plan, options, out_path, banner, figures=figures, force=force)
    finally:
        stopper.stop_all()


def ros2_sim(
    scenario: Scenario, namespace: _Namespace = "", robot_name: _RobotName = "robot{i}",
    robots: _Robots = None, seed: _Seed = None, overrides: _Overrides = None,
    duration: Annotated[float | None, typer.Option(
        "--duration", min=0.1, help="Seconds to run (default: until Ctrl-C or SIGTERM).")] = None,
    stats: Annotated[Path | None, typer.Option(
        "--stats", metavar="FILE", help="Write the fleet's counters (JSON) here at the end.")]
    = None,
) -> None:  # fmt: skip
    """A stand-in fleet: the scenario's robots, simulated with its vehicle models, behind
    /NS/robot<i>/cmd_vel and /NS/robot<i>/odom on DDS, to try 'swarmband ros2' without
    hardware."""
    _need_ros2()
    from swarmband.ros2 import dds
    from swarmband.ros2.fleet import StandInFleet

    where = dds.names(namespace, robot_name)
    plan, ids = _prepare(scenario, robots, seed, overrides)
    fleet = StandInFleet(plan.spec, where, ids)
    typer.echo(f"{PROG}: {len(ids)} stand-in robots of {plan.loaded.scenario.name} on "
               f"{where.topic(ids[0], 'odom')} ... (domain {dds.domain_id()}); "
               "Ctrl-C ends", err=True)  # fmt: skip
    st = fleet.run(signals.stopped, duration if duration is not None else float("inf"))
    summary = {"robots": ids, "steps": st.steps, "commands": st.commands,
               "stopped_steps": st.stopped}  # fmt: skip
    if stats is not None:
        stats.write_text(json.dumps(summary) + "\n", encoding="utf-8")
    typer.echo(json.dumps(summary))
    if signals.stopped():
        end_interrupted()


def register(app: typer.Typer) -> None:
    app.command("ros2")(ros2)
    app.command("ros2-sim")(ros2_sim)
