"""``swarmband swarm``: a scenario as processes on this machine.

One agent process per robot, started when the robot joins and SIGKILLed when the scenario (or
``--kill``) has it fail; the centre publisher and the recorder in the launcher's own process;
an attacker process for ``--attack``. Zenoh runs in peer mode on loopback only: the launcher
listens on one port of 127.0.0.1, every process connects there, and gossip links the peers.

Nothing outlives the launcher: every child watches the launcher's pid and dies the moment it
ends, however it ends (:mod:`.lifeline`; the fork server and the resource tracker then end with
their last client), stops by itself at the scenario's end and at a wall-clock deadline, and is
terminated, then killed, when the launcher stops (the end, an error, Ctrl-C or SIGTERM).
Processes come from a fork server that imported the runtime once, so a joining robot starts in
milliseconds. Every session authenticates with the swarm key (:mod:`.session`).

A run ends in one of three ways: complete, interrupted (Ctrl-C, SIGTERM, ``stop()``: the
recorder stops first, so the agents' shutdown is no failure and the metrics are those of what
ran), or failed (a thread of the launcher, the recorder's or the centre publisher's, raised:
:attr:`SwarmRun.failure` says which and why, and what was recorded is kept).
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing as mp
import os
import random
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.runtime.accounting import Started, account
from swarmband.runtime.adapter import load_adapter
from swarmband.runtime.agent import AgentConfig, run_agent
from swarmband.runtime.attacker import Attacker
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.center import CenterPublisher
from swarmband.runtime.clock import SimClock, check_clock, steps_of
from swarmband.runtime.controller import supported
from swarmband.runtime.faults import Attack, Faults, Kill, Partition
from swarmband.runtime.lifeline import die_with
from swarmband.runtime.limits import check_pace
from swarmband.runtime.recorder import SwarmRecorder
from swarmband.runtime.session import open_session
from swarmband.sim import RunSpec
from swarmband.workflow import Prepared, RunResult

#: Wall seconds from the moment every founding agent's liveliness token is up to scenario time 0
#: (each announces its start pose 0.3 s before it).
LEAD = 1.0
#: Wall seconds the founding agents are given to come up once started, at most, per agent and
#: in all: time 0 is then set whoever is up (the rest start late, and runtime.json counts their
#: steps missed). 200 agents on 2 cores took minutes (a fixed 0.1 s each had them start late).
STARTUP_PER_AGENT = 0.5
STARTUP_BASE = 10.0
#: Wall seconds per founding agent for Zenoh's gossip to connect the agents to each other.
MESH_PER_AGENT = 0.1
#: Wall seconds a process is given to stop after SIGTERM before it is killed.
GRACE = 5.0


@dataclass(frozen=True)
class SwarmOptions:
    """How ``swarmband swarm`` runs a scenario.

    Attributes:
        time_scale: scenario seconds per wall second (1: real time).
        faults: what to inject.
        swarm: the swarm's name on Zenoh.
        port: the launcher's loopback port; None: a free one is tried at random.
        rate: every agent's control steps per scenario second; None: 1 / sim.dt.
        clock: "wall" (every process steps on the wall clock, at ``time_scale``) or "sim"
            (the launcher steps the swarm, :mod:`.clock`: no deadline is missed, the run
            takes what the machine needs, ``time_scale`` is unused).
        adapter: the vehicle every agent drives, ``MODULE:NAME`` as ``swarmband agent
            --adapter`` takes it, made in the agent's process for its robot; None: the
            scenario's vehicles, simulated.
        on_exit: called (in the launcher, from its loop on the wall clock) with a robot and
            its process's exit code the first time its agent is seen ended before the run
            is over (a real vehicle's stop, for an agent that could not send its own).
        mesh: on the wall clock too, every agent listens on a port of its own and connects
            to every agent running, as on the simulated clock, instead of relying on
            Zenoh's gossip for the links between agents (which, on a machine loaded with
            other processes, left some pairs of agents never hearing each other).
    """

    time_scale: float = 1.0
    faults: Faults = field(default_factory=Faults)
    swarm: str = "swarm"
    port: int | None = None
    rate: float | None = None
    clock: str = "wall"
    adapter: str | None = None
    on_exit: Callable[[int, int | None], None] | None = None
    mesh: bool = False

    def __post_init__(self) -> None:
        check_clock(self.clock)
        check_pace(self.time_scale, self.rate)


@dataclass
class SwarmRun:
    """What a swarm run produced: the run result (its trajectory recorded from the messages)
    and the runtime's own counters (``runtime.json`` in the run folder); ``failure``, for a run
    that failed, is one line saying what failed and why (None otherwise)."""

    result: RunResult
    runtime: dict[str, Any]
    failure: str | None = None
    error: BaseException | None = None  # the exception behind ``failure``, for a traceback


def _agent_process(
    spec: RunSpec, cfg: AgentConfig, key_file: str, launcher: int, go: tuple[Any, Any] | None,
    adapter: str | None = None,
) -> None:
    die_with(launcher)
    key = SwarmKey.from_file(key_file)

    def epoch(stop: threading.Event) -> float | None:
        """Scenario time 0 as the launcher sets it once every founding agent is up (an
        event and a shared double: no polling by hundreds of processes). The launcher sets
        it within its bound or stops the agents, and dies with none left behind."""
        if go is None:
            return None
        while not go[0].wait(0.2):
            if stop.is_set():
                return None
        return float(go[1].value)

    try:
        vehicle = None if adapter is None else load_adapter(adapter, spec, cfg.robot)
        run_agent(spec, cfg, key, vehicle, await_epoch=epoch)
    except InvalidInput:  # no session: its stats say why (open_error), runtime.json tells
        raise SystemExit(2) from None


def _attacker_process(
    swarm: str, n: int, key_file: str, connect: str, count: int, spread: float, at: float,
    seed: int, report: str, launcher: int,
) -> None:  # fmt: skip
    die_with(launcher)
    key = SwarmKey.from_file(key_file)
    # An insider (it holds the key): an outsider could not even connect (test_runtime_security).
    session = open_session(["tcp/127.0.0.1:0"], [connect], key=key, swarm=swarm)
    try:
        att = Attacker(session, swarm, n, key, seed)
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        # Listen first (a replay needs genuine messages) until the attack's wall time `at`,
        # however late this process started; then until linked to every robot and the
        # launcher (at most a second more).
        stop.wait(max(at - time.time(), 0.0))
        att.await_links(n + 1, stop, limit=1.0)
        sent = att.flood(count, spread, stop)
        Path(report).write_text(json.dumps(dict(sent)) + "\n", encoding="utf-8")
        att.close()
    finally:
        session.close()


#: Where a listening port is drawn from when the kernel's ephemeral range is unknown.
EPHEMERAL = (32768, 60999)


def _ephemeral_range() -> tuple[int, int]:
    """The ports the kernel hands to outgoing connections (Linux: ip_local_port_range)."""
    try:
        lo, hi = Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[:2]
        return int(lo), int(hi)
    except (OSError, ValueError):
        return EPHEMERAL


def _free_port() -> int:
    """A loopback port free now (an agent listens there; the simulated clock's agents connect
    to each other by it), drawn at random below the kernel's ephemeral range: a port from
    that range may be handed to some outgoing connection (of the agents' own dozens, on a
    busy machine) before the agent listens on it, and the agent would have no session."""
    lo, _ = _ephemeral_range()
    draw = random.SystemRandom()  # (not the run's seeded generator: two runs at once differ)
    for _ in range(64):
        port = draw.randrange(10_000, max(lo, 10_001))
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    with socket.socket() as s:  # every draw taken: any free port
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _context() -> Any:
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["swarmband.runtime.launch"])
    return ctx


def _open_hub(
    port: int | None, rng: np.random.Generator, key: SwarmKey, swarm: str
) -> tuple[Any, str]:
    """The launcher's session, listening on a loopback port."""
    tries = [port] if port is not None else [int(p) for p in rng.integers(20000, 60000, 20)]
    last: Exception | None = None
    for p in tries:
        endpoint = f"tcp/127.0.0.1:{p}"
        try:
            return open_session([endpoint], [], key=key, swarm=swarm), endpoint
        except InvalidInput as e:
            last = e
    raise InvalidInput(f"no loopback port to listen on ({last})")


