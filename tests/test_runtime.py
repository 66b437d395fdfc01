"""The process runtime: the controller against the simulator, the injected faults, the simulated
vehicle, and whole swarms of processes on Zenoh (loopback only) with joins, failures, loss,
partitions, bad messages, ``swarmband swarm`` and Ctrl-C. The message layer (messages, auth,
inbox) is tested in test_runtime_messages.py."""

from __future__ import annotations

import importlib.util
import itertools
import json
import math
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import swarmband
from swarmband.errors import InvalidInput
from swarmband.io import read_run
from swarmband.runtime.adapter import Pose, SimulatedVehicle, VehicleAdapter, desired_velocity
from swarmband.runtime.agent import Agent, AgentConfig, Membership
from swarmband.runtime.attacker import bad_messages
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.center import center_state
from swarmband.runtime.controller import CenterFix, RobotController
from swarmband.runtime.faults import ATTACK_KINDS, Attack, Faults, Kill
from swarmband.runtime.inbox import Inbox
from swarmband.runtime.link import CENTER, Link, Partition
from swarmband.runtime.messages import RobotState, alive_key, encode, state_key
from swarmband.runtime.recorder import SwarmRecorder
from swarmband.sim import Engine
from swarmband.sim.backends import Heard, NumpyStep, Snapshot
from swarmband.workflow import prepare
from zenoh_fakes import FakeSession, Sample

needs_zenoh = pytest.mark.skipif(
    importlib.util.find_spec("zenoh") is None,
    reason="the process runtime needs eclipse-zenoh (pip install 'swarmband[runtime]')",
)
KEY = SwarmKey(b"r" * 32)
BUILTIN = Path(swarmband.__file__).parent / "scenarios" / "builtin"


# -- 1. the controller is the simulator's ---------------------------------------------------


def _perturbed_state(spec: Any, seed: int) -> np.ndarray:
    """The scenario's start state, moved a little, with some speed."""
    n = spec.swarm.n
    rng = np.random.default_rng(seed)
    state = Engine(spec).state.copy()
    state[:, :2] += rng.normal(0.0, 1.0, (n, 2))
    state[:, 2] += rng.normal(0.0, 0.3, n)
    state[:, 3] = rng.uniform(0.0, 1.0, n)
    return state


