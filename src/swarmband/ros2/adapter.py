"""``Ros2Vehicle``: a robot driven over ROS 2 topics, the vehicle adapter of an agent
(:class:`swarmband.runtime.adapter.VehicleAdapter`).

Its pose is the latest ``/<ns>/robot<k>/odom`` (``nav_msgs/Odometry``: position in metres,
the yaw of its quaternion, the forward speed of its twist); each command is a
``/<ns>/robot<k>/cmd_vel`` (``geometry_msgs/Twist``, body frame, :mod:`.drive`). The odom
frame is the swarm's frame: every robot's odometry must share it (a localisation, a motion
capture, or the stand-in fleet).

Safety: a zero ``Twist`` instead of the command whenever the latest odom is older than
``odom_timeout`` (the robot stops until its pose comes back), and a zero ``Twist`` when
the agent ends (:meth:`halt`: the scenario's end, Ctrl-C, SIGTERM, an error). An agent
killed outright cannot send one: ``swarmband ros2`` sends it for it.

Made by the runtime's agent as ``Ros2Vehicle(spec=..., robot=...)`` (``swarmband agent
--adapter swarmband.ros2.adapter:Ros2Vehicle``), configured by the environment that
``swarmband ros2`` sets: ``SWARMBAND_ROS2_NAMESPACE``, ``SWARMBAND_ROS2_ROBOT_NAME`` (how
robot k is named, ``robot{i}``), ``SWARMBAND_ROS2_IDS`` (the ROS robot number of each
scenario robot, ``0,1,2``), ``SWARMBAND_ROS2_ODOM_TIMEOUT`` (s), and ROS 2's own
``ROS_DOMAIN_ID`` and ``CYCLONEDDS_URI``.
"""

from __future__ import annotations

import math
import os
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.ros2 import dds
from swarmband.ros2.drive import command_velocity
from swarmband.runtime.adapter import Array, Pose

if TYPE_CHECKING:
    from swarmband.sim import RunSpec

#: Seconds without a new odom after which a robot is sent zero instead of its command.
ODOM_TIMEOUT = 1.0
#: Seconds a vehicle waits for its first odom when it is made.
FIRST_ODOM = 10.0
#: Zero Twists sent when an agent ends (reliable, but a stop is worth repeating).
HALT_REPEATS = 3


def ros_ids(n: int, env: dict[str, str] | None = None) -> list[int]:
    """The ROS robot number of each of the ``n`` scenario robots (``SWARMBAND_ROS2_IDS``;
    default 0 to n - 1)."""
    raw = (os.environ if env is None else env).get("SWARMBAND_ROS2_IDS", "").strip()
    if not raw:
        return list(range(n))
    ids = [int(x) for x in raw.split(",")]
    if len(ids) != n:
        raise InvalidInput(f"SWARMBAND_ROS2_IDS={raw!r}: {len(ids)} robots, the swarm has {n}")
    return ids


class Ros2Vehicle:
    """One robot behind ROS 2 topics (see the module docstring).

    Args:
        spec: the run (its fleet gives the robot's model and limits).
        robot: the robot's index in the scenario.
        namespace: where the robots' topics are (:class:`~swarmband.ros2.dds.Names`); None:
            ``SWARMBAND_ROS2_NAMESPACE`` and ``SWARMBAND_ROS2_ROBOT_NAME`` (default
            ``/robot{i}``).
        ros_id: its ROS robot number, ``robot<k>``; None: from ``SWARMBAND_ROS2_IDS``.
        odom_timeout: seconds; None: ``SWARMBAND_ROS2_ODOM_TIMEOUT`` or :data:`ODOM_TIMEOUT`.
        domain: the DDS domain; None: ``ROS_DOMAIN_ID``.
        first_odom: seconds to wait for the first odom.

    Raises:
        InvalidInput: no odom within ``first_odom`` seconds (one line naming the topic).
    """

    def __init__(
        self, spec: RunSpec, robot: int, *, namespace: dds.Names | None = None,
        ros_id: int | None = None, odom_timeout: float | None = None,
        domain: int | None = None, first_odom: float = FIRST_ODOM,
    ) -> None:  # fmt: skip
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from swarmband.ros2.messages import Odometry, Twist

        env = os.environ
        where = namespace if namespace is not None else dds.names(
            env.get("SWARMBAND_ROS2_NAMESPACE", ""),
            env.get("SWARMBAND_ROS2_ROBOT_NAME") or dds.ROBOT_NAME,
        )
        fleet = spec.swarm.fleet
        self.model, self.params = fleet.models[robot], fleet.robot_params(robot)
        self.ros_id = ros_ids(fleet.n)[robot] if ros_id is None else ros_id
        timeout = env.get("SWARMBAND_ROS2_ODOM_TIMEOUT")
        self.odom_timeout = (float(timeout) if timeout else ODOM_TIMEOUT) if odom_timeout is None \
            else float(odom_timeout)  # fmt: skip
        self.odom_topic = where.topic(self.ros_id, "odom")
        self.cmd_topic = where.topic(self.ros_id, "cmd_vel")
        self._dp = dds.participant(domain)
        self._reader = DataReader(self._dp, Topic(self._dp, dds.dds_topic(self.odom_topic),
                                                  Odometry), qos=dds.odometry_qos())  # fmt: skip
        self._writer = DataWriter(self._dp, Topic(self._dp, dds.dds_topic(self.cmd_topic), Twist),
                                  qos=dds.command_qos())  # fmt: skip
        self._last: Any = None
        self._heard = -math.inf  # monotonic s of the latest odom
        self.stale_stops = 0  # commands replaced by a stop: the odom was too old
        self.sent = 0
        end = time.monotonic() + first_odom
        while self._latest() is None:
            if time.monotonic() > end:
                raise InvalidInput(f"robot {robot}: no odom on {self.odom_topic} within "
                                   f"{first_odom:g} s")  # fmt: skip
            time.sleep(0.02)

    def _latest(self) -> Any:
        for s in self._reader.take(N=64):
            info = getattr(s, "sample_info", None)
            if info is None or info.valid_data:
                self._last, self._heard = s, time.monotonic()
        return self._last

    def _state(self) -> Array:
        """``[4]`` the latest odom's ``(x, y, yaw, speed)`` (as last taken)."""
        o = self._last
        p, tw = o.pose.pose, o.twist.twist
        from swarmband.ros2.messages import yaw_of

        speed = math.hypot(tw.linear.x, tw.linear.y) if self.model == "holonomic" else tw.linear.x
        return np.array([p.position.x, p.position.y, yaw_of(p.orientation), speed])

    def pose(self) -> Pose:
        self._latest()
        x, y, yaw, v = (float(a) for a in self._state())
        return Pose(x, y, yaw, v)

    def fresh(self) -> bool:
        """Whether the latest odom is within :attr:`odom_timeout` seconds (what has arrived
        taken first)."""
        self._latest()
        return time.monotonic() - self._heard <= self.odom_timeout

    def command(self, u: Array, dt: float) -> None:
        from swarmband.ros2.messages import STOP, twist

        if not self.fresh():
            self.stale_stops += 1
            self._writer.write(STOP)
            return
        forward, left, turn = command_velocity(self.model, self.params, self._state(), u, dt)
        self._writer.write(twist(forward, left, turn))
        self.sent += 1

    def halt(self) -> None:
        """Send the robot zero (the agent is ending)."""
        from swarmband.ros2.messages import STOP

        for _ in range(HALT_REPEATS):
            self._writer.write(STOP)
            time.sleep(0.02)
        dds.acknowledged(self._writer)
