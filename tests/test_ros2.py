"""ROS 2 over DDS: ``swarmband ros2``, ``ros2-sim`` and ``export --rosbag2``.

The message bytes against rosbags' CDR serialisation (an independent implementation of
ROS 2's types); the conversions between a field vector and ``cmd_vel`` against the vehicle
models; then real DDS on loopback: an independent fleet (``tests/ros2_fleet.py``, written on
Cyclone DDS alone) driven into formation by ``swarmband ros2``, and its safety stops (a zero
Twist at the end, on SIGTERM, for a robot whose odom stops and for one whose agent dies;
robots without odom refused before anything starts). Every DDS participant is on 127.0.0.1
(``CYCLONEDDS_URI``), in a namespace of its own; every wait is bounded; no process is left.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from cli_output import one_line
from interrupt import interrupt_when
from swarmband.cli import app
from swarmband.dynamics import holonomic, unicycle
from swarmband.errors import InvalidInput
from swarmband.ros2 import dds, messages
from swarmband.ros2.drive import command_velocity, move, to_body, to_world
from swarmband.workflow import prepare
from test_sweep import _assert_gone

pytest.importorskip("cyclonedds")
rosbags_typesys = pytest.importorskip("rosbags.typesys")

FLEET = str(Path(__file__).parent / "ros2_fleet.py")
LOOPBACK = ("<CycloneDDS><Domain><General><Interfaces><NetworkInterface name='lo'/>"
            "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><Peers>"
            "<Peer address='127.0.0.1'/></Peers><ParticipantIndex>auto</ParticipantIndex>"
            "<MaxAutoParticipantIndex>120</MaxAutoParticipantIndex></Discovery></Domain>"
            "</CycloneDDS>")  # fmt: skip
runner = CliRunner()
finite = st.floats(-1e6, 1e6, allow_nan=False)


def _store(name: str) -> Any:
    return rosbags_typesys.get_typestore(getattr(rosbags_typesys.Stores, name))


# -- the messages --------------------------------------------------------------------------------


@given(finite, finite, finite)
def test_a_twist_is_the_bytes_of_ros_2s_twist(fx: float, fy: float, wz: float) -> None:
    mine = messages.twist(fx, fy, wz).serialize()
    for store in ("ROS2_HUMBLE", "ROS2_JAZZY"):
        ts = _store(store)
        T = ts.types
        v = T["geometry_msgs/msg/Vector3"]
        theirs = ts.serialize_cdr(T["geometry_msgs/msg/Twist"](v(fx, fy, 0.0), v(0.0, 0.0, wz)),
                                  "geometry_msgs/msg/Twist")  # fmt: skip
        assert mine == bytes(theirs)


@given(st.floats(0, messages.MAX_STAMP - 1), finite, finite, st.floats(-10, 10), finite, finite)
def test_an_odometry_is_the_bytes_of_ros_2s_and_reads_back(
    t: float, x: float, y: float, yaw: float, fwd: float, turn: float
) -> None:
    o = messages.odometry(t, x, y, yaw, fwd, 0.0, turn)
    raw = o.serialize()
    ts = _store("ROS2_JAZZY")
    m = ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
    assert bytes(ts.serialize_cdr(m, "nav_msgs/msg/Odometry")) == raw
    assert (m.header.frame_id, m.child_frame_id) == ("odom", "base_link")
    assert (m.pose.pose.position.x, m.pose.pose.position.y) == (x, y)
    assert m.twist.twist.linear.x == fwd and m.twist.twist.angular.z == turn
    assert abs(messages.seconds(o.header.stamp) - t) <= 1e-9 * max(1.0, t) + 1e-9
    back = messages.yaw_of(o.pose.pose.orientation)
    assert abs(math.remainder(back - yaw, 2 * math.pi)) < 1e-9


# -- field vector <-> cmd_vel --------------------------------------------------------------------


@given(st.floats(-math.pi, math.pi), st.floats(-3, 3), st.floats(-3, 3))
def test_body_and_world_frames_are_inverse_rotations(yaw: float, vx: float, vy: float) -> None:
    f, left = to_body(vx, vy, yaw)
    assert np.allclose(to_world(f, left, yaw), (vx, vy), atol=1e-12)
    assert math.isclose(math.hypot(f, left), math.hypot(vx, vy), abs_tol=1e-12)


@given(st.floats(-math.pi, math.pi), st.floats(-2, 2), st.floats(-2, 2))
def test_cmd_vel_is_what_the_vehicle_model_commands(yaw: float, ux: float, uy: float) -> None:
    state, u = np.array([1.0, -2.0, yaw, 0.4]), np.array([ux, uy])
    hol = prepare("tuned-circle").spec.swarm.fleet
    f, left, turn = command_velocity("holonomic", hol.robot_params(0), state, u, 0.05)
    want = holonomic.command(state[None], u[None], hol.robot_params(0))[0]  # type: ignore[arg-type]
    assert np.allclose(to_world(f, left, yaw), want, atol=1e-12) and turn == 0.0
    uni = prepare("even-circle").spec.swarm.fleet
    f, left, turn = command_velocity("unicycle", uni.robot_params(0), state, u, 0.05)
    want = unicycle.command(state[None], u[None], uni.robot_params(0))[0]  # type: ignore[arg-type]
    assert (f, left, turn) == (want[0], 0.0, want[1])


def test_a_holonomic_robot_sent_its_cmd_vel_moves_as_the_model_steps() -> None:
    fleet = prepare("tuned-circle").spec.swarm.fleet
    p = fleet.robot_params(0)
    state, u = np.array([3.0, 4.0, 0.7, 0.0]), np.array([0.3, -0.8])
    moved = move("holonomic", p, state, command_velocity("holonomic", p, state, u, 0.1), 0.1)
    stepped = holonomic.step(state[None], u[None], 0.1, p)[0]  # type: ignore[arg-type]
    assert np.allclose(moved[:2], stepped[:2], atol=1e-12)


def test_a_ros_namespace_and_domain_are_checked() -> None:
    assert dds.namespace("/a/b/") == "/a/b" and dds.namespace("") == ""
    assert dds.dds_topic(dds.robot_topic("/fleet", 3, "odom")) == "rt/fleet/robot3/odom"
    for bad in ("9a", "a//b", "a-b"):
        with pytest.raises(InvalidInput, match="--namespace"):
            dds.namespace(bad)
    assert dds.names("fleet", "cf{i}").topic(3, "cmd_vel") == "/fleet/cf3/cmd_vel"
    assert dds.names("", "team_a/r{i}").topic(0, "odom") == "/team_a/r0/odom"
    for bad in ("robot", "r{i}{i}", "r{j}", "9{i}", "r-{i}"):
        with pytest.raises(InvalidInput, match="--robot-name"):
            dds.names("", bad)
    assert dds.domain_id({}) == 0 and dds.domain_id({"ROS_DOMAIN_ID": "42"}) == 42
    for bad in ("x", "233", "-1"):
        with pytest.raises(InvalidInput, match="ROS_DOMAIN_ID"):
            dds.domain_id({"ROS_DOMAIN_ID": bad})


# -- rosbag2 ---------------------------------------------------------------------------------------


def test_a_run_exports_as_a_rosbag2_that_rosbags_reads(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    from swarmband.io import read_run

    run = tmp_path / "run"
    res = runner.invoke(app, ["run", "tuned-circle", "--out", str(run), "--set",
                              "sim.duration=2", "--no-figures"])  # fmt: skip
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["export", str(run), "--rosbag2", "--namespace", "fleet",
                              "--robot-name", "cf{i}"])  # fmt: skip
    assert res.exit_code == 0, res.output
    bag = run / "rosbag2"
    traj = read_run(run)
    ts = _store("ROS2_JAZZY")
    seen: dict[str, list[Any]] = {}
    with Reader(bag) as r:
        for conn, stamp_ns, raw in r.messages():
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            seen.setdefault(conn.topic, []).append((stamp_ns, msg))
    assert set(seen) == {f"/fleet/cf{i}/odom" for i in range(10)} | {"/fleet/formation/center"}
    for i in range(10):
        got = seen[f"/fleet/cf{i}/odom"]
        assert len(got) == traj.n_steps
        xy = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in got])
        assert np.array_equal(xy, traj.pos[:, i])
        assert [s for s, _ in got] == [round(t * 1e9) for t in traj.t]
    res = runner.invoke(app, ["export", str(run), "--rosbag2"])
    assert res.exit_code == 2 and "exists already; pass --force" in one_line(res.stderr)


# -- on DDS, loopback ----------------------------------------------------------------------------


def _env(tmp_path: Path) -> dict[str, str]:
    cfg = tmp_path / "cyclonedds.xml"
    cfg.write_text(LOOPBACK, encoding="utf-8")
    return {**os.environ, "CYCLONEDDS_URI": cfg.as_uri(), "MPLBACKEND": "Agg",
            "ROS_DOMAIN_ID": str(random.SystemRandom().randint(1, 232))}  # fmt: skip


def _fleet(env: dict[str, str], ns: str, n: int, stats: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, FLEET, "--namespace", ns, "--robots", str(n),
                             "--stats", str(stats), "--duration", "150", *extra],
                            env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)  # fmt: skip


def _end_fleet(proc: subprocess.Popen[str], stats: Path) -> dict[str, Any]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    data: dict[str, Any] = json.loads(stats.read_text())
    return data


def _ros2(env: dict[str, str], ns: str, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "swarmband", "ros2", "tuned-circle", "--out", str(out),
            "--namespace", ns, "--no-figures", *extra]  # fmt: skip


def test_an_independent_dds_fleet_is_driven_into_formation_and_stopped_at_the_end(
    tmp_path: Path,
) -> None:
    env, ns, stats = _env(tmp_path), f"/t{os.getpid()}a", tmp_path / "fleet.json"
    out = tmp_path / "run"
    fleet = _fleet(env, ns, 6, stats)
    try:
        res = subprocess.run(_ros2(env, ns, out, "--robots", "0-5", "--set", "sim.duration=25"),
                             env=env, text=True, capture_output=True, timeout=240)  # fmt: skip
    finally:
        heard = _end_fleet(fleet, stats)
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["band_fraction_final"] >= 5 / 6 and m["collisions"] == 0, m
    runtime = json.loads((out / "runtime.json").read_text())  # every agent heard every other
    assert all(a["heard_all_at"] is not None for a in runtime["agents"].values()), runtime
    from swarmband.io import read_run

    traj = read_run(out)  # the poses as heard: where the fleet's robots were, not the scenario's
    assert np.allclose(traj.pos[0], heard["start"], atol=2.0)
    end = np.array(heard["end"])
    r = np.hypot(end[:, 0], end[:, 1])
    assert np.count_nonzero((r >= 10.0) & (r <= 14.0)) >= 5, r  # on the band of R* = 12 m
    gaps = np.hypot(*(end[:, None, :] - end[None, :, :]).transpose(2, 0, 1))
    assert gaps[np.triu_indices(6, 1)].min() > 2.0, gaps  # apart: each one repels the others
    for i, h in enumerate(heard["robots"]):
        assert h["commands"] > 100, (i, h)
        assert h["last"] == [0.0, 0.0, 0.0], (i, h)  # stopped at the end


def test_a_robot_without_odom_is_named_before_anything_starts(tmp_path: Path) -> None:
    env, ns, stats = _env(tmp_path), f"/t{os.getpid()}b", tmp_path / "fleet.json"
    fleet = _fleet(env, ns, 2, stats, "--name", "cf{i}")  # cf0 and cf1, not cf2
    try:
        res = subprocess.run(_ros2(env, ns, tmp_path / "run", "--robots", "0-2", "--wait", "3",
                                   "--robot-name", "cf{i}"),
                             env=env, text=True, capture_output=True, timeout=120)  # fmt: skip
    finally:
        _end_fleet(fleet, stats)
    assert res.returncode == 2, res.stderr
    waiting, error = res.stderr.strip().splitlines()  # what it waits for, then why it stopped
    assert waiting.startswith(f"swarmband: waiting up to 3 s for the odom of 3 robots ({ns}/")
    line = one_line(error)
    assert f"no odom from robot 2 within 3 s ({ns}/cf2/odom)" in line, line
    assert not (tmp_path / "run").exists()


def test_stale_odom_a_dead_agent_and_sigterm_each_stop_the_robots(tmp_path: Path) -> None:
    from swarmband.scenarios import builtin_text

    env, ns, stats = _env(tmp_path), f"/t{os.getpid()}c", tmp_path / "fleet.json"
    out = tmp_path / "run"
    scenario = tmp_path / "fails.toml"  # robot 2 fails 4 s in: its agent is SIGKILLed
    scenario.write_text(builtin_text("tuned-circle") + "\n[[events]]\ntime = 4.0\n"
                        'kind = "fail"\nrobots = [2]\n', encoding="utf-8")  # fmt: skip
    fleet = _fleet(env, ns, 5, stats, "--mute", "0@100")  # robot 0's odom stops 5 s in
    cmd = [sys.executable, "-m", "swarmband", "ros2", str(scenario), "--out", str(out),
           "--namespace", ns, "--no-figures", "--robots", "0-4", "--set", "sim.duration=90",
           "--odom-timeout", "0.5"]  # fmt: skip
    def ready() -> bool:  # robot 0 muted for 3 s, robot 2 sent its stop
        try:
            s = json.loads(stats.read_text())
        except (OSError, ValueError):
            return False
        return (s["muted_t"] is not None and s["t"] - s["muted_t"] >= 3.0
                and s["robots"][2]["first_zero_t"] is not None)  # fmt: skip

    try:
        code, stderr, seen = interrupt_when(cmd, ready, env, timeout=150, sig=signal.SIGTERM)
    finally:
        heard = _end_fleet(fleet, stats)
    assert code == 143, stderr
    runtime = json.loads((out / "runtime.json").read_text())
    assert list(runtime["killed"]) == ["2"], runtime["killed"]
    robots = heard["robots"]
    for i, h in enumerate(robots):
        assert h["last"] == [0.0, 0.0, 0.0], (i, h)  # SIGTERM: every robot stopped
    mute = robots[0]  # stale odom: zeros instead of commands, none moving it after 0.5 s
    assert mute["zeros_after_mute"] >= 1, mute
    assert all(t < heard["muted_t"] + 1.5 for t in mute["nonzero_after_mute"]), mute
    dead = robots[2]  # its agent SIGKILLed: the launcher sent its stop, nothing moved it after
    assert dead["last_nonzero_t"] < dead["first_zero_t"] + 0.5, dead
    assert len(seen) >= 5, "the agents were seen running"
    _assert_gone(seen, timeout=60.0)