def _simulator_commands(spec: Any, state: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's command of one engine step with exact, perfect links (as Engine.run
    builds its Snapshot), and the centre velocity fed forward."""
    n = spec.swarm.n
    eng = Engine(spec)
    active = np.ones(n, dtype=bool)
    fixes = state[:, :2].copy()
    tg = eng.targets(t, fixes, active, np.full(n, n, dtype=np.int64), None)
    perp = 1.0 if spec.plan.perp_on(t) else 0.0
    snap = Snapshot(
        t=t, fixes=fixes, active=active, targets=tg, perp=perp, obstacles=None,
        heard=Heard(positions=fixes, fresh=active),
    )  # fmt: skip
    u = NumpyStep(spec).commands(snap, state)
    cv = np.broadcast_to(np.asarray(tg.center_velocity, dtype=np.float64).reshape(-1, 2), (n, 2))
    return u, cv


@pytest.mark.parametrize(
    ("name", "t"),
    [("paper-circle", 3.0), ("paper-circle", 25.0), ("even-circle", 4.0),
     ("paper-influx", 10.0), ("even-influx", 10.0), ("surfaces-pair", 30.0),
     ("even-surfaces", 5.0), ("field-line", 30.0)],
)  # fmt: skip
def test_controller_agrees_with_the_simulator(name: str, t: float) -> None:
    spec = prepare(name).spec
    ff = spec.feedforward  # paper-influx and field-line run (28) alone, without the term
    n = spec.swarm.n
    state = _perturbed_state(spec, seed=len(name))
    u_sim, cv = _simulator_commands(spec, state, t)
    gain = np.broadcast_to(spec.swarm.gain, (n,))
    path = spec.center
    p = path.position(t)
    v = path.velocity(t) if path.t.shape[0] > 1 else (0.0, 0.0)
    exact = CenterFix(float(p[0]), float(p[1]), float(path.heading(t)), float(v[0]), float(v[1]))
    for i in range(n):
        ctl = RobotController(spec, i)
        heard = {j: (state[j, 0], state[j, 1], state[j, 2]) for j in range(n) if j != i}
        want = u_sim[i] + (cv[i] / gain[i] if ff else 0.0)
        for center in (None, exact):
            d = ctl.decide(t, state[i], heard, center)
            assert d.n_known == n
            assert np.allclose(d.u, want, rtol=1e-9, atol=1e-12), (name, i, d.u, want)
    if name == "even-influx":  # a moving centre: the feedforward term is really there
        assert np.linalg.norm(cv[0]) > 0.1


def test_controller_steers_to_the_centre_it_heard() -> None:
    spec = prepare("paper-circle").spec
    ctl = RobotController(spec, 0)
    own = ctl.start_pose()
    here = ctl.decide(1.0, own, {}, CenterFix(0.0, 0.0, 0.0))
    away = ctl.decide(1.0, own, {}, CenterFix(500.0, 0.0, 0.0))
    assert not np.allclose(here.u, away.u)
    assert away.u[0] > 0.5  # far from a centre 500 m east: it heads east
    assert np.allclose(here.u, ctl.decide(1.0, own, {}, None).u)  # the path's centre is (0, 0)


@pytest.mark.parametrize("name", ["paper-influx", "even-influx"])
def test_fewer_members_known_choose_the_smaller_formation(name: str) -> None:
    spec = prepare(name).spec
    ctl = RobotController(spec, 2)
    state = _perturbed_state(spec, seed=5)
    everyone = {j: tuple(state[j, :3]) for j in range(10) if j != 2}
    founders = {j: tuple(state[j, :3]) for j in range(5) if j != 2}
    d10 = ctl.decide(20.0, state[2], everyone, None)
    d5 = ctl.decide(20.0, state[2], founders, None)
    d1 = ctl.decide(20.0, state[2], {}, None)
    assert (d10.n_known, d10.R_star) == (10, 24.0)  # Table III after the influx
    assert (d5.n_known, d5.R_star) == (5, 12.0)  # before it
    assert (d1.n_known, d1.R_star) == (1, 12.0)
    assert not np.allclose(d10.u, d5.u)
    # Ids outside the swarm and the robot itself are not members.
    d = ctl.decide(20.0, state[2], {**founders, 2: (0.0, 0.0, 0.0), 99: (1.0, 1.0, 0.0)}, None)
    assert d.n_known == 5


def test_controller_refuses_what_it_cannot_run() -> None:
    spec = prepare("paper-circle").spec
    with pytest.raises(InvalidInput, match="robot = 10"):
        RobotController(spec, 10)
    with pytest.raises(InvalidInput, match="convoy"):
        RobotController(prepare("paper-convoy").spec, 0)
    ctl = RobotController(spec, 3)
    assert np.allclose(ctl.start_pose()[:2], spec.swarm.init_pos[3])
    assert ctl.join_time() == 0.0 and ctl.fail_time() == math.inf
    influx = prepare("paper-influx").spec
    assert RobotController(influx, 7).join_time() == 60.0
    assert RobotController(influx, 7).fail_time() == 160.0


def test_center_state_follows_the_path() -> None:
    spec = prepare("paper-influx").spec  # waypoints from (0, 0) east at 0.5 m/s
    msg = center_state(spec, 10.0, seq=4)
    assert msg.seq == 4
    assert (msg.x, msg.y, msg.vx, msg.vy, msg.phi) == pytest.approx((5.0, 0.0, 0.5, 0.0, 0.0))


# -- 2. radio faults and their texts -----------------------------------------------------


def _drain(link: Link, t: float) -> list[bytes]:
    return [p for p, _ in link.deliver(t)]


def test_link_loss_rate_is_binomial() -> None:
    n, loss = 20_000, 0.2
    link = Link(0, loss=loss, rng=np.random.default_rng(7))
    for k in range(n):
        link.offer(0.0, 1, k.to_bytes(4, "big"), "k")
    got = _drain(link, 0.0)
    sd = math.sqrt(n * loss * (1 - loss))
    assert abs(link.dropped - n * loss) < 5 * sd
    assert len(got) + link.dropped == n
    assert got == sorted(got)  # in order of arrival
    lossless = Link(0, rng=np.random.default_rng(7))
    for k in range(100):
        lossless.offer(0.0, 1, bytes([k]), "k")
    assert len(_drain(lossless, 0.0)) == 100 and lossless.dropped == 0


def test_link_latency_holds_messages_until_due() -> None:
    link = Link(0, latency=0.5)
    link.offer(1.0, 1, b"a", "ka")
    link.offer(1.2, 2, b"b", "kb")
    assert link.deliver(1.0) == []
    assert link.deliver(1.49) == []
    assert link.deliver(1.5) == [(b"a", "ka")]
    assert link.deliver(1.6) == []
    assert link.deliver(10.0) == [(b"b", "kb")]
    assert link.deliver(20.0) == [] and link.dropped == 0


def test_partition_cuts_both_ways_only_inside_its_window() -> None:
    p = Partition(frozenset({0, 1, 2}), 10.0, 20.0)
    for t in (9.99, 20.0, 25.0):
        assert not p.splits(0, 5, t) and not p.splits(5, 0, t)
    for t in (10.0, 15.0, 19.99):
        assert p.splits(0, 5, t) and p.splits(5, 0, t)
        assert p.splits(CENTER, 1, t) and p.splits(2, CENTER, t)  # the centre is outside
        assert not p.splits(0, 2, t) and not p.splits(2, 1, t)  # never within a side
        assert not p.splits(5, 9, t) and not p.splits(CENTER, 7, t)
    link = Link(1, partitions=(p,))
    link.offer(15.0, 5, b"cut", "k")
    link.offer(15.0, CENTER, b"cut", "k")
    link.offer(15.0, 2, b"same side", "k")
    link.offer(20.0, 5, b"after", "k")
    link.offer(9.0, 5, b"before", "k")
    assert _drain(link, 30.0) == [b"before", b"same side", b"after"]  # by time of arrival
    assert link.dropped == 2


@pytest.mark.parametrize("kw", [{"loss": 1.0}, {"loss": -0.1}, {"latency": -1.0},
                                {"latency": math.nan}, {"latency": math.inf}])  # fmt: skip
def test_link_arguments_validated(kw: dict[str, float]) -> None:
    with pytest.raises(InvalidInput):
        Link(0, **kw)


def test_fault_texts_parse() -> None:
    assert Kill.parse("30%@60") == Kill(0.3, 60.0)
    assert Kill.parse(" 100 % @ 2.5 ") == Kill(1.0, 2.5)
    assert Attack.parse("1000@20") == Attack(1000, 20.0)
    assert Attack.parse("1@0").spread == 5.0
    assert Partition.parse("0-4@30-50", 10) == Partition(frozenset(range(5)), 30.0, 50.0)
    assert Partition.parse("0,2,5@30-50", 10).group == frozenset({0, 2, 5})
    assert Partition.parse("1-2, 7@0-0.5", 10) == Partition(frozenset({1, 2, 7}), 0.0, 0.5)
    assert Faults(loss=0.0, latency=0.0) == Faults(loss=0.0, latency=0.0)


#: Each fault flag's parser (partitions of a 10-robot swarm).
PARSERS: dict[str, Any] = {
    "--kill": Kill.parse,
    "--attack": Attack.parse,
    "--partition": lambda s: Partition.parse(s, 10),
}


@pytest.mark.parametrize(
    ("flag", "text"),
    [("--kill", "130%@5"), ("--kill", "0%@5"), ("--kill", "30%"), ("--kill", "30@5"),
     ("--kill", "30%@-1"), ("--kill", ""), ("--attack", "0@5"), ("--attack", "x@5"),
     ("--attack", "10"), ("--attack", "-5@2"), ("--partition", "0-99@1-2"),
     ("--partition", "x@1-2"), ("--partition", "0-2@3-2"), ("--partition", "0-2@3-3"),
     ("--partition", "@1-2"), ("--partition", "0-2@1"), ("--partition", "10@1-2"),
     ("--partition", "4-2@1-2")],
)  # fmt: skip
def test_fault_texts_rejected_naming_the_flag(flag: str, text: str) -> None:
    parse = PARSERS[flag]
    with pytest.raises(InvalidInput) as e:
        parse(text)
    msg = str(e.value)
    assert msg.startswith(flag) and "\n" not in msg


@pytest.mark.parametrize(
    ("flag", "text"),
    [("--kill", "1.2.3%@5"), ("--attack", "5@1.2.3"), ("--partition", "0-2@1..2-3")],
)
def test_fault_texts_with_broken_numbers_rejected_naming_the_flag(flag: str, text: str) -> None:
    parse = PARSERS[flag]
    with pytest.raises(InvalidInput, match=f"^{flag}"):
        parse(text)


@pytest.mark.parametrize("kw", [{"loss": 1.0}, {"loss": -0.5}, {"loss": math.nan},
                                {"latency": -1.0}, {"latency": math.inf}])  # fmt: skip
def test_faults_validated_naming_the_flag(kw: dict[str, float]) -> None:
    with pytest.raises(InvalidInput) as e:
        Faults(**kw)
    assert str(e.value).startswith("--" + next(iter(kw)))


def test_membership_needs_a_token_and_a_recent_message() -> None:
    m = Membership(me=0, timeout=3.0)
    heard = {0: 10.0, 1: 9.5, 2: 6.0, 3: 10.0, 4: 7.0}
    assert m.alive(heard, 10.0) == set()  # no token at all
    for j in (0, 1, 2, 4):
        m.token(j, True)
    # 0 is itself, 2 unheard for 4 s, 3 has no token, 4 exactly at the timeout.
    assert m.alive(heard, 10.0) == {1, 4}
    assert m.alive(heard, 10.01) == {1}
    m.token(1, False)
    assert m.alive(heard, 10.0) == {4}
    m.token(3, True)
    assert m.alive(heard, 10.0) == {3, 4}
    assert m.alive({}, 10.0) == set()


def _state_msg(robot: int, seq: int, x: float = 1.0, swarm: str = "swarm") -> tuple[bytes, str]:
    msg = RobotState(robot, 1000 + robot, seq, time.time(), x, 2.0, 0.1, 0.5)
    return encode(msg, KEY), state_key(swarm, robot)


def test_agent_notices_a_cut_and_readmits_after_it() -> None:
    """An agent's membership over its link, step by step (no Zenoh): robot 0 is cut off from
    t = 2 s to 6 s; it takes the others for failed one timeout after it last heard them and
    counts them again as soon as it hears them after the cut."""
    spec = prepare("paper-circle").spec  # comms timeout 3 s
    cut = Partition(frozenset({0}), 2.0, 6.0)
    agent = Agent(spec, AgentConfig(robot=0, partitions=(cut,)), KEY)
    for j in (1, 2):
        agent._tokens.append((j, True))
    believed: dict[float, set[int]] = {}
    for k in range(21):
        t = 0.5 * k
        for j in (1, 2):
            payload, where = _state_msg(j, k + 1, x=float(j))
            agent._arrived.append((t, payload, where))
        agent._receive(t)
        believed[t] = set(agent._believed(t))
    assert all(believed[t] == {1, 2} for t in believed if t < 5.0)  # last heard at 1.5 s
    assert all(believed[t] == set() for t in believed if 5.0 <= t < 6.0)
    assert all(believed[t] == {1, 2} for t in believed if t >= 6.0)  # re-admitted
    assert agent.stats.failures_noticed == [(1, 5.0, "timeout"), (2, 5.0, "timeout")]
    assert agent.link.dropped == 2 * 8  # 2.0 .. 5.5 s, both robots
    assert agent._heard[2] == (2.0, 2.0, 0.1)
    # A withdrawn token ends membership at once, whatever was heard.
    agent._tokens.append((2, False))
    agent._receive(10.5)
    assert set(agent._believed(10.5)) == {1}
    assert agent.stats.failures_noticed[-1] == (2, 10.5, "liveliness lost")


# -- 3. the simulated vehicle --------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper-circle", "even-circle", "field-line"])
def test_simulated_vehicle_steps_as_the_fleet(name: str) -> None:
    spec = prepare(name).spec
    fleet, n, dt = spec.swarm.fleet, spec.swarm.n, spec.dt
    rng = np.random.default_rng(3)
    state = _perturbed_state(spec, seed=4)
    vehicles = [SimulatedVehicle(fleet, i, state[i]) for i in range(n)]
    assert all(isinstance(v, VehicleAdapter) for v in vehicles)
    for _ in range(5):
        u = rng.normal(0.0, 1.0, (n, 2))
        state = fleet.step(state, u, dt)
        for i, v in enumerate(vehicles):
            v.command(u[i], dt)
            assert np.allclose(v.state[0], state[i], rtol=1e-12, atol=1e-12), (name, i)
    v = vehicles[1]
    assert v.pose() == Pose(*(float(a) for a in state[1]))  # no GPS noise: exact
    v.command(np.ones(2), 0.0)  # no time, no move
    assert np.array_equal(v.state[0], state[1])
    v.stop()
    assert v.pose().speed == 0.0


def test_simulated_vehicle_arguments_validated() -> None:
    fleet = prepare("paper-circle").spec.swarm.fleet
    with pytest.raises(InvalidInput, match="robot = 10"):
        SimulatedVehicle(fleet, 10, np.zeros(4))
    with pytest.raises(InvalidInput, match="finite"):
        SimulatedVehicle(fleet, 0, np.array([0.0, math.nan, 0.0, 0.0]))


def test_gps_noise_has_the_configured_sigma() -> None:
    fleet = prepare("paper-circle").spec.swarm.fleet
    sigma, n = 0.7, 4000
    start = np.array([3.0, -4.0, 0.25, 1.5])
    v = SimulatedVehicle(fleet, 0, start, gps_sigma=sigma, rng=np.random.default_rng(11))
    poses = [v.pose() for _ in range(n)]
    err = np.array([(p.x - 3.0, p.y + 4.0) for p in poses])
    assert np.all(err.mean(axis=0) ** 2 < (5 * sigma / math.sqrt(n)) ** 2)
    ratio = err.std(axis=0, ddof=1) / sigma  # sd of the ratio: 1 / sqrt(2 n) = 0.011
    assert np.all(np.abs(ratio - 1.0) < 0.05), ratio
    assert abs(np.corrcoef(err.T)[0, 1]) < 0.1
    assert all(p.heading == 0.25 and p.speed == 1.5 for p in poses)  # noise on position only
    assert np.array_equal(v.state[0], start)  # the truth is not moved by the noise


def test_desired_velocity_is_limited_in_speed_not_direction() -> None:
    assert np.allclose(desired_velocity(np.array([0.3, 0.4]), 2.0, 5.0), [0.6, 0.8])
    v = desired_velocity(np.array([3.0, 4.0]), 2.0, 2.5)
    assert np.allclose(v, [1.5, 2.0]) and math.isclose(float(np.hypot(*v)), 2.5)
    assert np.allclose(desired_velocity(np.array([3.0, 4.0]), 1.0, 0.0), [3.0, 4.0])


# -- the bad messages an attacker sends are counted by kind --------------------------------


def test_every_bad_message_is_dropped_and_counted() -> None:
    inbox = Inbox(KEY, swarm="swarm", max_robots=10)
    genuine = [_state_msg(j, s) for j in range(3) for s in (1, 2)]
    assert all(inbox.accept(p, k) is not None for p, k in genuine)
    rng = np.random.default_rng(2)
    counts = {}
    for kind in ATTACK_KINDS:
        before = dict(inbox.report())
        msgs = bad_messages(kind, 60, "swarm", 10, KEY, genuine, rng)
        assert len(msgs) == 60
        assert all(inbox.accept(p, k) is None for p, k in msgs)
        after = inbox.report()
        counts[kind] = {k: after[k] - before[k] for k in after if after[k] != before[k]}
    assert counts["forged"] == {"unauthenticated": 60}
    assert set(counts["replayed"]) <= {"replayed", "stale"}
    assert set(counts["malformed"]) <= {"malformed", "version", "unauthenticated"}
    assert counts["out_of_range"] == {"out_of_range": 60}
    assert all(sum(c.values()) == 60 for c in counts.values())
    assert inbox.report()["accepted"] == len(genuine)


# -- the recorder at the scenario's end ----------------------------------------------------


def test_recorder_final_step_keeps_robots_that_ran_to_the_end() -> None:
    spec = prepare("paper-circle", {"sim.duration": 1.0}).spec
    session = FakeSession()
    rec = SwarmRecorder(session, spec, "swarm", KEY, epoch=time.time(), time_scale=1.0)
    for j in range(10):
        session.on_token(Sample(alive_key("swarm", j)))
    for j in range(10):
        session.on_sample(Sample(*reversed(_state_msg(j, 1, x=float(j)))))
    rec._sample(0.0)
    for j in range(10):  # every agent's last step, at t = duration
        session.on_sample(Sample(*reversed(_state_msg(j, 2, x=float(j)))))
    # An agent that ran to the end keeps its token until the launcher stops it, after the
    # recorder's own last sample (Agent.run lingers): that sample finds everyone.
    rec._sample(spec.duration)
    session.on_token(Sample(alive_key("swarm", 1), kind="SampleKind.DELETE"))
    traj = rec.trajectory({})
    assert traj.active.all()
    assert not any("failed" in line for line in rec.log)
    # A token withdrawn before a sample is a failure there.
    rec._sample(spec.duration)
    assert not rec.trajectory({}).active[-1, 1] and rec.trajectory({}).active[-1, 0]


def test_recorder_sample_layout() -> None:
    """The fake session above drives the recorder as Zenoh would (the test above relies on
    it): its key expressions and sample kinds are the ones it listens for."""
    spec = prepare("paper-circle", {"sim.duration": 1.0}).spec
    session = FakeSession()
    rec = SwarmRecorder(session, spec, "swarm", KEY, epoch=time.time(), time_scale=1.0)
    for j in range(10):
        session.on_token(Sample(alive_key("swarm", j)))
        session.on_sample(Sample(*reversed(_state_msg(j, 1, x=float(j)))))
    session.on_token(Sample(alive_key("swarm", 4), kind="SampleKind.DELETE"))
    session.on_sample(Sample(state_key("swarm", 3), b"junk"))
    rec._sample(0.0)
    rec._sample(0.5)
    traj = rec.trajectory({})
    assert traj.active[0].tolist() == [j != 4 for j in range(10)]
    assert np.allclose(traj.pos[0, :, 0], np.arange(10.0))
    assert rec.inbox.report()["malformed"] == 1 and rec.messages["state"] == 10
    assert rec.log == []


# -- 4. swarms of processes ----------------------------------------------------------------


def _proc_table() -> dict[int, tuple[int, str, str, bytes]]:
    """pid -> (parent pid, state, start time, command line) of every process."""
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        rest = stat[stat.rindex(")") + 2 :].split()
        out[int(d.name)] = (int(rest[1]), rest[0], rest[19], cmd)
    return out


def _descendants(root: int) -> dict[int, tuple[int, str, str, bytes]]:
    table = _proc_table()
    found: dict[int, tuple[int, str, str, bytes]] = {}
    frontier = [root]
    while frontier:
        parent = frontier.pop()
        for pid, row in table.items():
            if row[0] == parent and pid not in found:
                found[pid] = row
                frontier.append(pid)
    return found


#: Helpers multiprocessing keeps, idle, for the life of the process that started them.
_MP_HELPERS = (b"multiprocessing.forkserver", b"multiprocessing.resource_tracker")


def _leftovers(root: int) -> list[tuple[int, bytes]]:
    """Live processes below ``root`` other than its own multiprocessing helpers (every agent,
    forked by the fork server, is below it, not one of them)."""
    desc = _descendants(root)
    return [
        (pid, row[3][:120])
        for pid, row in desc.items()
        if row[1] != "Z" and not (row[0] == root and any(h in row[3] for h in _MP_HELPERS))
    ]


def _no_process_left() -> None:
    deadline = time.monotonic() + 10.0
    while _leftovers(os.getpid()) or mp.active_children():
        assert time.monotonic() < deadline, (_leftovers(os.getpid()), mp.active_children())
        time.sleep(0.1)


def _short_influx(tmp_path: Path) -> Path:
    """paper-influx with the join at 2 s, the failure at 6 s, 8 s in all, with the
    centre-velocity term: without it the members trail the centre and one stands where a
    joiner appears, which the simulator moves off from the members' true positions and an
    agent from the positions it heard (stale by up to a comms period), so the two runs part."""
    text = (BUILTIN / "paper-influx.toml").read_text(encoding="utf-8")
    for old, new in (("time = 60.0", "time = 2.0"), ("time = 160.0", "time = 6.0"),
                     ("duration = 240.0", "duration = 8.0"),
                     ("feedforward = false", "feedforward = true"),
                     ('name = "paper-influx"', 'name = "short-influx"')):  # fmt: skip
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "short-influx.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _run(
    plan: Any, faults: Faults | None = None, scale: float = 2.5,
    ticks: list[tuple[float, float]] | None = None, clock: str = "sim",
) -> Any:  # fmt: skip
    """A swarm run, on the simulated clock unless told: nothing then depends on the machine's
    speed (no deadline, no wall-clock bound: the run takes what the machine needs)."""
    from swarmband.runtime.launch import SwarmOptions, run_swarm

    done = run_swarm(
        plan, SwarmOptions(time_scale=scale, faults=faults or Faults(), clock=clock),
        progress=None if ticks is None else lambda t, total: ticks.append((t, total)),
    )  # fmt: skip
    _no_process_left()
    return done


def _survivors(done: Any) -> dict[int, dict[str, Any]]:
    return {int(i): a for i, a in done.runtime["agents"].items() if a.get("reported", True)}


def _received(a: dict[str, Any]) -> int:
    return int(a["link_dropped"] + a["accepted"] + sum(a["drops"].values()))


def _same_trajectory(done: Any, ts: Any, upto: float = math.inf) -> None:
    """The process run's record is the simulator's, step for step, up to ``upto`` s."""
    tr = done.result.trajectory
    why = (done.result.log, done.runtime.get("sim_clock"),
           {i: a.get("late_states") for i, a in done.runtime["agents"].items()})  # fmt: skip
    assert np.array_equal(tr.t, ts.t)
    k = tr.t <= upto + 1e-9
    assert np.array_equal(tr.active[k], ts.active[k]), why
    # Measured: 0.0 (the same float operations in the same order); 1e-9 m leaves room for
    # nothing but rounding.
    err = np.abs(tr.pos[k] - ts.pos[k]).max(axis=(1, 2))
    assert err.max() <= 1e-9, (tr.t[k][err > 1e-9][:3], err.max(), why)
    assert np.abs(tr.heading[k] - ts.heading[k]).max() <= 1e-9
    assert np.abs(tr.speed[k] - ts.speed[k]).max() <= 1e-9
    # The formation recorded at a failure's step is the survivors' (the recorder counts the
    # members alive), the simulator's still the one its robots steer to (they notice later).
    f = tr.t < upto - 1e-9
    for name in ("R_star", "gamma", "dR_avoid"):
        assert np.array_equal(tr.formation[name][f], ts.formation[name][f]), name


def _same_metrics(m: dict[str, Any], s: dict[str, Any]) -> None:
    for key, want in s.items():
        if isinstance(want, float) and key in m:
            got = m[key]
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(
                want, rel=1e-9, abs=1e-9
            ), (key, got, want)


CIRCLE = 8.0  # s of paper-circle: 160 steps; the simulated clock makes it exact at any length


@pytest.fixture(scope="module")
def circle_run() -> Iterator[tuple[Any, Any]]:
    """paper-circle, 8 s, as processes on the simulated clock and simulated."""
    if importlib.util.find_spec("zenoh") is None:
        pytest.skip("the process runtime needs eclipse-zenoh")
    ov = {"sim.duration": CIRCLE}
    _CIRCLE_TICKS.clear()
    done = _run(prepare("paper-circle", ov), ticks=_CIRCLE_TICKS)
    yield done, swarmband.simulate("paper-circle", ov)


#: The progress calls of the circle_run fixture's swarm: (scenario time, duration).
_CIRCLE_TICKS: list[tuple[float, float]] = []


@needs_zenoh
def test_a_swarm_of_processes_reports_its_progress(circle_run: tuple[Any, Any]) -> None:
    """At most every 50 ms: scenario time from 0 to the duration, never backwards."""
    t = np.array([a for a, _ in _CIRCLE_TICKS])
    assert len(t) >= 2 and {b for _, b in _CIRCLE_TICKS} == {CIRCLE}
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0.0) and t[-1] == pytest.approx(CIRCLE)
    assert t.max() <= CIRCLE + 1e-9


@needs_zenoh
def test_swarm_of_processes_on_the_sim_clock_is_the_simulator(circle_run: tuple[Any, Any]) -> None:
    """On the simulated clock each agent takes step k with every state of step k in hand, as
    the simulator's robots do: the record is the simulator's to rounding, the metrics equal,
    and no deadline is missed, however slow the machine."""
    done, sim = circle_run
    tr, ts = done.result.trajectory, sim.trajectory
    _same_trajectory(done, ts)
    _same_metrics(done.result.metrics, sim.metrics)
    assert tr.active.all() and not tr.meta["interrupted"] and tr.meta["runtime"] == "processes"
    rt = done.runtime
    assert rt["clock"] == "sim" and rt["processes"] == 10 and rt["killed"] == {}
    last = round(CIRCLE / 0.05)
    assert rt["sim_clock"]["ticks"] == last + 1 and rt["sim_clock"]["watchdog_left_out"] == []
    assert rt["deadlines_missed"] == 0 and rt["deadline_miss_fraction"] == 0.0
    assert sum(rt["drops"].values()) == 0
    agents = _survivors(done)
    assert sorted(agents) == list(range(10))
    for a in agents.values():
        assert a["ended"] == "duration" and a["steps"] == last and a["deadlines_missed"] == 0
        assert a["broadcasts"] == last + 1  # perfect links: every step, the final one too
        assert a["link_dropped"] == 0 and sum(a["drops"].values()) == 0
        assert a["accepted"] >= 9 * (last + 1)  # every peer's every state
        assert a["failures_noticed"] == [] and a["late_states"] == 0
    # The recorder took every state once; the copies an agent sends again while a barrier
    # waits (at the start) are all it drops, as replayed.
    rec = rt["recorder"]
    assert rec["messages"]["state"] == sum(a["broadcasts"] for a in agents.values())
    assert sum(v for k, v in rec.items() if k not in ("messages", "accepted", "replayed")
               and isinstance(v, int)) == 0  # fmt: skip


@needs_zenoh
@pytest.mark.parametrize(
    ("name", "ov"),
    [("paper-circle", {"sim.duration": 5.0, "swarm.n_robots": 6, "comms.period": 0.5,
                       "comms.latency": 0.1}),
     ("field-line", {"sim.duration": 8.0, "comms.gps_sigma": 0.0})],
)  # fmt: skip
def test_sim_clock_agrees_with_a_comms_period_and_latency(name: str, ov: dict[str, Any]) -> None:
    """Broadcasts every comms period on the simulator's schedule, held for the latency in
    scenario time; field-line's betas steer to their predecessors as heard (period 0.2 s)."""
    done = _run(prepare(name, ov))
    sim = swarmband.simulate(name, ov)
    _same_trajectory(done, sim.trajectory)
    _same_metrics(done.result.metrics, sim.metrics)
    assert done.runtime["deadlines_missed"] == 0


