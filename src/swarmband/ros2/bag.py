"""``swarmband export RUN --rosbag2``: a run folder as a rosbag2 (MCAP storage) of standard
ROS 2 messages, written with rosbags (no ROS installation), which ``ros2 bag play`` and
Foxglove open.

Topics: ``/<ns>/robot<i>/odom`` (robot i's name as ``--robot-name`` gives it;
``nav_msgs/msg/Odometry``: each active robot's pose in the
``odom`` frame, its speed forward in the body frame, at every recorded step) and
``/<ns>/formation/center`` (``geometry_msgs/msg/PoseStamped``: the formation's centre and
its orientation phi). Stamps are the run's scenario time (0 at its start), or the wall
clock of its start where the run folder records one (``meta.epoch``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from swarmband.errors import InvalidInput
from swarmband.ros2.dds import Names

if TYPE_CHECKING:
    from swarmband.sim import Trajectory

#: The message definitions written into the bag (ROS 2 Jazzy's; the types are the same since
#: Foxy).
STORE = "ROS2_JAZZY"
#: rosbag2's metadata version (Jazzy's).
VERSION: Literal[8] = 8


def _types() -> Any:
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InvalidInput(
            "export --rosbag2 needs rosbags: pip install 'swarmband[ros2]'"
        ) from None
    return get_typestore(getattr(Stores, STORE))


def write_rosbag2(path: Path, traj: Trajectory, names: Names | None = None) -> dict[str, int]:
    """Write ``traj`` as a rosbag2 folder at ``path`` (which must not exist), the robots'
    topics named by ``names`` (default ``/robot{i}/odom``).

    Returns:
        The messages written per topic.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    where = names if names is not None else Names()
    ts = _types()
    T = ts.types
    odom_t, pose_t = "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"
    epoch = float(traj.meta.get("epoch", 0.0) or 0.0)
    counts: dict[str, int] = {}

    def stamp(t: float) -> Any:
        s = epoch + t
        sec = math.floor(s)
        return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=min(round((s - sec) * 1e9),
                                                                     999_999_999))  # fmt: skip

    def header(t: float) -> Any:
        return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="odom")

    def pose(x: float, y: float, yaw: float) -> Any:
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                          w=math.cos(yaw / 2)),
        )  # fmt: skip

    import numpy as np

    zero = np.zeros(36)
    vec = T["geometry_msgs/msg/Vector3"]
    with Writer(path, version=VERSION, storage_plugin=StoragePlugin.MCAP) as w:
        conns = [w.add_connection(where.topic(i, "odom"), odom_t, typestore=ts)
                 for i in range(traj.n_robots)]  # fmt: skip
        centre = None
        if "xc" in traj.formation and "yc" in traj.formation:
            topic = f"{where.namespace}/formation/center"
            centre = w.add_connection(topic, pose_t, typestore=ts)
        for k, t in enumerate(traj.t):
            t = float(t)
            ns_time = round((epoch + t) * 1e9)
            for i, c in enumerate(conns):
                if not traj.active[k, i]:
                    continue
                x, y = (float(v) for v in traj.pos[k, i])
                msg = T[odom_t](
                    header=header(t), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=pose(x, y, float(traj.heading[k, i])), covariance=zero),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=vec(x=float(traj.speed[k, i]), y=0.0, z=0.0),
                            angular=vec(x=0.0, y=0.0, z=0.0)),
                        covariance=zero),
                )  # fmt: skip
                w.write(c, ns_time, ts.serialize_cdr(msg, odom_t))
                counts[c.topic] = counts.get(c.topic, 0) + 1
            if centre is not None:
                f = traj.formation
                phi = float(f["phi"][k]) if "phi" in f else 0.0
                msg = T[pose_t](header=header(t), pose=pose(float(f["xc"][k]), float(f["yc"][k]),
                                                           phi))  # fmt: skip
                w.write(centre, ns_time, ts.serialize_cdr(msg, pose_t))
                counts[centre.topic] = counts.get(centre.topic, 0) + 1
    return counts
