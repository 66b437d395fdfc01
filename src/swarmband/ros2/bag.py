"""``swarmband export RUN --rosbag2``: a run folder as a rosbag2 (MCAP storage) of standard
ROS 2 messages, which ``ros2 bag play`` and Foxglove open: rosbags' writer (no ROS
installation) with its message definitions, the messages built and serialised by
:mod:`swarmband.ros2.messages` (the bytes a ROS 2 node sends).

Topics: ``/<ns>/robot<i>/odom`` (robot i's name as ``--robot-name`` gives it;
``nav_msgs/msg/Odometry``: each active robot's pose in the
``odom`` frame, its speed forward in the body frame, at every recorded step) and
``/<ns>/formation/center`` (``geometry_msgs/msg/PoseStamped``: the formation's centre and
its orientation phi). Stamps are the run's scenario time (0 at its start), or the wall
clock of its start where the run folder records one (``meta.epoch``).
"""

from __future__ import annotations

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

    from swarmband.ros2.messages import odometry, pose_stamped

    where = names if names is not None else Names()
    ts = _types()  # the message definitions the bag records; the bytes are messages.py's
    odom_t, pose_t = "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"
    epoch = float(traj.meta.get("epoch", 0.0) or 0.0)
    counts: dict[str, int] = {}
    with Writer(path, version=VERSION, storage_plugin=StoragePlugin.MCAP) as w:
        conns = [w.add_connection(where.topic(i, "odom"), odom_t, typestore=ts)
                 for i in range(traj.n_robots)]  # fmt: skip
        centre = None
        if "xc" in traj.formation and "yc" in traj.formation:
            topic = f"{where.namespace}/formation/center"
            centre = w.add_connection(topic, pose_t, typestore=ts)
        for k, t in enumerate(traj.t):
            s = epoch + float(t)
            ns_time = round(s * 1e9)
            for i, c in enumerate(conns):
                if not traj.active[k, i]:
                    continue
                x, y = (float(v) for v in traj.pos[k, i])
                msg = odometry(s, x, y, float(traj.heading[k, i]), float(traj.speed[k, i]))
                w.write(c, ns_time, msg.serialize())
                counts[c.topic] = counts.get(c.topic, 0) + 1
            if centre is not None:
                f = traj.formation
                phi = float(f["phi"][k]) if "phi" in f else 0.0
                here = pose_stamped(s, float(f["xc"][k]), float(f["yc"][k]), phi)
                w.write(centre, ns_time, here.serialize())
                counts[centre.topic] = counts.get(centre.topic, 0) + 1
    return counts