@needs_zenoh
def test_members_join_and_fail(tmp_path: Path) -> None:
    """short-influx (five join at 2 s, fail at 6 s) on the simulated clock: the simulator's
    run to the step of the failure. From there the survivors, which notice a failure by its
    liveliness token, re-form at once; the simulator's notice it by the comms timeout."""
    path = str(_short_influx(tmp_path))
    done = _run(prepare(path))
    sim = swarmband.simulate(path)
    tr = done.result.trajectory
    _same_trajectory(done, sim.trajectory, upto=6.0)
    log = done.result.log
    assert "t = 2.00 s: robots [5, 6, 7, 8, 9] joined" in log, log
    assert "t = 6.00 s: robots [5, 6, 7, 8, 9] failed" in log, log
    rt = done.runtime
    assert {int(i): k["t"] for i, k in rt["killed"].items()} == {j: 6.0 for j in range(5, 10)}
    agents = _survivors(done)
    assert sorted(agents) == [0, 1, 2, 3, 4]  # a SIGKILLed agent writes no stats
    for i, a in agents.items():
        noticed = {j: (t, why) for j, t, why in a["failures_noticed"]}
        assert sorted(noticed) == [5, 6, 7, 8, 9], (i, a["failures_noticed"])
        # The barrier lets step 6.05 s out only once everyone saw the tokens go.
        assert all(t in (6.0, 6.05) and why == "liveliness lost" for t, why in noticed.values())
        assert len(a["failures_noticed"]) == 5 and a["deadlines_missed"] == 0
    R = tr.formation["R_star"]
    assert R[0] == 12.0 and R[-1] == 12.0  # five members: the 5-member formation
    assert np.all(R[(tr.t >= 2.0) & (tr.t < 6.0)] == 24.0)
    assert not tr.active[tr.t < 2.0][:, 5:].any() and tr.active[(tr.t >= 2.0) & (tr.t < 6.0)].all()
    assert not tr.active[tr.t >= 6.0][:, 5:].any() and tr.active[:, :5].all()
    # The simulator's survivors still count the five until the timeout (3 s) is up.
    assert np.all(sim.trajectory.formation["R_star"][sim.trajectory.t >= 2.0] == 24.0)


