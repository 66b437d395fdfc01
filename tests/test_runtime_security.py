"""Who may disturb a swarm of processes: nobody without the swarm key reaches it (Zenoh's own
user-password authentication), a liveliness token is a hint and never proof, and a failure
of the launcher's threads fails the run instead of ending it "complete".

Loopback only; every wait is a condition with a bounded deadline; every session is closed.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.kdf.hkdf import HKDF

from swarmband.runtime.agent import Agent, AgentConfig
from swarmband.runtime.auth import ZENOH_USER, SwarmKey
from swarmband.runtime.launch import _free_port
from swarmband.runtime.messages import RobotState, alive_key, encode, state_key
from swarmband.runtime.recorder import SwarmRecorder
from swarmband.workflow import prepare
from zenoh_fakes import FakeSession, Sample

needs_zenoh = pytest.mark.skipif(
    importlib.util.find_spec("zenoh") is None,
    reason="the process runtime needs eclipse-zenoh (pip install 'swarmband[runtime]')",
)
KEY = SwarmKey(b"s" * 32)


def _until(cond: Callable[[], bool], within: float, what: str) -> None:
    assert _within(cond, within), what


def _within(cond: Callable[[], bool], seconds: float) -> bool:
    """Whether ``cond()`` holds within ``seconds`` (polled)."""
    deadline = time.monotonic() + seconds
    while not cond():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)
    return True


# -- the Zenoh password the key derives ---------------------------------------------------


def test_the_zenoh_password_is_hkdf_of_the_key_for_the_swarm() -> None:
    want = HKDF(
        algorithm=hashes.SHA256(), length=32, salt=None,
        info=b"swarmband/v1 zenoh usrpwd\0field",
    ).derive(b"s" * 32).hex()  # fmt: skip
    assert KEY.zenoh_password("field") == want  # what another implementation derives
    assert SwarmKey(b"s" * 32).zenoh_password("field") == want  # every holder alike
    assert KEY.zenoh_password("other") != want
    assert SwarmKey(b"t" * 32).zenoh_password("field") != want
    assert want not in repr(KEY) and KEY.hex() not in want


def test_the_dictionary_file_is_private_and_gone_once_the_session_is_open(
    tmp_path: Path,
) -> None:
    from swarmband.runtime.session import write_dictionary

    path = write_dictionary(tmp_path, KEY, "swarm")
    assert path.stat().st_mode & 0o777 == 0o600
    assert path.read_text(encoding="ascii") == f"{ZENOH_USER}:{KEY.zenoh_password('swarm')}\n"
    with pytest.raises(FileExistsError):  # never replaced
        write_dictionary(tmp_path, KEY, "swarm")


@needs_zenoh
def test_open_session_leaves_no_dictionary_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from swarmband.runtime.session import open_session

    # A temporary folder of this test's own: another test worker's sessions open (and
    # remove) their dictionaries in the shared one at the same time.
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))

    def ours() -> set[str]:
        return {p.name for p in Path(tempfile.gettempdir()).glob("swarmband-zenoh-*")}

    s = open_session(["tcp/127.0.0.1:0"], [], key=KEY, swarm="swarm")
    try:
        assert Path(tempfile.gettempdir()) == tmp_path
        assert ours() == set()
    finally:
        s.close()


# -- outsiders, on the Zenoh network ---------------------------------------------------------


def _outsider_config(endpoint: str, user: str | None, password: str | None) -> Any:
    """A peer as an outsider writes it: its own Zenoh config, maybe with credentials."""
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/timeout_ms", "2000")
    if user is not None:
        c.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        c.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return c


@contextmanager
def _sessions() -> Iterator[list[Any]]:
    opened: list[Any] = []
    try:
        yield opened
    finally:
        for s in reversed(opened):
            s.close()


def _zids(session: Any) -> set[str]:
    return {str(z) for z in session.info.peers_zid()}


def _linked(a: Any, b: Any) -> bool:
    """Whether sessions a and b each have the other among their peers."""
    return str(b.info.zid()) in _zids(a) and str(a.info.zid()) in _zids(b)


@needs_zenoh
def test_an_outsider_without_the_key_reaches_nothing() -> None:
    import zenoh

    from swarmband.runtime.session import open_session

    spec = prepare("paper-circle", {"sim.duration": 5.0}).spec  # 10 robots
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    with _sessions() as opened:
        hub = open_session([endpoint], [], key=KEY, swarm="swarm")
        opened.append(hub)
        rec = SwarmRecorder(hub, spec, "swarm", KEY, epoch=time.time())
        outsiders = {
            "no credentials": (None, None),
            "a wrong password": (ZENOH_USER, "0" * 64),
            "another key's password": (ZENOH_USER, SwarmKey(b"o" * 32).zenoh_password("swarm")),
            "another swarm's password": (ZENOH_USER, KEY.zenoh_password("other")),
        }
        strangers, held = [], []  # a token is withdrawn when its handle goes
        for user, password in outsiders.values():
            o = zenoh.open(_outsider_config(endpoint, user, password))
            opened.append(o)
            strangers.append(o)
            # What the outsider did (a token of an id outside the swarm), and worse:
            # a token of a real robot, and messages on its key.
            held.append(o.liveliness().declare_token(alive_key("swarm", 10)))
            held.append(o.liveliness().declare_token(alive_key("swarm", 3)))
            for _ in range(5):
                o.put(state_key("swarm", 3), b"junk")
        # An insider: the same moves get through (the recorder ignores and counts the token of
        # an id outside the swarm).
        insider = open_session(["tcp/127.0.0.1:0"], [endpoint], key=KEY, swarm="swarm")
        opened.append(insider)
        held.append(insider.liveliness().declare_token(alive_key("swarm", 11)))
        msg = RobotState(2, 7, 1, time.time(), 1.0, 2.0, 0.0, 0.0)
        _until(lambda: _zids(insider) == {str(hub.info.zid())}, 20.0, "the insider's session")
        insider.put(state_key("swarm", 2), encode(msg, KEY))
        _until(lambda: rec.messages["state"] == 1, 20.0, "the insider's state never arrived")
        _until(lambda: rec.report()["tokens_outside_swarm"] == 1, 20.0, "the insider's token")
        # Not one outsider has a Zenoh session with the hub: nothing of theirs can arrive.
        assert _zids(hub) == {str(insider.info.zid())}
        for name, o in zip(outsiders, strangers, strict=True):
            assert _zids(o) == set(), name
        assert rec.tokens == set()  # no robot 3 token
        assert rec.inbox.report()["malformed"] == 0  # no junk
        assert rec.report()["tokens_outside_swarm"] == 1 and rec.error is None
        rec.close()


@needs_zenoh
def test_authenticated_peers_still_reach_each_other_by_gossip() -> None:
    from swarmband.runtime.session import open_session

    # A hub, and two peers connected to it only: gossip gives them each other (each listens
    # too), and they keep talking once the hub has left. (Bounds, not speeds: Zenoh's gossip
    # took over 20 s with three busy loops beside, once over 60 s with the whole suite on two
    # workers beside; and in two CI runs with a busy loop beside, it once never linked a pair
    # in 300 s and once linked one that then heard nothing in 300 s after the hub left. So a
    # new hub and pair get their own try: three tries, 300 s in all.)
    failures = []
    for _ in range(3):
        failure = _gossip_try(open_session)
        if failure is None:
            return
        failures.append(failure)
    pytest.fail("; ".join(failures))


def _gossip_try(open_session: Any) -> str | None:
    """One hub and two peers (see the test above): None where both steps held, else what
    failed."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    with _sessions() as opened:
        hub = open_session([endpoint], [], key=KEY, swarm="swarm")
        opened.append(hub)
        a, b = (open_session(["tcp/127.0.0.1:0"], [endpoint], key=KEY, swarm="swarm")
                for _ in range(2))  # fmt: skip
        opened += [a, b]
        if not _within(functools.partial(_linked, a, b), 60.0):
            return "gossip did not link the peers within 60 s"
        got: list[bytes] = []
        sub = b.declare_subscriber("swarmband/v1/swarm/**", lambda s: got.append(b"x"))
        hub.close()
        opened.remove(hub)

        def probe() -> bool:
            a.put("swarmband/v1/swarm/probe", b"x")
            return bool(got)

        heard = _within(probe, 40.0)
        sub.undeclare()
        return None if heard else "no message between the peers within 40 s of the hub leaving"


