"""ROS 2 on DDS: the domain, the topic names and the QoS that a ROS 2 node's match.

A ROS 2 topic ``/ns/robot0/cmd_vel`` is the DDS topic ``rt/ns/robot0/cmd_vel``; the domain
is ``ROS_DOMAIN_ID`` (0 when unset), and Cyclone DDS reads its own configuration (the
network interface, peers) from ``CYCLONEDDS_URI``. The QoS are those ROS 2 matches by
default: ``cmd_vel`` is written reliable, volatile, keep-last 10 (rclcpp's and rclpy's
default for a publisher; a best-effort subscriber matches it too); ``odom`` is read best
effort, keep-last 1, which matches a driver's reliable publisher and its sensor-data one
alike.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Any

from swarmband.errors import InvalidInput

#: ROS 2's default: ``ROS_DOMAIN_ID`` unset.
DEFAULT_DOMAIN = 0
#: The highest domain id ROS 2 allows on Linux (docs.ros.org: "The ROS_DOMAIN_ID").
MAX_DOMAIN = 232
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def domain_id(env: dict[str, str] | None = None) -> int:
    """The DDS domain of ``ROS_DOMAIN_ID`` (``DEFAULT_DOMAIN`` when unset or empty).

    Raises:
        InvalidInput: a value that is not an integer in [0, 232], naming the variable.
    """
    raw = (os.environ if env is None else env).get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return DEFAULT_DOMAIN
    if not raw.isdigit() or int(raw) > MAX_DOMAIN:
        raise InvalidInput(f"ROS_DOMAIN_ID={raw!r} is not allowed: an integer from 0 to "
                           f"{MAX_DOMAIN}")  # fmt: skip
    return int(raw)


def namespace(ns: str) -> str:
    """A ROS 2 namespace, normalised to ``/a/b`` (``""`` for the root): names of letters,
    digits and underscores, not starting with a digit, separated by ``/``.

    Raises:
        InvalidInput: a name that is not so, naming ``--namespace``.
    """
    parts = [p for p in ns.strip().strip("/").split("/")]
    if parts == [""]:
        return ""
    for p in parts:
        if not _TOKEN.fullmatch(p):
            raise InvalidInput(
                f"--namespace {ns!r} is not allowed: ROS 2 names of letters, digits and "
                "underscores, not starting with a digit, separated by '/' (e.g. fleet or "
                "site_a/fleet)"
            )
    return "/" + "/".join(parts)


#: How robot k is named under the namespace by default: ``robot3``.
ROBOT_NAME = "robot{i}"


@dataclass(frozen=True)
class Names:
    """Where the robots' topics are: ``/<namespace>/<robot>/<topic>``, with ``{i}`` of
    ``robot`` the ROS robot number (``robot{i}``: ``/fleet/robot3/odom``; ``cf{i}``:
    ``/cf3/odom``)."""

    namespace: str = ""
    robot: str = ROBOT_NAME

    def topic(self, k: int, name: str) -> str:
        """The ROS 2 name of robot ``k``'s topic ``name``."""
        return f"{self.namespace}/{self.robot.format(i=k)}/{name}"


def names(ns: str = "", robot: str = ROBOT_NAME) -> Names:
    """Checked :class:`Names`: a namespace (:func:`namespace`) and a robot name with ``{i}``
    once (``robot{i}``, ``cf{i}``, ``team_a/r{i}``).

    Raises:
        InvalidInput: either is not so, naming ``--namespace`` or ``--robot-name``.
    """
    rest = robot.replace("{i}", "", 1)
    if robot.count("{i}") != 1 or "{" in rest or "}" in rest:
        raise InvalidInput(f"--robot-name {robot!r} is not allowed: a ROS 2 name with {{i}} "
                           "once for the robot's number, e.g. robot{i} or cf{i}")  # fmt: skip
    try:
        namespace(robot.replace("{i}", "0"))
    except InvalidInput:
        raise InvalidInput(f"--robot-name {robot!r} is not allowed: ROS 2 names of letters, "
                           "digits and underscores, separated by '/', with {i} once "
                           "(e.g. robot{i} or cf{i})") from None  # fmt: skip
    return Names(namespace(ns), robot.strip("/"))


def robot_topic(ns: str, robot: int, name: str) -> str:
    """The ROS 2 name of robot ``robot``'s topic ``name`` by the default naming:
    ``/ns/robot3/odom``."""
    return Names(ns).topic(robot, name)


def dds_topic(ros_name: str) -> str:
    """The DDS topic of a ROS 2 topic: ``rt/ns/robot3/odom`` for ``/ns/robot3/odom``."""
    return "rt" + ros_name


def command_qos() -> Any:
    """How ``cmd_vel`` is written: reliable, volatile, keep-last 10."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
               Policy.Durability.Volatile, Policy.History.KeepLast(10))  # fmt: skip


#: Seconds a stop waits for the robots' reliable readers to acknowledge it before the process
#: goes on (and ends): written and gone at once, a stop could die with its participant.
STOP_ACK_S = 0.5


def acknowledged(writer: Any, seconds: float = STOP_ACK_S) -> bool:
    """Whether every reliable reader matched to ``writer`` acknowledged all it wrote within
    ``seconds``."""
    from cyclonedds.util import duration

    return bool(writer.wait_for_acks(duration(seconds=seconds)))


def odometry_qos() -> Any:
    """How ``odom`` is read: best effort, keep-last 1 (the latest pose only)."""
    from cyclonedds.core import Policy, Qos

    return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
               Policy.History.KeepLast(1))  # fmt: skip


def participant(domain: int | None = None) -> Any:
    """A DDS participant on ``domain`` (default: :func:`domain_id`)."""
    try:
        from cyclonedds.domain import DomainParticipant
    except ImportError:
        raise InvalidInput(
            "swarmband ros2 needs Cyclone DDS: pip install 'swarmband[ros2]'"
        ) from None
    return DomainParticipant(domain_id() if domain is None else domain)