@needs_zenoh
def test_packet_loss() -> None:
    """20 % lost at each receiver, drawn per message: binomial counts (simulated clock)."""
    done = _run(prepare("paper-circle", {"sim.duration": CIRCLE}), Faults(loss=0.2))
    assert done.runtime["faults"]["loss"] == 0.2
    agents = _survivors(done)
    assert sorted(agents) == list(range(10))
    for i, a in agents.items():
        n = _received(a)
        assert n >= 10 * round(CIRCLE / 0.05), (i, a)  # nine peers and the centre, each step
        sd = math.sqrt(n * 0.2 * 0.8)
        assert abs(a["link_dropped"] - 0.2 * n) < 5 * sd, (i, a["link_dropped"], n)
        assert sum(a["drops"].values()) == 0
    assert done.result.metrics["collisions"] == 0


@needs_zenoh
def test_partition_noticed_and_healed() -> None:
    """Robots 0-2 cut off from 1 s to 5 s (simulated clock): each side takes the other for
    failed one comms timeout after it last heard it, once, and counts it again after."""
    plan = prepare("paper-circle", {"sim.duration": 6.0})
    timeout, dt = plan.spec.comms.timeout, plan.spec.dt
    side = {0, 1, 2}
    start, end = 1.0, 5.0
    done = _run(plan, Faults(partitions=(Partition(frozenset(side), start, end),)))
    assert done.runtime["faults"]["partitions"] == [{"robots": [0, 1, 2], "start": 1.0, "end": 5.0}]
    agents = _survivors(done)
    assert sorted(agents) == list(range(10))
    for i, a in agents.items():
        other = set(range(10)) - side if i in side else side
        timeouts = [(j, t) for j, t, why in a["failures_noticed"] if why == "timeout"]
        assert sorted(j for j, _ in timeouts) == sorted(other), (i, a["failures_noticed"])
        # Last heard at 0.95 s: believed failed from the first step more than 3 s later.
        assert all(abs(t - (start - dt + timeout + dt)) <= dt + 1e-9 for _, t in timeouts), timeouts
        # Cut for (end - start) s: what the other side (and the centre) sent then, one a step.
        senders = len(other) + (1 if i in side else 0)
        expect = round((end - start) / dt) * senders
        assert abs(a["link_dropped"] - expect) <= senders, (i, a["link_dropped"], expect)
    assert done.result.metrics["collisions"] == 0