class Launcher:
    """Runs one scenario as processes (see the module docstring)."""

    def __init__(self, plan: Prepared, options: SwarmOptions, workdir: Path) -> None:
        self.plan, self.opt, self.workdir = plan, options, workdir
        spec = plan.spec
        supported(spec)
        self.spec = spec
        self.n = spec.swarm.n
        f = with_scenario_faults(options.faults, plan)
        self.opt = options = replace(options, faults=f)
        self.loss = spec.comms.loss if f.loss is None else f.loss
        self.latency = spec.comms.latency if f.latency is None else f.latency
        for p in f.partitions:
            if max(p.group) >= self.n:
                raise InvalidInput(f"--partition: robots must be in 0..{self.n - 1}")
        self.rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 23]))
        self.procs: dict[int, Any] = {}
        self.killed: dict[int, tuple[float, str]] = {}
        self.log: list[str] = []
        self.pid = os.getpid()  # every child dies with this process
        self.failure: str | None = None
        self.error: BaseException | None = None
        self._ends = {}
        self._told: set[int] = set()  # the robots whose ended agent on_exit was told of

    def _wall(self, t: float) -> float:
        return self.epoch + t / self.opt.time_scale

    _sim_t = 0.0  # the simulated clock's scenario time (clock = "sim")
    _ends: dict[int, str]  # sim clock: each agent's endpoint
    _t_end = math.inf  # where the run stopped (scenario s)
    startup: dict[str, Any] | None = None  # how long the founding agents took to come up
    _go: tuple[Any, Any]  # an event and the epoch (a shared double): time 0 is set
    epoch: float  # the wall clock (Unix s) of scenario time 0
    _starting = 0.0  # when the founding agents began to be started (wall s)
    _clock: SimClock | None = None

    def now(self) -> float:
        if self.opt.clock == "sim":
            return self._sim_t
        return (time.time() - self.epoch) * self.opt.time_scale

    def _start_agent(self, ctx: Any, i: int, key_file: str, connect: str) -> None:
        spec, opt = self.spec, self.opt
        listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
        links: tuple[str, ...] = (connect,)
        if opt.clock == "sim" or opt.mesh:
            # Every agent connects to each one running (Zenoh retries these; a gossiped link
            # may never come up on a loaded machine, and peers do not forward for each other).
            links = (connect, *(self._ends[j] for j, p in sorted(self.procs.items())
                                if j in self._ends and j not in self.killed and p.is_alive()))
            self._ends[i] = f"tcp/127.0.0.1:{_free_port()}"
            listen = (self._ends[i],)
        cfg = AgentConfig(
            robot=i, swarm=opt.swarm, connect=links, listen=listen, epoch=self.epoch,
            time_scale=opt.time_scale, rate=opt.rate, loss=self.loss, latency=self.latency,
            partitions=opt.faults.partitions, clock=opt.clock,
            deadline=None if opt.clock == "sim" else self._wall(spec.duration) + 20.0,
            stats=self.workdir / f"agent-{i}.json", seed=spec.seed,
            start=float(spec.swarm.membership.join_time[i]),
        )  # fmt: skip
        go = None if opt.clock == "sim" else self._go
        p = ctx.Process(
            target=_agent_process, args=(spec, cfg, key_file, self.pid, go, opt.adapter),
            name=f"agent-{i}",
        )
        p.start()
        self.procs[i] = p

    def _sim_loop(
        self, ctx: Any, key_file: str, endpoint: str, clock: SimClock, recorder: SwarmRecorder,
        center: CenterPublisher, stop: Callable[[], bool] | None,
        progress: Callable[[float, float], None] | None, attackers: list[Any],
    ) -> None:
        """The run on the simulated clock (:mod:`.clock`): tick k goes out when every live
        agent has acknowledged step k and hears the others; joins, the scenario's failures,
        ``--kill`` and ``--attack`` happen at their step, the record is taken at each
        recorded step from the poses acknowledged."""
        spec, opt, n = self.spec, self.opt, self.n
        period = clock.period
        last = steps_of(spec.duration, period)
        membership = spec.swarm.membership
        lead = math.ceil(1.0 / period)  # a joiner's process starts a scenario second early
        kills = sorted(opt.faults.kills, key=lambda k: k.time)
        attacks = sorted(opt.faults.attacks, key=lambda a: a.time)
        every = spec.dt * max(spec.record_every, 1)
        next_record, shown = 0.0, 0.0
        state = np.zeros((n, 4))
        state[:, :2] = spec.swarm.init_pos
        state[:, 2] = spec.swarm.init_heading

        for k in range(last + 1):
            t = self._sim_t = k * period
            soon = membership.active((k + lead) * period) | membership.active(t)
            for i in np.nonzero(soon)[0].tolist():
                if i not in self.procs:
                    self._start_agent(ctx, i, key_file, endpoint)
            sure = clock.unsure is None
            for i in clock.wait(k, self._live, stop):
                a = clock.acks.get(i)
                if a is None or a.step < k:
                    self._kill(i, t, f"no acknowledgement of step {k} in time")
            if sure and clock.unsure is not None:
                self.log.append(f"t = {t:.2f} s: the simulated clock went on {clock.unsure}")
            if self._failed(recorder, center):
                return
            for i in sorted(self.procs):
                if membership.fail_time[i] <= t + 1e-9:
                    self._kill(i, t, "the scenario's failure")
            while kills and kills[0].time <= t + 1e-9:
                self._kill_share(kills.pop(0), t)
            while attacks and attacks[0].time <= t + 1e-9:
                self._start_attacker(ctx, attacks.pop(0), key_file, endpoint, attackers, 0.5)
            if k == last or t + 1e-9 >= next_record:
                alive = self._live()
                active = np.zeros(n, dtype=bool)
                for i, a in list(clock.acks.items()):
                    if a.step <= k:  # a joiner's first acknowledgement is of a later step
                        state[i] = (a.x, a.y, a.heading, a.speed)
                        active[i] = i in alive and a.step == k
                recorder.record(t, state, active)
                while next_record <= t + 1e-9:
                    next_record += every
            if k == last:
                clock.tick(last)  # the end: the final step is recorded
                if progress is not None:
                    progress(t, spec.duration)
                return
            center.publish_due(t)
            clock.tick(k)
            if progress is not None and time.monotonic() >= shown:
                shown = time.monotonic() + 0.05
                progress(t, spec.duration)

    def _await_starters(
        self, starters: list[int], recorder: SwarmRecorder, center: CenterPublisher,
        stop: Callable[[], bool] | None,
    ) -> None:  # fmt: skip
        """Set scenario time 0 :data:`LEAD` seconds after every founding agent's liveliness
        token is up (or its process is gone), or after :data:`STARTUP_BASE` plus
        :data:`STARTUP_PER_AGENT` each at the most, and tell every agent (each waits for it
        once its own token is up). Starting the processes is not bounded: on a loaded machine
        it is the slow part (200 agents on 2 cores: minutes)."""
        begun, want = time.time(), set(starters)
        latest = begun + STARTUP_BASE + STARTUP_PER_AGENT * len(want)
        up: set[int] = set()
        while True:
            if stop is not None and stop():
                raise KeyboardInterrupt
            up = want & recorder.tokens
            if up | {i for i in want - up if not self.procs[i].is_alive()} == want:
                break
            if time.time() >= latest:
                break
            time.sleep(0.05)
        # Never sooner than LEAD plus MESH_PER_AGENT each from the first start: tokens seen
        # by the launcher are not yet every agent connected to every other.
        self.epoch = max(time.time(), self._starting + MESH_PER_AGENT * len(want)) + LEAD
        self.startup = {
            "agents": len(want), "tokens_up": len(up),
            "start_s": round(begun - self._starting, 3), "wait_s": round(time.time() - begun, 3),
        }  # fmt: skip
        recorder.epoch = center.epoch = self.epoch
        self._go[1].value = self.epoch
        self._go[0].set()

    def _live(self) -> set[int]:
        """The agents running that no failure or ``--kill`` has ended."""
        return {i for i, p in self.procs.items() if i not in self.killed and p.is_alive()}

    def _kill_share(self, kill: Kill, t: float) -> None:
        """``--kill``: SIGKILL its share of the running agents, drawn with the run's seed."""
        running = sorted(self._live())
        m = round(kill.fraction * len(running))
        for i in sorted(self.rng.choice(running, size=m, replace=False).tolist()):
            self._kill(int(i), t, f"--kill {kill.fraction:.0%}@{kill.time:g}")

    def _start_attacker(
        self, ctx: Any, attack: Attack, key_file: str, endpoint: str, attackers: list[Any],
        wait: float,
    ) -> None:  # fmt: skip
        """``--attack``: a process that listens for ``wait`` wall seconds (a replay needs
        genuine messages), then sends its bad messages over the attack's spread."""
        k = len(attackers)
        scale = 1.0 if self.opt.clock == "sim" else self.opt.time_scale  # scenario s per s
        pr = ctx.Process(
            target=_attacker_process,
            args=(self.opt.swarm, self.n, key_file, endpoint, attack.count,
                  attack.spread / scale, time.time() + wait, self.spec.seed + k,
                  str(self.workdir / f"attacker-{k}.json"), self.pid),
            name="attacker",
        )  # fmt: skip
        pr.start()
        attackers.append(pr)
        self.log.append(f"t = {attack.time:.2f} s: attack of {attack.count} of each bad kind")

    def _kill(self, i: int, t: float, why: str) -> None:
        p = self.procs.get(i)
        if p is None or not p.is_alive() or i in self.killed:
            return
        os.kill(p.pid, signal.SIGKILL)
        self.killed[i] = (t, why)
        self.log.append(f"t = {t:.2f} s: robot {i} killed ({why})")

    def run(
        self,
        stop: Callable[[], bool] | None = None,
        progress: Callable[[float, float], None] | None = None,
    ) -> SwarmRun:
        """Run the scenario; on ``stop()`` (checked every 50 ms) or KeyboardInterrupt, stop
        every process and keep what was recorded (marked interrupted). ``progress`` is
        called every 50 ms with (scenario time reached, scenario duration), in seconds."""
        spec, opt, n = self.spec, self.opt, self.n
        key = SwarmKey.generate()
        key_file = self.workdir / "swarm.key"
        key.write_file(key_file)  # mode 600, in the launcher's private temporary folder
        ctx = _context()
        hub, endpoint = _open_hub(opt.port, self.rng, key, opt.swarm)
        starters = [i for i in range(n) if spec.swarm.membership.join_time[i] <= 0]
        # The fork server imports the runtime once, before the clock starts.
        warm = ctx.Process(target=die_with, args=(self.pid,), name="warm-up")
        warm.start()
        warm.join(timeout=60.0)
        # For now: scenario time 0 is set when the founding agents are up (_await_starters).
        self._starting = time.time()
        self.epoch = self._starting + LEAD + STARTUP_BASE + STARTUP_PER_AGENT * len(starters)
        self._go = (ctx.Event(), ctx.Value("d", self.epoch))
        sim = opt.clock == "sim"
        recorder = SwarmRecorder(
            hub, spec, opt.swarm, key, self.epoch, opt.time_scale, self.now if sim else None
        )
        center = CenterPublisher(hub, spec, opt.swarm, key, self.epoch, opt.time_scale, sim=sim)
        interrupted = False
        attackers: list[Any] = []
        # Interrupted: the recorder takes no sample from the moment it is asked to stop.
        recorder.stopping = (lambda: False) if stop is None else stop
        try:
            try:
                for i in starters:
                    self._start_agent(ctx, i, str(key_file), endpoint)
                if not sim:
                    self._await_starters(starters, recorder, center, stop)
            finally:  # started whatever happens: stopping them below expects them running
                recorder.start()
                center.start()
            if sim:  # the launcher steps the swarm
                period = 1.0 / opt.rate if opt.rate is not None else spec.dt
                clock = SimClock(hub, opt.swarm, key, n, period)
                self._clock = clock
                self._sim_loop(ctx, str(key_file), endpoint, clock, recorder, center, stop,
                               progress, attackers)  # fmt: skip
            else:
                self._wall_loop(ctx, str(key_file), endpoint, recorder, center, stop, progress,
                                attackers)  # fmt: skip
        except KeyboardInterrupt:
            interrupted = True
            self.log.append(f"interrupted at t = {max(self.now(), 0.0):.2f} s")
        except Exception as err:  # the launcher's own loop: the run fails, what ran is kept
            self._fail("the launcher", err)
        finally:
            self._t_end = self.now()  # the agents' steps were due until here
            # The recording ends first: the agents' shutdown is neither recorded nor a failure.
            recorder.finish()
            center.close()
            self._stop_all([*self.procs.values(), *attackers])
            recorder.close()
            hub.close()
            with contextlib.suppress(OSError):
                key_file.unlink()
        self._failed(recorder, center)  # a failure while stopping counts too
        return self._result(recorder, interrupted)

    def _wall_loop(
        self, ctx: Any, key_file: str, endpoint: str, recorder: SwarmRecorder,
        center: CenterPublisher, stop: Callable[[], bool] | None,
        progress: Callable[[float, float], None] | None, attackers: list[Any],
    ) -> None:  # fmt: skip
        """The run on the wall clock, every 50 ms until half a second past its end: joins
        (a second early), the scenario's failures, ``--kill`` and ``--attack`` (two scenario
        seconds early: the attacker listens first) happen at their time."""
        spec, opt, n = self.spec, self.opt, self.n
        join = spec.swarm.membership.join_time
        fail = spec.swarm.membership.fail_time
        pending = sorted((float(join[i]), i) for i in range(n) if join[i] > 0)
        deaths = sorted((float(fail[i]), i) for i in range(n) if math.isfinite(fail[i]))
        kills = sorted(opt.faults.kills, key=lambda k: k.time)
        attacks = sorted(opt.faults.attacks, key=lambda a: a.time)
        end_wall = self._wall(spec.duration) + 0.5
        while time.time() < end_wall:
            if stop is not None and stop():
                raise KeyboardInterrupt
            if self._failed(recorder, center):
                break
            t = self.now()
            if progress is not None:
                progress(min(max(t, 0.0), spec.duration), spec.duration)
            # A joiner's process starts a second early and waits for its join time.
            lead = 1.0 * opt.time_scale
            while pending and pending[0][0] - lead <= t:
                self._start_agent(ctx, pending.pop(0)[1], key_file, endpoint)
            while deaths and deaths[0][0] <= t:
                self._kill(deaths.pop(0)[1], t, "the scenario's failure")
            while kills and kills[0].time <= t:
                self._kill_share(kills.pop(0), t)
            while attacks and attacks[0].time <= t + 2.0 * opt.time_scale:
                a = attacks.pop(0)
                wait = max(self._wall(a.time) - time.time(), 0.0)
                self._start_attacker(ctx, a, key_file, endpoint, attackers, wait)
            self._tell_exits()
            time.sleep(0.05)

    def _tell_exits(self) -> None:
        """``on_exit`` for each agent newly seen ended."""
        if self.opt.on_exit is None:
            return
        for i, p in list(self.procs.items()):
            if i not in self._told and not p.is_alive():
                self._told.add(i)
                self.opt.on_exit(i, p.exitcode)

    def _fail(self, what: str, err: BaseException) -> None:
        if self.failure is not None:
            return
        self.error = err
        self.failure = f"{what} failed: {type(err).__name__}: {' '.join(str(err).split())}"
        self.log.append(f"failed at t = {max(self.now(), 0.0):.2f} s: {self.failure}")

    def _failed(self, recorder: SwarmRecorder, center: CenterPublisher) -> bool:
        """Whether the run has failed: the launcher, the recorder's thread or callbacks, or
        the centre publisher's thread raised (the first failure is kept)."""
        for what, err in (("the recorder", recorder.error), ("the centre publisher", center.error)):
            if err is not None:
                self._fail(what, err)
        return self.failure is not None

    def _stop_all(self, procs: list[Any]) -> None:
        for p in procs:
            if p.is_alive():
                with contextlib.suppress(OSError):
                    p.terminate()
        end = time.time() + GRACE
        for p in procs:
            p.join(timeout=max(end - time.time(), 0.0))
        for p in procs:
            if p.is_alive():
                with contextlib.suppress(OSError):
                    p.kill()
                p.join(timeout=GRACE)

    def _result(self, recorder: SwarmRecorder, interrupted: bool) -> SwarmRun:
        spec = self.spec
        stats: dict[int, dict[str, Any]] = {}
        for i in self.procs:
            f = self.workdir / f"agent-{i}.json"
            if f.is_file():
                with contextlib.suppress(ValueError, OSError):
                    stats[i] = json.loads(f.read_text(encoding="utf-8"))
        join, end = spec.swarm.membership.join_time, min(spec.duration, self._t_end)
        started = [
            Started(i, p.exitcode, float(join[i]), end, killed=i in self.killed)
            for i, p in self.procs.items()
        ]
        period = 1.0 / self.opt.rate if self.opt.rate is not None else spec.dt
        m = spec.swarm.membership
        clean = (  # every robot there throughout, on perfect links, for a broadcast or two
            bool(np.all(m.join_time <= 0)) and not np.any(np.isfinite(m.fail_time))
            and not self.killed and not self.opt.faults.partitions and self.loss == 0.0
            and end >= 2.0 * max(spec.comms.period, spec.dt) + 1.0
        )  # fmt: skip
        acc = account(started, stats, None if self.opt.clock == "sim" else period, clean)
        agents = acc["agents"]
        meta = spec.run_meta()
        log = sorted(
            [*recorder.log, *self.log], key=lambda s: float(s.split()[2]) if s[:4] == "t = " else 0
        )
        meta.update(
            seed=spec.seed, dt=spec.dt, record_every=spec.record_every, log=log,
            interrupted=interrupted or self.failure is not None, steps_done=recorder.rec.count,
            runtime="processes",
        )  # fmt: skip
        if self.failure is not None:
            meta["failed"] = self.failure  # metrics.json's status: "failed"
        degraded = acc.get("degraded")
        if degraded:
            meta["degraded"] = degraded  # metrics.json's status: "degraded", unless worse
            log.append(f"degraded: {degraded}")
        traj = recorder.trajectory(meta)
        drops: dict[str, int] = {}
        for a in agents.values():
            for k, v in a.get("drops", {}).items():
                drops[k] = drops.get(k, 0) + int(v)
        sent: dict[str, int] = {}
        for f in sorted(self.workdir.glob("attacker-*.json")):
            with contextlib.suppress(ValueError, OSError):
                for k, v in json.loads(f.read_text(encoding="utf-8")).items():
                    sent[k] = sent.get(k, 0) + int(v)
        status = "failed" if self.failure else "interrupted" if interrupted else "complete"
        if status == "complete" and degraded:
            status = "degraded"
        runtime = {
            "status": status,
            **({"failure": self.failure} if self.failure else {}),
            **({"degraded": degraded} if degraded else {}),
            "processes": acc["processes"],
            "agents_reported": acc["agents_reported"],
            "agents_unaccounted": acc["agents_unaccounted"],
            **({"startup": self.startup} if self.startup is not None else {}),
            "time_scale": self.opt.time_scale,
            "clock": self.opt.clock,
            **({"sim_clock": self._clock.report()} if self._clock is not None else {}),
            "faults": _faults_doc(self.opt.faults, self.loss, self.latency),
            "killed": {str(i): {"t": t, "why": w} for i, (t, w) in self.killed.items()},
            "control_steps": acc["control_steps"],
            "deadlines_missed": acc["deadlines_missed"],
            "steps_missed": acc["steps_missed"],
            "deadline_miss_fraction": acc["deadline_miss_fraction"],
            "drops": drops,
            "attack_sent": sent,
            "recorder": {
                "messages": dict(recorder.messages),
                **recorder.inbox.report(),
                **recorder.report(),
            },
            "agents": agents,
        }
        result = RunResult(self.plan.loaded, spec, traj, list(log))
        return SwarmRun(result, runtime, self.failure, self.error)