@needs_zenoh
def test_a_live_swarm_is_not_disturbed_by_an_outsider() -> None:
    """The outsider of the issue: no key, on the launcher's port, a token for id 10 of a
    10-robot swarm. The run records to its end, complete."""
    import zenoh

    from swarmband.runtime.launch import SwarmOptions, run_swarm

    port = _free_port()
    live = threading.Event()
    done_evt = threading.Event()
    attempts: list[int] = []

    def outsider() -> None:
        if not live.wait(60.0):
            return
        o = zenoh.open(_outsider_config(f"tcp/127.0.0.1:{port}", None, None))
        try:
            token = o.liveliness().declare_token(alive_key("swarm", 10))
            attempts.append(len(_zids(o)))
            done_evt.wait(60.0)
            token.undeclare()
        finally:
            o.close()

    th = threading.Thread(target=outsider, daemon=True)
    th.start()
    plan = prepare("paper-circle", {"sim.duration": 6.0})
    try:
        done = run_swarm(
            plan, SwarmOptions(time_scale=2.0, port=port),
            progress=lambda t, total: live.set() if t > 0.5 else None,
        )  # fmt: skip
    finally:
        done_evt.set()
        th.join(timeout=30.0)
    assert attempts == [0]  # it tried, and had no peer
    assert done.failure is None and done.runtime["status"] in ("complete", "degraded")
    traj = done.result.trajectory
    spec = plan.spec
    every = spec.dt * max(spec.record_every, 1)
    assert traj.n_steps >= 0.9 * (math.floor(spec.duration / every + 1e-9) + 1)  # to the end
    assert math.isclose(float(traj.t[-1]), spec.duration)
    assert done.runtime["recorder"]["tokens_outside_swarm"] == 0


