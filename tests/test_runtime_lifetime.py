"""How a swarm of processes ends: nothing outlives a killed launcher, and an interrupted run
keeps the metrics of what ran without taking its own shutdown for robot failures.

Each test runs ``swarmband swarm`` in a session of its own (loopback only) and kills that whole
session in its ``finally``, so that no process is left behind whatever the outcome.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("zenoh") is None, reason="the process runtime needs eclipse-zenoh"
)

#: The most seconds every process of a swarm may take to go once its launcher is SIGKILLed.
#: The requirement is 2 s and the children wake on a pidfd at once (measured well under a
#: second); the margin is for two busy CI cores.
GONE_WITHIN = 5.0


def _session(sid: int) -> dict[int, tuple[int, str, bytes]]:
    """pid -> (parent pid, state, command line) of every live (not zombie) process of session
    ``sid``."""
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
        if int(rest[3]) == sid and rest[0] not in ("Z", "X"):
            out[int(d.name)] = (int(rest[1]), rest[0], cmd[:120])
    return out


def _agents_running(launcher: int, n: int) -> bool:
    """Whether ``n`` agents run: processes of the launcher's session that are neither the
    launcher nor one of its own children (the fork server, the resource tracker)."""
    procs = _session(launcher)
    return sum(1 for pid, row in procs.items() if pid != launcher and row[0] != launcher) >= n


def _start(tmp_path: Path, *args: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "swarmband", "swarm", "paper-circle", "--out",
           str(tmp_path / "run"), "--no-figures", *args]  # fmt: skip
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"}, start_new_session=True,
    )  # fmt: skip


def _wait_for_agents(proc: subprocess.Popen[str], n: int) -> None:
    deadline = time.monotonic() + 60.0
    while not _agents_running(proc.pid, n):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the agents never started"
        time.sleep(0.05)


def _kill_session(proc: subprocess.Popen[str]) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.communicate(timeout=10)


def test_nothing_outlives_a_sigkilled_launcher(tmp_path: Path) -> None:
    proc = _start(tmp_path, "--set", "sim.duration=120")
    try:
        _wait_for_agents(proc, 10)
        before = _session(proc.pid)
        assert len(before) >= 13  # the launcher, its fork server and tracker, ten agents
        os.kill(proc.pid, signal.SIGKILL)
        t0 = time.monotonic()
        proc.wait(timeout=10)
        deadline = t0 + 15.0
        while _session(proc.pid):  # what remains of the launcher's session
            assert time.monotonic() < deadline, _session(proc.pid)
            time.sleep(0.02)
        took = time.monotonic() - t0
    finally:
        _kill_session(proc)
    assert took < GONE_WITHIN, f"the swarm's processes took {took:.2f} s to go"


def test_sigterm_keeps_the_metrics_and_is_no_robot_failure(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = _start(tmp_path, "--set", "sim.duration=60", "--time-scale", "2")
    try:
        _wait_for_agents(proc, 10)
        # Scenario time runs with the wall clock: t = 0 comes about 2 s after the agents (1 s
        # plus 0.1 s an agent), and x2 makes 5 wall seconds t = 6 s, several recorded steps.
        stop_at = time.monotonic() + 5.0
        while time.monotonic() < stop_at:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=30)
    finally:
        _kill_session(proc)
    assert proc.returncode == 143, stderr
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["status"] == "interrupted"
    assert doc["duration_simulated"] >= 2.0
    # The metrics of what ran (at its last recorded step every robot is still in the record;
    # a stop recorded after the agents went made them NaN, null in the file).
    for k in ("band_fraction_final", "spacing_cv", "min_separation_all", "front_fraction"):
        assert doc[k] is not None and math.isfinite(doc[k]), (k, doc)
    assert 0.0 <= doc["band_fraction_final"] <= 1.0
    assert not [line for line in doc["log"] if "failed" in line], doc["log"]
    rt = json.loads((out / "runtime.json").read_text(encoding="utf-8"))
    assert rt["status"] == "interrupted"
    assert len(rt["agents"]) == 10
    # An agent killed before it could report (a busy machine) has no failures to show.
    noticed = {i: a["failures_noticed"] for i, a in rt["agents"].items()
               if a.get("failures_noticed")}  # fmt: skip
    assert not noticed, noticed