@needs_zenoh
def test_a_wall_clock_swarm_completes(tmp_path: Path) -> None:
    """The wall clock (the default): what holds however busy the machine is. The run ends,
    every agent is accounted for and ran to the end, the record has every recorded step of
    the simulator's and nothing was dropped; deadlines may be missed on a slow machine, so
    neither their number nor the agreement with the simulator is asserted (the simulated
    clock's tests do that)."""
    ov = {"sim.duration": 6.0}
    done = _run(prepare("paper-circle", ov), clock="wall", scale=2.0)
    sim = swarmband.simulate("paper-circle", ov)
    tr, rt = done.result.trajectory, done.runtime
    assert np.allclose(tr.t, sim.trajectory.t) and np.all(np.isfinite(tr.pos))
    assert not tr.meta["interrupted"] and rt["clock"] == "wall" and rt["killed"] == {}
    agents = _survivors(done)
    assert sorted(agents) == list(range(10))
    steps = round(6.0 / 0.05) + 1
    for a in agents.values():
        assert a["ended"] == "duration"
        assert 0 < a["steps"] and a["steps"] + a["deadlines_missed"] <= steps
        assert a["link_dropped"] == 0 and sum(a["drops"].values()) == 0
    assert sum(rt["drops"].values()) == 0
    sent = sum(a["broadcasts"] for a in agents.values())
    assert 0 < rt["recorder"]["messages"]["state"] <= sent