# -- liveliness is a hint ----------------------------------------------------------------


def _state(robot: int, seq: int) -> Sample:
    msg = RobotState(robot, 5, seq, time.time(), float(robot), 0.0, 0.0, 0.0)
    return Sample(state_key("swarm", robot), encode(msg, KEY))


def test_the_recorder_ignores_and_counts_tokens_outside_the_swarm() -> None:
    spec = prepare("paper-circle", {"sim.duration": 1.0}).spec  # robots 0..9
    session = FakeSession()
    rec = SwarmRecorder(session, spec, "swarm", KEY, epoch=time.time(), time_scale=1.0)
    for j in range(9):  # robot 9 never says anything
        session.on_token(Sample(alive_key("swarm", j)))
        session.on_sample(_state(j, 1))
    session.on_token(Sample(alive_key("swarm", 10)))  # an id outside the swarm
    session.on_token(Sample(alive_key("swarm", 65535)))
    session.on_token(Sample(alive_key("swarm", 10), kind="SampleKind.DELETE"))
    session.on_token(Sample(alive_key("swarm", 9)))  # a token with no state behind it
    rec._sample(0.0)
    rec._sample(0.5)
    traj = rec.trajectory({})
    assert traj.active[0].tolist() == [j < 9 for j in range(10)]
    assert rec.report() == {"tokens_outside_swarm": 3, "tokens_no_state": 1}
    assert rec.error is None and rec.log == []


def test_a_failing_recorder_callback_is_kept_not_lost() -> None:
    spec = prepare("paper-circle", {"sim.duration": 1.0}).spec
    session = FakeSession()
    rec = SwarmRecorder(session, spec, "swarm", KEY, epoch=time.time(), time_scale=1.0)
    session.on_sample(object())  # no payload: an AttributeError in Zenoh's thread
    assert isinstance(rec.error, AttributeError) and rec.stop.is_set()


def test_an_agent_ignores_and_counts_tokens_outside_the_swarm() -> None:
    spec = prepare("paper-circle", {"sim.duration": 1.0}).spec
    agent = Agent(spec, AgentConfig(robot=0, epoch=time.time()), KEY)
    agent._on_token(Sample(alive_key("swarm", 10)))
    agent._on_token(Sample(alive_key("swarm", 4)))
    agent._receive(0.0)
    assert agent.members.tokens == {4}
    assert agent.stats.tokens_ignored == 1


# -- a failing thread fails the run -----------------------------------------------------------

_FAIL_RECORDER = """
import sys
import swarmband.runtime.recorder as r

real = r.SwarmRecorder._sample

def failing(self, t):
    if t >= 1.0:
        raise RuntimeError("injected at t = %g" % t)
    real(self, t)

r.SwarmRecorder._sample = failing
sys.argv = ["swarmband", *sys.argv[1:]]
from swarmband.cli import main
main()
"""


@needs_zenoh
def test_a_recorder_that_fails_fails_the_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-c", _FAIL_RECORDER, "swarm", "paper-circle", "--out", str(out),
           "--set", "sim.duration=60", "--time-scale", "2", "--no-figures"]  # fmt: skip
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("SWARMBAND_DEBUG", None)
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    took = time.monotonic() - t0
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr
    errors = [line for line in p.stderr.splitlines() if "error" in line]
    assert len(errors) == 1, p.stderr
    assert errors[0].startswith("swarmband: internal error: the recorder failed: RuntimeError")
    assert str(out) in errors[0]
    assert took < 30.0  # it ended at the failure, not at t = 60 s (30 s at x2)
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] == "failed"
    assert any("the recorder failed: RuntimeError: injected" in line for line in doc["log"])
    assert 0.0 < doc["duration_simulated"] < 1.0  # what was recorded is kept
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    assert rt["status"] == "failed" and rt["failure"].startswith("the recorder failed")
