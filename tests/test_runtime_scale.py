"""A swarm too large for its machine: every agent accounted for, the loss said, nonsense refused.

Fast and independent of the machine's speed: the flags are refused before anything starts, the
agent runs against a fake Zenoh session, and the launcher's result is fed a run's state.
"""

from __future__ import annotations

import errno
import json
import math
import os
import threading
import time
import types
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

pytest.importorskip("zenoh")

import zenoh

from swarmband.cli import app
from swarmband.errors import InvalidInput
from swarmband.runtime import agent as agent_module
from swarmband.runtime import launch
from swarmband.runtime.accounting import MISS_LIMIT, Started, account, steps_due
from swarmband.runtime.agent import Agent, AgentConfig
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.faults import Faults
from swarmband.runtime.launch import Launcher, SwarmOptions, SwarmRun
from swarmband.workflow import prepare

runner = CliRunner()
KEY = SwarmKey(b"k" * 32)
SMALL = {"swarm.n_robots": 3, "sim.duration": 2.0, "sim.kernel": "numpy"}


# -- the flags' ranges --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--rate", "1e9"], "--rate 1000000000.0 is not allowed: must be in (0, 1000] (Hz)"),
        (["--rate", "nan"], "--rate nan is not allowed: must be in (0, 1000]"),
        (["--time-scale", "1e9"], "--time-scale 1000000000.0 is not allowed: must be in (0, 1000]"),
        (["--latency", "1e9"], "--latency 1000000000.0 is not allowed: must be in [0, 60]"),
        (["--latency", "inf"], "--latency inf is not allowed: must be in [0, 60]"),
    ],
)
def test_swarm_refuses_flags_out_of_range_before_anything_starts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], said: str
) -> None:
    started: list[Any] = []
    monkeypatch.setattr(launch, "run_swarm", lambda *a, **k: started.append(a))
    out = tmp_path / "run"
    res = runner.invoke(app, ["swarm", "paper-circle", "--out", str(out), *args])
    assert res.exit_code == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert lines == [f"swarmband: error: {said}"] or (
        len(lines) == 1 and lines[0].startswith(f"swarmband: error: {said}")
    ), res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert started == [] and list(tmp_path.iterdir()) == []  # nothing started, no folder