def with_scenario_faults(faults: Faults, plan: Prepared) -> Faults:
    """``faults`` (the command line's) plus those of the scenario's ``[faults]`` section."""
    sec = plan.loaded.scenario.faults
    if sec is None:
        return faults
    n = plan.spec.swarm.n
    return replace(
        faults,
        kills=(*(Kill.parse(k) for k in sec.kill), *faults.kills),
        partitions=(*(Partition.parse(p, n) for p in sec.partition), *faults.partitions),
        attacks=(*(Attack.parse(a) for a in sec.attack), *faults.attacks),
    )


def _faults_doc(f: Faults, loss: float, latency: float) -> dict[str, Any]:
    return {
        "kills": [asdict(k) for k in f.kills],
        "loss": loss,
        "latency": latency,
        "partitions": [
            {"robots": sorted(p.group), "start": p.start, "end": p.end} for p in f.partitions
        ],
        "attacks": [asdict(a) for a in f.attacks],
    }


def run_swarm(
    plan: Prepared,
    options: SwarmOptions | None = None,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> SwarmRun:
    """Run a prepared scenario as processes (see the module docstring); ``progress`` is
    called every 50 ms with (scenario time reached, duration), in seconds.

    Raises:
        InvalidInput: what the runtime does not run (a convoy escort), a
            partition naming robots the scenario lacks, no loopback port to listen on.
    """
    opt = options if options is not None else SwarmOptions()
    with tempfile.TemporaryDirectory(prefix="swarmband-") as tmp:
        os.chmod(tmp, 0o700)
        return Launcher(plan, opt, Path(tmp)).run(stop, progress)


__all__ = ["SwarmOptions", "SwarmRun", "run_swarm", "with_scenario_faults"]