@needs_zenoh
def test_bad_messages_dropped_by_every_agent() -> None:
    """An attack on the wall clock: every bad message dropped and counted by the recorder (on
    the launcher's session, which the attacker reaches directly) and by the agents it reaches,
    none accepted, none of it in the record. On a loaded machine Zenoh's gossip may link an
    agent to the attacker late, or never: it hears the rest of the flood, or none of it, which
    is no failure of the checks; and a replay of a robot it has not yet heard is new to it,
    and rightly accepted, so replays are counted only at agents that had heard every robot."""
    ov = {"sim.duration": 16.0}  # (the attack may start a wall second late: await_links)
    done = _run(prepare("paper-circle", ov), Faults(attacks=(Attack(200, 3.0, 3.0),)),
                clock="wall")  # fmt: skip
    rt = done.runtime
    assert rt["faults"]["attacks"] == [{"count": 200, "time": 3.0, "spread": 3.0}]
    assert "t = 3.00 s: attack of 200 of each bad kind" in done.result.log
    sent = rt["attack_sent"]
    assert sent == {k: 200 for k in ATTACK_KINDS}
    agents = _survivors(done)
    assert sorted(agents) == list(range(10))
    # The mesh closed for some agents at least (on a machine loaded past its cores a wall-
    # clock run of 16 s may end before the last link of a few: seen with three busy loops).
    assert any(a["heard_all_at"] is not None for a in agents.values())
    genuine = rt["recorder"]["messages"]["state"] + rt["recorder"]["messages"]["center"]
    for a in agents.values():
        assert a["accepted"] <= genuine  # never more than the robots and the centre sent
    whole = 0
    for i, a in agents.items():
        d = a["drops"]
        # The flood goes round by round (forged, replayed, malformed, out of range), and only
        # the out-of-range kind is out of range: the rounds this agent heard, the first and
        # the last perhaps in part.
        rounds = d["out_of_range"]
        assert rounds <= sent["out_of_range"], (i, d)
        bad_bytes = d["malformed"] + d["version"] + d["unauthenticated"]
        assert bad_bytes >= 2 * (rounds - 1), (i, d)  # its forged and malformed ones
        if a["heard_all_at"] is not None and a["heard_all_at"] < 3.0:
            assert d["replayed"] + d["stale"] >= rounds - 1, (i, d)
        whole += rounds == sent["out_of_range"] and bad_bytes >= 400
    assert whole >= 1, "no agent heard the whole attack"
    sent_states = sum(a["broadcasts"] for a in agents.values())
    assert 0 < rt["recorder"]["messages"]["state"] <= sent_states
    dropped = sum(v for k, v in rt["recorder"].items()
                  if k not in ("messages", "accepted") and isinstance(v, int))  # fmt: skip
    assert dropped == sum(sent.values())
    tr = done.result.trajectory
    assert np.all(np.isfinite(tr.pos)) and np.abs(tr.pos).max() < 100.0
    assert not np.any(np.all(np.isclose(tr.pos, (1.0, 2.0)), axis=-1))  # the forged fix