@pytest.mark.parametrize("command", ["agent", "center"])
def test_agent_and_center_refuse_a_time_scale_out_of_range(
    command: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SWARMBAND_SWARM_KEY", "k" * 32)
    extra = ["--robot", "0"] if command == "agent" else []
    res = runner.invoke(app, [command, "paper-circle", *extra, "--time-scale", "5000"])
    assert res.exit_code == 2, res.stderr
    assert res.stderr.strip() == (
        "swarmband: error: --time-scale 5000.0 is not allowed: must be in (0, 1000] "
        "(scenario seconds a second)"
    )


def test_the_library_refuses_the_same_ranges() -> None:
    """One home for the ranges: SwarmOptions, AgentConfig and Faults say what the flags say."""
    too_fast = r"^rate = 1000000000.0 is not allowed: must be in \(0, 1000\] \(Hz\)$"
    with pytest.raises(InvalidInput, match=too_fast):
        SwarmOptions(rate=1e9)
    with pytest.raises(InvalidInput, match=r"^time_scale = 5000.0 is not allowed"):
        SwarmOptions(time_scale=5000.0)
    with pytest.raises(InvalidInput, match=r"^rate = 1000000000.0 is not allowed"):
        AgentConfig(robot=0, rate=1e9)
    with pytest.raises(InvalidInput, match=r"^latency = 100.0 is not allowed: must be in \[0, 60"):
        AgentConfig(robot=0, latency=100.0)
    with pytest.raises(InvalidInput, match=r"^--latency 1000000000.0 is not allowed"):
        Faults(latency=1e9)
    assert SwarmOptions(rate=1000.0, time_scale=1000.0).rate == 1000.0  # the bounds are in
    assert Faults(latency=60.0, loss=0.0).latency == 60.0


# -- an agent's session closing ------------------------------------------------------------------


class _Token:
    def undeclare(self) -> None:
        raise zenoh.ZError("undeclare timed out")


class _Liveliness:
    def declare_subscriber(self, *a: Any, **k: Any) -> object:
        return object()

    def declare_token(self, key: str) -> _Token:
        return _Token()


class _Publisher:
    def put(self, data: bytes) -> None:
        pass


class _Session:
    """A Zenoh session whose close times out, as hundreds of them closing at once did."""

    def __init__(self, stats: Path) -> None:
        self.stats = stats
        self.stats_before_close: bool | None = None

    def declare_subscriber(self, *a: Any, **k: Any) -> object:
        return object()

    def liveliness(self) -> _Liveliness:
        return _Liveliness()

    def declare_publisher(self, key: str) -> _Publisher:
        return _Publisher()

    def close(self) -> None:
        self.stats_before_close = self.stats.is_file()
        raise zenoh.ZError("close operation timed out")


def test_an_agent_whose_close_times_out_keeps_its_stats(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = prepare("paper-circle", SMALL).spec
    stats = tmp_path / "agent-0.json"
    session = _Session(stats)
    monkeypatch.setattr(agent_module, "open_session", lambda *a, **k: session)
    agent = Agent(spec, AgentConfig(robot=0, stats=stats), KEY)
    monkeypatch.setattr(agent, "_loop", lambda *a: None)  # the control loop is not the point
    st = agent.run()  # no exception: the close's failure is recorded
    assert session.stats_before_close is True  # written before the session closed
    doc = json.loads(stats.read_text(encoding="utf-8"))
    assert doc["close_error"] == "token: undeclare timed out; session: close operation timed out"
    assert st.close_error == doc["close_error"] and doc["robot"] == 0


def test_an_agent_stopped_before_it_began_reports_without_a_session(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """SIGTERM while an agent is still being built (a launcher stopping a swarm that is
    still starting, on a busy machine): it reports "stopped" at once, no session opened."""
    spec = prepare("paper-circle", SMALL).spec
    stats = tmp_path / "agent-2.json"

    def no_session(*a: Any, **k: Any) -> Any:
        raise AssertionError("a stopped agent opened a session")

    monkeypatch.setattr(agent_module, "open_session", no_session)
    agent = Agent(spec, AgentConfig(robot=2, stats=stats), KEY)
    agent.stop.set()
    st = agent.run()
    doc = json.loads(stats.read_text(encoding="utf-8"))
    assert st.ended == doc["ended"] == "stopped" and doc["steps"] == 0


def test_an_agent_without_a_session_says_why(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = prepare("paper-circle", SMALL).spec
    stats = tmp_path / "agent-1.json"

    def refuse(*a: Any, **k: Any) -> Any:
        raise InvalidInput("zenoh could not open a session on tcp/127.0.0.1:1: refused")

    monkeypatch.setattr(agent_module, "open_session", refuse)
    with pytest.raises(InvalidInput):
        Agent(spec, AgentConfig(robot=1, stats=stats), KEY).run()
    doc = json.loads(stats.read_text(encoding="utf-8"))
    assert doc["ended"] == "no session" and "could not open" in doc["open_error"]


# -- every agent accounted for -------------------------------------------------------------------


def test_steps_due_are_the_agents_loop() -> None:
    assert steps_due(0.0, 10.0, 0.05) == 201  # k = 0 .. 200, the end included
    assert steps_due(2.5, 10.0, 0.1) == 76  # a joiner from its join time
    assert steps_due(0.0, math.inf, 0.1) == 0 and steps_due(5.0, 4.0, 0.1) == 0


def test_account_counts_the_steps_due_not_those_done() -> None:
    started = [
        Started(0, 0, 0.0, 10.0),  # all 101 steps
        Started(1, 0, 0.0, 10.0),  # began late: 60 steps, 2 deadlines it saw
        Started(2, -9, 0.0, 10.0),  # killed for not stopping in time: no stats
        Started(3, -9, 0.0, 10.0, killed=True),  # the scenario's --kill: apart
    ]
    stats = {0: {"steps": 101, "deadlines_missed": 0}, 1: {"steps": 60, "deadlines_missed": 2}}
    acc = account(started, stats, 0.1)
    assert acc["processes"] == 4 and acc["agents_reported"] == 2
    assert acc["agents_unaccounted"] == [2]
    assert acc["agents"]["2"] == {"reported": False, "exitcode": -9}
    assert acc["agents"]["3"] == {"reported": False, "exitcode": -9}
    assert acc["agents"]["1"]["reported"] is True and acc["agents"]["1"]["steps"] == 60
    assert acc["control_steps"] == 161 and acc["deadlines_missed"] == 2
    assert acc["steps_missed"] == 41 + 101  # robot 1's late start, robot 2's every step
    assert acc["deadline_miss_fraction"] == pytest.approx(142 / 303)
    assert "1 of 4 agents never reported (robots 2)" in acc["degraded"]
    assert "46.9% of the control steps due were missed" in acc["degraded"]


def test_account_of_a_run_that_kept_up() -> None:
    started = [Started(i, 0, 0.0, 10.0) for i in range(3)] + [Started(3, -9, 0.0, 10.0, True)]
    stats = {i: {"steps": 101 - i, "deadlines_missed": i} for i in range(3)}
    acc = account(started, stats, 0.1)
    assert acc["steps_missed"] == 3 and "degraded" not in acc
    assert acc["deadline_miss_fraction"] == pytest.approx(3 / 303)
    assert acc["deadline_miss_fraction"] < MISS_LIMIT


def test_an_agent_that_never_heard_every_robot_degrades_a_run_on_perfect_links() -> None:
    started = [Started(i, 0, 0.0, 10.0) for i in range(3)]
    stats = {i: {"steps": 101, "deadlines_missed": 0, "heard_all_at": 0.0} for i in range(3)}
    stats[1]["heard_all_at"] = None  # robot 1 never heard one of the others
    acc = account(started, stats, 0.1, all_hear=True)
    assert acc["degraded"] == (
        "1 agents never heard every other robot (robots 1): a link between agents never came up"
    )
    assert "degraded" not in account(started, stats, 0.1)  # joins, failures, loss: it may not


class _Proc:
    def __init__(self, exitcode: int | None) -> None:
        self.exitcode = exitcode

    def is_alive(self) -> bool:
        return False


class _Recorder:
    """What the launcher's result reads of its recorder: a simulated run's trajectory."""

    def __init__(self, plan: Any) -> None:
        self.traj = plan.run().trajectory
        self.log: list[str] = []
        self.messages: dict[str, int] = {"state": 10}
        self.rec = type("Rec", (), {"count": self.traj.n_steps})()
        self.inbox = type("Inbox", (), {"report": lambda self: {"accepted": 10}})()

    def report(self) -> dict[str, int]:
        return {}

    def trajectory(self, meta: dict[str, Any]) -> Any:
        self.traj.meta.update(meta)
        return self.traj


def _lost_agent_run(tmp_path: Path) -> SwarmRun:
    """A run of three agents: 0 and 2 reported every step, 1 was killed at the end for not
    stopping (exit -9) before it wrote its stats."""
    plan = prepare("paper-circle", SMALL)
    work = tmp_path / "work"
    work.mkdir()
    la = Launcher(plan, SwarmOptions(), work)
    la.procs = {0: _Proc(0), 1: _Proc(-9), 2: _Proc(0)}
    la._t_end = 2.6
    due = steps_due(0.0, 2.0, plan.spec.dt)
    for i in (0, 2):
        doc = {"robot": i, "steps": due, "deadlines_missed": 0, "drops": {}}
        (work / f"agent-{i}.json").write_text(json.dumps(doc), encoding="utf-8")
    return la._result(_Recorder(plan), interrupted=False)  # type: ignore[arg-type]


def test_the_result_accounts_for_an_agent_that_never_reported(tmp_path: Path) -> None:
    done = _lost_agent_run(tmp_path)
    rt = done.runtime
    assert sorted(rt["agents"]) == ["0", "1", "2"]
    assert rt["agents"]["1"] == {"reported": False, "exitcode": -9}
    assert rt["processes"] == 3 and rt["agents_reported"] == 2
    assert rt["agents_unaccounted"] == [1]
    assert rt["deadline_miss_fraction"] == pytest.approx(1 / 3)  # robot 1 missed all its steps
    assert rt["status"] == "degraded" and "1 of 3 agents never reported" in rt["degraded"]
    out = done.result.write(tmp_path / "run")
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["status"] == "degraded"
    assert any("never reported" in line for line in metrics["log"])


def test_swarm_warns_of_a_degraded_run_and_keeps_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    done = _lost_agent_run(tmp_path)
    monkeypatch.setattr(launch, "run_swarm", lambda *a, **k: done)
    out = tmp_path / "run"
    res = runner.invoke(app, ["swarm", "paper-circle", "--out", str(out), "--no-figures",
                              "--set", "swarm.n_robots=3", "--set", "sim.duration=2"])  # fmt: skip
    assert res.exit_code == 0, res.stderr
    warned = [ln for ln in res.stderr.splitlines() if ln.startswith("swarmband: warning: ")]
    assert len(warned) == 1 and "1 of 3 agents never reported (robots 1)" in warned[0]
    assert "Traceback" not in res.stderr
    assert "3 agent processes (2 reported), 33.3% of control steps missed" in res.stdout
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    assert rt["status"] == "degraded" and rt["agents"]["1"]["reported"] is False


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS], ids=["full", "read-only"])
def test_swarm_whose_run_folder_cannot_be_written_is_one_line(
    code: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import swarmband.io.mcap as mcap_module

    done = _lost_agent_run(tmp_path)
    monkeypatch.setattr(launch, "run_swarm", lambda *a, **k: done)

    def refused(path: str | Path, *a: object, **k: object) -> Any:
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr(mcap_module, "open", refused, raising=False)
    out = tmp_path / "run"
    res = runner.invoke(app, ["swarm", "paper-circle", "--out", str(out), "--no-figures",
                              "--set", "swarm.n_robots=3", "--set", "sim.duration=2"])  # fmt: skip
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("swarmband: error: ")]
    assert len(lines) == 1 and str(out) in lines[0], res.stderr
    want = "no space left on the disk" if code == errno.ENOSPC else "read-only file system"
    assert want in lines[0], lines[0]
    assert "Traceback" not in res.stderr
    assert not out.exists() and not list(tmp_path.glob("run.incomplete-*"))


# -- scenario time 0 once the founding agents are up ----------------------------------------------


class _Tokens:
    """A recorder whose founding agents' tokens come up one more at each look."""

    def __init__(self, robots: list[int]) -> None:
        self.robots, self.looks, self.epoch = robots, 0, 0.0

    @property
    def tokens(self) -> set[int]:
        self.looks += 1
        return set(self.robots[: self.looks])


class _Alive(_Proc):
    def is_alive(self) -> bool:
        return True


@pytest.mark.parametrize("alive", [True, False])
def test_time_zero_waits_for_the_founding_agents(tmp_path: Path, alive: bool) -> None:
    """Scenario time 0 is LEAD seconds after the last founding agent's token is up (or after
    its process is gone), not a fixed lead per agent set before any of them ran."""
    la = Launcher(prepare("paper-circle", SMALL), SwarmOptions(), tmp_path)
    latest = la.epoch = time.time() + 600.0
    la._go = (threading.Event(), types.SimpleNamespace(value=latest))
    la.procs = {0: _Alive(None), 1: _Alive(None), 2: _Alive(None) if alive else _Proc(-9)}
    rec, center = _Tokens([0, 1, 2] if alive else [0, 1]), types.SimpleNamespace(epoch=latest)
    la._await_starters([0, 1, 2], rec, center, None)  # type: ignore[arg-type]
    assert la.epoch <= time.time() + launch.LEAD < latest  # set when the last one came up
    assert rec.looks == (3 if alive else 2)
    assert la._go[0].is_set() and la._go[1].value == la.epoch
    assert rec.epoch == center.epoch == la.epoch  # the recorder and the centre go with it
    assert la.startup is not None and la.startup["tokens_up"] == (3 if alive else 2)


def test_time_zero_is_set_at_the_bound_whoever_is_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(launch, "STARTUP_BASE", 0.3)
    monkeypatch.setattr(launch, "STARTUP_PER_AGENT", 0.0)
    la = Launcher(prepare("paper-circle", SMALL), SwarmOptions(), tmp_path)
    la._go = (threading.Event(), types.SimpleNamespace(value=0.0))
    la.procs = {0: _Alive(None), 1: _Alive(None)}
    rec, center = _Tokens([0]), types.SimpleNamespace(epoch=0.0)  # robot 1 never comes up
    begun = time.time()
    la._await_starters([0, 1], rec, center, None)  # type: ignore[arg-type]
    assert la.epoch >= begun + 0.3 + launch.LEAD  # it waited its bound, no more is promised
    assert la._go[0].is_set() and la._go[1].value == la.epoch == rec.epoch
    assert la.startup is not None and la.startup["tokens_up"] == 1


def test_an_agent_takes_the_epoch_its_launcher_set(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = prepare("paper-circle", SMALL).spec
    monkeypatch.setattr(agent_module, "open_session", lambda *a, **k: _Session(tmp_path / "x"))
    agent = Agent(spec, AgentConfig(robot=0, epoch=1000.0, deadline=2000.0), KEY)
    seen: list[tuple[float, float]] = []
    monkeypatch.setattr(agent, "_loop", lambda pub, deadline: seen.append((agent.epoch, deadline)))
    agent.await_epoch = lambda stop: 1500.0
    agent.run()
    assert seen == [(1500.0, 2500.0)]  # time 0 and the deadline moved together
