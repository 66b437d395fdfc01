"""``swarmband center``: the formation centre published on its own, for a swarm whose agents
run elsewhere (loopback only, bounded in time)."""

from __future__ import annotations

import importlib.util
import os
import random
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("zenoh") is None, reason="the process runtime needs eclipse-zenoh"
)


def test_the_centre_publisher_broadcasts_the_scenarios_path_signed() -> None:
    from swarmband.runtime.auth import SwarmKey
    from swarmband.runtime.inbox import Inbox
    from swarmband.runtime.messages import CenterState, center_key
    from swarmband.runtime.session import open_session
    from swarmband.workflow import prepare

    key = SwarmKey.generate()
    port = random.randint(20000, 60000)
    endpoint = f"tcp/127.0.0.1:{port}"
    listener = open_session([endpoint], [], key=key, swarm="field")
    got: list[tuple[bytes, str]] = []
    sub = listener.declare_subscriber(
        center_key("field"), lambda s: got.append((bytes(s.payload.to_bytes()), str(s.key_expr)))
    )
    # paper-influx's centre moves along waypoints from t = 0: the messages must follow it.
    epoch = time.time() + 1.5
    cmd = [sys.executable, "-m", "swarmband", "center", "paper-influx", "--connect", endpoint,
           "--swarm", "field", "--epoch", repr(epoch), "--time-scale", "4",
           "--set", "sim.duration=8"]  # fmt: skip
    env = {**os.environ, "SWARMBAND_SWARM_KEY": key.hex()}
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    finally:
        sub.undeclare()
        listener.close()
    assert p.returncode == 0, p.stderr
    inbox = Inbox(key, swarm="field", max_robots=1, max_range=1e6)
    msgs = [m for m in (inbox.accept(b, k) for b, k in got) if isinstance(m, CenterState)]
    spec = prepare("paper-influx", {"sim.duration": 8.0}).spec
    period = spec.comms.period if spec.comms.period > 0 else spec.dt
    # One every comms period on a quiet machine; a busy one skips the periods it is late for
    # (none is sent twice), so only what holds at any speed is asserted.
    assert len(msgs) >= 2
    assert inbox.report()["accepted"] == len(got)  # all signed with the swarm key
    seqs = [m.seq for m in msgs]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    ticks = []
    for m in msgs:  # each where the path is at a period's tick, sent no earlier than that
        k = round(m.x / (0.5 * period))  # the path runs east from (0, 0) at 0.5 m/s
        want = spec.center.position(k * period)
        assert abs(m.x - want[0]) < 1e-9 and abs(m.y - want[1]) < 1e-9, (k, m, want)
        assert k * period <= (m.stamp - epoch) * 4.0 + 1e-6, (k, m)
        ticks.append(k)
    assert ticks == sorted(set(ticks)) and 0 <= ticks[0] and ticks[-1] * period <= 8.0 + 1e-9
    moved = abs(msgs[-1].x - msgs[0].x) + abs(msgs[-1].y - msgs[0].y)
    assert moved > 0.0  # the path moves (0.5 m/s)


def test_the_centre_publisher_wants_a_key() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SWARMBAND_SWARM_KEY")}
    p = subprocess.run(
        [sys.executable, "-m", "swarmband", "center", "paper-circle"],
        capture_output=True, text=True, timeout=60, env=env,
    )  # fmt: skip
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "SWARMBAND_SWARM_KEY" in lines[0] and "Traceback" not in p.stderr
