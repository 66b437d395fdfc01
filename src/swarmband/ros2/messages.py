"""The ROS 2 messages swarmband speaks, as DDS types: ``geometry_msgs/msg/Twist`` and
``nav_msgs/msg/Odometry`` (with the types inside them), written for Cyclone DDS's Python
binding under the names ROS 2 gives them on the wire (``pkg::msg::dds_::Type_``), so that
their CDR bytes are those of a ROS 2 node (tested against rosbags' serialisation).

Frames follow REP 103 and REP 105: ``odom`` the world-fixed frame of the pose, ``base_link``
the robot's body (x forward, y left, z up); a yaw is counter-clockwise from the frame's x.
"""

# No ``from __future__ import annotations`` here: Cyclone DDS reads these classes' field
# types at run time, and a string ``"str"`` is not found in this module.
import math
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, uint32

#: The pose's frame and the body's (REP 105), written into every Odometry swarmband sends.
ODOM_FRAME = "odom"
BODY_FRAME = "base_link"


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(  # type: ignore[type-arg,valid-type,assignment]
        default_factory=lambda: [0.0] * 36
    )


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(  # type: ignore[type-arg,valid-type,assignment]
        default_factory=lambda: [0.0] * 36
    )


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


#: The seconds a ``builtin_interfaces/Time`` holds (an int32: up to January 2038).
MAX_STAMP = 2**31 - 1


def stamp(t: float) -> Time:
    """A ``builtin_interfaces/Time`` of ``t`` seconds (Unix time).

    Raises:
        ValueError: ``t`` outside [0, :data:`MAX_STAMP`] seconds, or not finite.
    """
    if not 0.0 <= t < MAX_STAMP:
        raise ValueError(f"t = {t!r} s is not allowed: a ROS 2 time is 0 to {MAX_STAMP} s")
    sec = math.floor(t)
    return Time(sec, min(round((t - sec) * 1e9), 999_999_999))


def seconds(t: Time) -> float:
    """The seconds a ``builtin_interfaces/Time`` stands for."""
    return float(t.sec) + float(t.nanosec) * 1e-9


def yaw_quaternion(yaw: float) -> Quaternion:
    """The rotation by ``yaw`` (rad) about z."""
    return Quaternion(0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def yaw_of(q: Quaternion) -> float:
    """The yaw (rad, in (-pi, pi]) of a rotation: its heading in the plane (roll and pitch
    of a ground robot are ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def twist(linear_x: float = 0.0, linear_y: float = 0.0, angular_z: float = 0.0) -> Twist:
    """A planar ``Twist`` in the body frame: m/s forward and left, rad/s about z."""
    linear = Vector3(float(linear_x), float(linear_y), 0.0)
    return Twist(linear, Vector3(0.0, 0.0, float(angular_z)))


def odometry(
    t: float, x: float, y: float, yaw: float, forward: float = 0.0, left: float = 0.0,
    turn: float = 0.0, frame: str = ODOM_FRAME, child: str = BODY_FRAME,
) -> Odometry:  # fmt: skip
    """A planar ``Odometry``: the pose (m, rad) in ``frame``, the velocity (m/s forward and
    left, rad/s) in the body frame ``child``, as ROS 2 drivers publish them."""
    return Odometry(
        Header(stamp(t), frame), child,
        PoseWithCovariance(Pose(Point(float(x), float(y), 0.0), yaw_quaternion(yaw))),
        TwistWithCovariance(twist(forward, left, turn)),
    )  # fmt: skip


def pose_stamped(t: float, x: float, y: float, yaw: float, frame: str = ODOM_FRAME) -> PoseStamped:
    """A planar ``PoseStamped``: the pose (m, rad) in ``frame`` at ``t`` (Unix s)."""
    position = Point(float(x), float(y), 0.0)
    return PoseStamped(Header(stamp(t), frame), Pose(position, yaw_quaternion(yaw)))


#: The zero command: what a robot is sent to stop.
STOP = twist()