# -- the command line ----------------------------------------------------------------------


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "swarmband", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg"}


@needs_zenoh
def test_cli_swarm_with_kill(tmp_path: Path) -> None:
    """On the simulated clock (``--clock sim``) the kill happens at its step, exactly."""
    out = tmp_path / "run"
    cmd = _cli("swarm", "paper-circle", "--out", str(out), "--clock", "sim",
               "--set", "sim.duration=8", "--kill", "30%@6", "--no-figures")  # fmt: skip
    # The timeout only guards against a hang: the run takes what the machine needs.
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=_env())
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr and "on the simulated clock" in p.stderr
    assert p.stdout.splitlines()[0] == str(out)
    for name in ("metrics.json", "run.mcap", "runtime.json", "trajectory.parquet"):
        assert (out / name).is_file(), name
    assert (out / "run.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] in ("complete", "degraded")  # degraded: cores too busy for x4
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    killed = sorted(int(i) for i in rt["killed"])
    assert len(killed) == 3 and set(killed) <= set(range(10))
    assert all(k["why"] == "--kill 30%@6" and k["t"] == 6.0 for k in rt["killed"].values())
    reported = sorted(int(i) for i, a in rt["agents"].items() if a.get("reported", True))
    assert reported == sorted(set(range(10)) - set(killed))
    assert rt["clock"] == "sim" and rt["deadlines_missed"] == 0
    traj = read_run(out)
    assert traj.active[traj.t < 6.0].all() and not traj.active[traj.t >= 6.0][:, killed].any()
    assert traj.active[:, sorted(set(range(10)) - set(killed))].all()


@needs_zenoh
def test_cli_swarm_ctrl_c(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = _cli("swarm", "paper-circle", "--out", str(out), "--time-scale", "4",
               "--set", "sim.duration=60", "--no-figures")  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=_env()
    )
    seen: dict[int, str] = {}  # every process below it, by pid, with its start time
    try:
        deadline = time.monotonic() + 40.0
        while True:  # until the ten agents run (forked by its fork server)
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the agents never started"
            below = _descendants(proc.pid)
            seen.update((pid, row[2]) for pid, row in below.items())
            if sum(row[0] != proc.pid for row in below.values()) >= 10:
                break
            time.sleep(0.05)
        time.sleep(3.5)  # past t = 0 (2 s after the start), a few recorded steps
        seen.update((pid, row[2]) for pid, row in _descendants(proc.pid).items())
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=20)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert took < 20.0
    assert "Traceback" not in stderr and "interrupted" in stderr
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] == "interrupted"
    traj = read_run(out)
    assert 0 < traj.n_steps < 601 and traj.t[-1] < 60.0
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    # Every agent is accounted for; on a busy machine one still starting may be killed
    # before it can report (its exit code is there instead), never counted as a success.
    agents = rt["agents"]
    assert sorted(agents, key=int) == [str(i) for i in range(10)]
    reported = [a for a in agents.values() if a.get("reported", True)]
    assert reported and all(a["ended"] == "stopped" for a in reported), agents
    assert all(isinstance(a["exitcode"], int) for a in agents.values() if a not in reported)
    deadline = time.monotonic() + 10.0
    while True:  # none of them left (the same pid and start time, not a zombie)
        table = _proc_table()
        left = [p for p, st in seen.items() if p in table and table[p][2] == st
                and table[p][1] != "Z"]  # fmt: skip
        if not left:
            break
        assert time.monotonic() < deadline, [(p, table[p][3][:100]) for p in left]
        time.sleep(0.1)
    assert not list(tmp_path.glob("run.incomplete-*"))


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--kill", "130%@5"], "--kill"),
        (["--partition", "0-99@1-2"], "--partition"),
        (["--loss", "1.5"], "--loss"),
        (["--latency", "-1"], "--latency"),
        (["--attack", "0@5"], "--attack"),
        (["--time-scale", "0"], "--time-scale"),
        (["--kill", "1.2.3%@5"], "--kill"),
        (["--clock", "simulated"], "--clock"),
    ],
)
def test_cli_swarm_bad_input(tmp_path: Path, args: list[str], flag: str) -> None:
    out = tmp_path / "run"
    cmd = _cli("swarm", "paper-circle", "--out", str(out), "--set", "sim.duration=5", *args)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=tmp_path, env=_env())
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith("swarmband: error: ") and flag in lines[0]
    assert "agents of" not in p.stderr  # nothing started
    assert list(tmp_path.iterdir()) == []  # no run folder, not even a staged one


