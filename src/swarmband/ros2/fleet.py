"""``swarmband ros2-sim``: a stand-in fleet behind ROS 2 topics, to try ``swarmband ros2``
without hardware.

Each robot of the scenario starts where the scenario starts it, moves under its latest
``/<ns>/robot<k>/cmd_vel`` with the scenario's vehicle model and limits
(:func:`swarmband.ros2.drive.move`), and publishes its ``/<ns>/robot<k>/odom`` (in one
shared ``odom`` frame) every step. A robot whose last command is older than
``command_timeout`` stops, as a driver's watchdog stops it. Its QoS are a ROS 2 driver's:
odom written reliable, keep-last 10; cmd_vel read reliable, keep-last 1 (the latest).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmband.ros2 import dds
from swarmband.ros2.drive import BodyVelocity, move

if TYPE_CHECKING:
    from swarmband.sim import RunSpec

#: Seconds after its last cmd_vel at which a robot of the stand-in fleet stops.
COMMAND_TIMEOUT = 0.5


@dataclass
class FleetStats:
    """What the stand-in fleet counted: steps, and per robot the commands it took."""

    steps: int = 0
    commands: list[int] = field(default_factory=list)
    stopped: list[int] = field(default_factory=list)  # steps a robot stood for want of a command


class StandInFleet:
    """The scenario's robots, simulated, behind their ROS 2 topics.

    Args:
        spec: the run: its fleet, start poses and ``dt`` (the step; odom is sent every step).
        names: where the robots' topics are (:func:`swarmband.ros2.dds.names`).
        ids: the ROS robot number of each scenario robot (``robot<k>``).
        domain: the DDS domain; None: ``ROS_DOMAIN_ID``.
        command_timeout: seconds.
    """

    def __init__(
        self, spec: RunSpec, names: dds.Names, ids: list[int], domain: int | None = None,
        command_timeout: float = COMMAND_TIMEOUT,
    ) -> None:  # fmt: skip
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from swarmband.ros2.messages import Odometry, Twist

        sw = spec.swarm
        self.spec, self.ids, self.dt = spec, ids, float(spec.dt)
        self.models = [sw.fleet.models[i] for i in range(sw.n)]
        self.params = [sw.fleet.robot_params(i) for i in range(sw.n)]
        self.state = np.column_stack([sw.init_pos, sw.init_heading, np.zeros(sw.n)])
        self.command_timeout = command_timeout
        self._dp = dds.participant(domain)
        odom_qos = Qos(Policy.Reliability.Reliable(0), Policy.Durability.Volatile,
                       Policy.History.KeepLast(10))  # fmt: skip
        cmd_qos = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(1))
        self._readers, self._writers = [], []
        for k in ids:
            cmd = dds.dds_topic(names.topic(k, "cmd_vel"))
            odom = dds.dds_topic(names.topic(k, "odom"))
            self._readers.append(DataReader(self._dp, Topic(self._dp, cmd, Twist), qos=cmd_qos))
            self._writers.append(DataWriter(self._dp, Topic(self._dp, odom, Odometry),
                                            qos=odom_qos))  # fmt: skip
        self._cmd: list[BodyVelocity] = [(0.0, 0.0, 0.0)] * sw.n
        self._heard = [-math.inf] * sw.n
        self.stats = FleetStats(commands=[0] * sw.n, stopped=[0] * sw.n)

    def _take(self, i: int, now: float) -> BodyVelocity:
        for s in self._readers[i].take(N=16):
            info = getattr(s, "sample_info", None)
            if info is None or info.valid_data:
                self._cmd[i] = (s.linear.x, s.linear.y, s.angular.z)
                self._heard[i] = now
                self.stats.commands[i] += 1
        if now - self._heard[i] > self.command_timeout:
            self.stats.stopped[i] += 1
            return (0.0, 0.0, 0.0)
        return self._cmd[i]

    def publish(self) -> None:
        """Every robot's odom, now."""
        from swarmband.ros2.messages import odometry

        t = time.time()
        for i, w in enumerate(self._writers):
            x, y, yaw, _ = (float(a) for a in self.state[i])
            forward, left, turn = self._cmd[i] if self._heard[i] > -math.inf else (0.0, 0.0, 0.0)
            w.write(odometry(t, x, y, yaw, forward, left, turn))

    def step(self) -> None:
        """One step of every robot under its latest command, then its odom."""
        now = time.monotonic()
        for i in range(len(self.ids)):
            vel = self._take(i, now)
            self.state[i] = move(self.models[i], self.params[i], self.state[i], vel, self.dt)
        self.stats.steps += 1
        self.publish()

    def run(self, stop: Callable[[], bool], duration: float = math.inf,
            tick: Callable[[float], Any] | None = None) -> FleetStats:  # fmt: skip
        """Step on the wall clock every ``dt`` until ``stop()`` or ``duration`` seconds."""
        start = time.monotonic()
        next_t = start
        while not stop() and time.monotonic() - start < duration:
            self.step()
            if tick is not None:
                tick(time.monotonic() - start)
            next_t += self.dt
            time.sleep(max(next_t - time.monotonic(), 0.0))
        return self.stats
