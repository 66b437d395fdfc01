"""An independent ROS 2 fleet for the tests: point robots behind ``/<ns>/robot<i>/cmd_vel``
and ``/<ns>/robot<i>/odom``, written directly on Cyclone DDS, with the message types typed
in here from ROS 2's .msg files (nothing of swarmband's code), as a robot's driver would be.

    python tests/ros2_fleet.py --namespace NS --robots 6 --stats FILE [--mute 0@100]
                               [--duration 60] [--seed 0]

Each robot starts at a random point of [-30, 30]^2 m heading along +x, moves at its latest
cmd_vel (body frame, held), and publishes its odom (frame ``odom``) at 20 Hz; the robot
``--mute ROBOT@COUNT`` stops publishing its odom once it has had COUNT commands. It runs
until SIGINT, SIGTERM or ``--duration`` seconds, and writes what it heard per robot to FILE
(JSON, replaced whole every half second and at the end).
"""

import argparse
import json
import math
import os
import random
import signal
import time
from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


@dataclass
class Stamp(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Hdr(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Stamp = field(default_factory=Stamp)
    frame_id: str = ""


@dataclass
class V3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class P3(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quat(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class PoseMsg(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: P3 = field(default_factory=P3)
    orientation: Quat = field(default_factory=Quat)


@dataclass
class PoseCov(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: PoseMsg = field(default_factory=PoseMsg)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class TwistMsg(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: V3 = field(default_factory=V3)
    angular: V3 = field(default_factory=V3)


@dataclass
class TwistCov(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: TwistMsg = field(default_factory=TwistMsg)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odom(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Hdr = field(default_factory=Hdr)
    child_frame_id: str = ""
    pose: PoseCov = field(default_factory=PoseCov)
    twist: TwistCov = field(default_factory=TwistCov)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--namespace", default="")
    ap.add_argument("--name", default="robot{i}")
    ap.add_argument("--robots", type=int, default=6)
    ap.add_argument("--stats", required=True)
    ap.add_argument("--mute", default="")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    mute_robot, mute_after = (-1, math.inf)
    if a.mute:
        r, c = a.mute.split("@")
        mute_robot, mute_after = int(r), int(c)
    muted_t = None
    rng = random.Random(a.seed)
    pos = [[rng.uniform(-30, 30), rng.uniform(-30, 30)] for _ in range(a.robots)]
    start = [list(p) for p in pos]
    # The domain of ROS_DOMAIN_ID, as ROS 2's rmw passes it (Cyclone DDS itself reads only
    # CYCLONEDDS_URI, and defaults to domain 0).
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID") or 0))
    rel = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(10))
    ns = a.namespace
    robot = [a.name.format(i=i) for i in range(a.robots)]
    readers = [DataReader(dp, Topic(dp, f"rt{ns}/{robot[i]}/cmd_vel", TwistMsg), qos=rel)
               for i in range(a.robots)]
    writers = [DataWriter(dp, Topic(dp, f"rt{ns}/{robot[i]}/odom", Odom), qos=rel)
               for i in range(a.robots)]
    cmd = [(0.0, 0.0)] * a.robots
    heard = [{"commands": 0, "zeros": 0, "last": None, "last_nonzero_t": None,
              "first_zero_t": None, "zeros_after_mute": 0, "nonzero_after_mute": []}
             for _ in range(a.robots)]
    t0 = time.monotonic()
    dt = 0.05
    written = -1.0

    def write(t: float) -> None:
        out = {"start": start, "end": pos, "robots": heard, "t": t, "muted_t": muted_t}
        tmp = a.stats + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(out, f)
        os.replace(tmp, a.stats)

    def hear(t: float, mute_at: float) -> None:
        for i, r in enumerate(readers):
            for s in r.take(N=32):
                info = getattr(s, "sample_info", None)
                if info is not None and not info.valid_data:
                    continue
                h = heard[i]
                v = (s.linear.x, s.linear.y, s.angular.z)
                h["commands"] += 1
                h["last"] = v
                if v == (0.0, 0.0, 0.0):
                    h["zeros"] += 1
                    if h["first_zero_t"] is None:
                        h["first_zero_t"] = t
                    if i == mute_robot and t >= mute_at:
                        h["zeros_after_mute"] += 1
                else:
                    h["last_nonzero_t"] = t
                    if i == mute_robot and t >= mute_at:
                        h["nonzero_after_mute"].append(t)
                cmd[i] = (s.linear.x, s.linear.y)

    while not stop and time.monotonic() - t0 < a.duration:
        t = time.monotonic() - t0
        if muted_t is None and mute_robot >= 0 and heard[mute_robot]["commands"] >= mute_after:
            muted_t = t
        mute_at = math.inf if muted_t is None else muted_t
        hear(t, mute_at)
        wall = time.time()
        for i, w in enumerate(writers):
            pos[i][0] += cmd[i][0] * dt  # heading +x: the body frame is the world's
            pos[i][1] += cmd[i][1] * dt
            if i == mute_robot and t >= mute_at:
                continue
            sec = math.floor(wall)
            w.write(Odom(Hdr(Stamp(sec, int((wall - sec) * 1e9)), "odom"), "base_link",
                         PoseCov(PoseMsg(P3(pos[i][0], pos[i][1], 0.0))),
                         TwistCov(TwistMsg(V3(math.hypot(*cmd[i]), 0.0, 0.0)))))
        if t - written >= 0.5:
            write(t)
            written = t
        time.sleep(max(t0 + t + dt - time.monotonic(), 0.0))
    # what came in since the last pass (the last stops of a run that just ended), read
    # before the stats are written: a robot goes on listening to the end
    t = time.monotonic() - t0
    hear(t, math.inf if muted_t is None else muted_t)
    write(t)


if __name__ == "__main__":
    main()