def test_a_beta_steers_to_where_it_last_heard_its_predecessor() -> None:
    """field-line: a beta with its predecessor 60 m away (beyond sensing, so no repulsion)
    steers toward it, and keeps steering there when the predecessor goes silent; a beta
    that has heard nothing yet steers toward where the scenario starts its predecessor."""
    spec = prepare("field-line").spec
    assert spec.leader_follower is not None
    order = spec.leader_follower.order
    me, pred = order[1], order[0]
    ctl = RobotController(spec, me)
    start = spec.swarm.init_pos[pred]
    own = np.array([start[0] - 60.0, start[1], 0.0, 0.0])  # 60 m to the -x of its start
    fresh = ctl.decide(30.0, own, {}, CenterFix(0.0, 0.0, 0.0))
    assert fresh.u[0] > 0.9 * np.linalg.norm(fresh.u) > 0  # toward the start, +x
    there = (own[0], own[1] + 60.0, 0.0)  # heard: 60 m to +y
    heard = ctl.decide(30.0, own, {pred: there}, CenterFix(0.0, 0.0, 0.0))
    assert heard.u[1] > 0.9 * np.linalg.norm(heard.u) > 0
    silent = ctl.decide(30.0, own, {}, CenterFix(0.0, 0.0, 0.0))
    np.testing.assert_allclose(silent.u, heard.u, rtol=1e-12, atol=1e-12)


@needs_zenoh
def test_cli_swarm_runs_a_leader_follower_line(tmp_path: Path) -> None:
    """field-line as processes (simulated clock, GPS noise of 0.5 m): every agent runs to the
    end, and each beta closes on its predecessor (robots 1 and 2 start 31 m apart; at t = 30 s
    the simulator has them 10.6-10.9 m apart over seeds 0-2)."""
    out = tmp_path / "run"
    cmd = _cli("swarm", "field-line", "--out", str(out), "--clock", "sim",
               "--set", "sim.duration=30", "--no-figures")  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=_env())
    assert p.returncode == 0, p.stderr
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] == "complete"
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    assert sorted(int(i) for i in rt["agents"]) == [0, 1, 2]
    assert all(a["ended"] == "duration" for a in rt["agents"].values())
    traj = read_run(out)
    order = prepare("field-line").spec.leader_follower.order  # type: ignore[union-attr]
    end = traj.pos[-1]
    for a, b in itertools.pairwise(order):
        assert np.hypot(*(end[a] - end[b])) < 13.0, (a, b, end)


def test_before_it_hears_its_predecessor_a_beta_steers_alike_in_both() -> None:
    """Latent links: for the first steps nothing has arrived; the simulator's beta, like the
    runtime's, steers to where the scenario starts its predecessor (not to the origin)."""
    spec = prepare("field-line", {"comms.latency": 1.0}).spec
    eng = Engine(spec)
    n = spec.swarm.n
    active = np.ones(n, dtype=bool)
    own = eng.state[:, :2].copy()
    eng.net.exchange(0.0, own, active)
    heard = eng.hear(0.0, own, active)
    assert not heard.fresh.any()  # nothing has arrived yet
    tg = eng.targets(0.0, own, active, eng.net.members_known(0.0, active), None)
    order = spec.leader_follower.order  # type: ignore[union-attr]
    centers = np.asarray(tg.center)
    for pred, beta in itertools.pairwise(order):
        np.testing.assert_array_equal(centers[beta], spec.swarm.init_pos[pred])
