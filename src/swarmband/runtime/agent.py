"""One robot as one process: ``swarmband agent``.

Every control period the agent reads its pose from its vehicle adapter, takes the messages
that have arrived (through its :class:`~.link.Link`, then its :class:`~.inbox.Inbox`), decides
with :class:`~.controller.RobotController` (the simulator's functions), drives, and broadcasts
its state at the comms period. Membership needs no coordinator: a member is one whose
liveliness token is up and who was heard within the comms timeout (Table III); a failure is
noticed by whichever of the two ends first, and every agent re-chooses the formation from the
members it believes alive.

Time: under the wall clock (the default), scenario time ``t = (wall clock - epoch) *
time_scale``; the launcher gives every agent the same epoch. Under the simulated clock
(``clock = "sim"``, :mod:`.clock`) the agent takes step k when the launcher's tick k comes and
its peers' step-k broadcasts have arrived, and acknowledges it: the simulator's step, over
Zenoh. Every loop ends: at the scenario's duration, at ``deadline`` (wall clock) or when the
simulated clock has been silent for :data:`~.clock.CLOCK_SILENCE` seconds, or on SIGTERM /
SIGINT.
"""

from __future__ import annotations

import json
import math
import os
import resource
import secrets
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarmband.errors import InvalidInput
from swarmband.runtime.adapter import Pose, SimulatedVehicle, VehicleAdapter
from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.clock import (
    CLOCK_SILENCE,
    RESEND,
    block_publisher,
    broadcast_due,
    check_clock,
    digest,
    steps_of,
)
from swarmband.runtime.controller import CenterFix, RobotController
from swarmband.runtime.inbox import Inbox
from swarmband.runtime.limits import check_latency, check_loss, check_pace
from swarmband.runtime.link import CENTER, Link
from swarmband.runtime.messages import (
    BadMessage,
    CenterState,
    ClockTick,
    RobotState,
    StepAck,
    ack_key,
    alive_key,
    alive_pattern,
    decode,
    encode,
    robot_of_key,
    state_key,
    swarm_pattern,
)
from swarmband.runtime.session import open_session
from swarmband.scenarios.faults import Partition
from swarmband.sim import RunSpec
from swarmband.sim.events import clear_spot


@dataclass(frozen=True)
class AgentConfig:
    """How one agent runs.

    Attributes:
        robot: its id in the scenario.
        swarm: the swarm's name (the key expressions' second part).
        connect, listen: Zenoh endpoints (the launcher's, on loopback, for ``swarmband swarm``).
        epoch: wall-clock time (s since 1970) of scenario time 0; None: now.
        time_scale: scenario seconds per wall-clock second (> 0).
        rate: control steps per scenario second; None: 1 / sim.dt.
        loss, latency, partitions: the radio faults injected on reception (:mod:`.link`).
        deadline: wall-clock time at which the agent stops whatever happens; None: the
            scenario's end plus 30 s.
        stats: where to write the agent's counters (JSON) when it stops; None: nowhere.
        start: scenario time (s) of its first control step (a member that joins later).
        seed: the seed of its GPS noise and losses (with the robot id).
        clock: "wall" (step on the wall clock) or "sim" (on the launcher's ticks, :mod:`.clock`;
            ``epoch`` and ``time_scale`` are then unused).
    """

    robot: int
    swarm: str = "swarm"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    epoch: float | None = None
    time_scale: float = 1.0
    rate: float | None = None
    loss: float = 0.0
    latency: float = 0.0
    partitions: tuple[Partition, ...] = ()
    deadline: float | None = None
    stats: Path | None = None
    seed: int = 0
    start: float = 0.0
    clock: str = "wall"

    def __post_init__(self) -> None:
        check_clock(self.clock)
        check_pace(self.time_scale, self.rate)
        check_loss(self.loss)
        check_latency(self.latency)


@dataclass
class AgentStats:
    """What an agent counted while it ran (written to ``stats`` as JSON)."""

    robot: int
    steps: int = 0
    deadlines_missed: int = 0
    broadcasts: int = 0
    link_dropped: int = 0
    drops: dict[str, int] = field(default_factory=dict)
    accepted: int = 0
    failures_noticed: list[tuple[int, float, str]] = field(default_factory=list)
    cpu_s: float = 0.0
    max_rss_mb: float = 0.0
    pss_mb: float = math.nan  # its share of memory at the end (pages shared with the fork
    # server counted once among the processes that share them); Linux only
    ended: str = ""
    copies: int = 0  # sim clock: states received again (sent again while a barrier waited)
    late_states: int = 0  # sim clock: peers' states of a step not in when it was taken
    placed: list[float] | None = None  # where a joiner appeared instead of its start: x, y, t
    tokens_ignored: int = 0  # liveliness tokens of ids outside the swarm
    # Scenario time by which it had heard every other robot once (None: it never did). Until
    # then a replay of a robot it has not heard is new to it, so accepted: no receiver can
    # tell a replayed message from a late one of a sender it has no newer message of.
    heard_all_at: float | None = None
    open_error: str | None = None  # why its Zenoh session could not be opened
    close_error: str | None = None  # what failed while its token and session were closed
    halt_error: str | None = None  # what failed when its vehicle was told to stop


class Membership:
    """Who this agent believes alive: liveliness token up and heard within the timeout."""

    def __init__(self, me: int, timeout: float) -> None:
        self.me = me
        self.timeout = timeout
        self.tokens: set[int] = set()
        self.believed: set[int] = set()

    def token(self, robot: int, up: bool) -> None:
        if up:
            self.tokens.add(robot)
        else:
            self.tokens.discard(robot)

    def alive(self, heard_at: dict[int, float], now: float) -> set[int]:
        """The members (self excluded) believed alive at scenario time ``now``, from when each
        was last heard (scenario s)."""
        return {
            j for j, at in heard_at.items()
            if j != self.me and j in self.tokens and now - at <= self.timeout
        }  # fmt: skip


class Agent:
    """One robot: its controller, vehicle, radio and Zenoh session.

    Args:
        spec: the scenario's run (the same for every agent of the swarm).
        cfg: how it runs.
        key: the swarm key its messages are signed with.
        vehicle: its vehicle; None: the scenario's simulated vehicle.
    """

    def __init__(
        self, spec: RunSpec, cfg: AgentConfig, key: SwarmKey, vehicle: VehicleAdapter | None = None
    ) -> None:
        self.spec, self.cfg, self.key = spec, cfg, key
        self.controller = RobotController(spec, cfg.robot)
        ss = np.random.SeedSequence([cfg.seed, cfg.robot, 11])
        gps_rng, link_rng = (np.random.default_rng(s) for s in ss.spawn(2))
        self.vehicle: VehicleAdapter = vehicle if vehicle is not None else SimulatedVehicle(
            spec.swarm.fleet, cfg.robot, self.controller.start_pose(), spec.comms.gps_sigma,
            gps_rng,
        )  # fmt: skip
        self.link = Link(cfg.robot, cfg.loss, cfg.latency, cfg.partitions, link_rng)
        sw = spec.swarm
        self.sim = cfg.clock == "sim"
        self._t = 0.0  # sim clock: the scenario time of the step reached
        # Stamps are the sender's clock: scenario seconds under the simulated one.
        clock = (lambda: self._t) if self.sim else time.time
        self.inbox = Inbox(key, swarm=cfg.swarm, max_robots=sw.n, clock=clock)
        # Ticks and acknowledgements (sim clock): bookkeeping, not radio, so no link.
        self.control = Inbox(key, swarm=cfg.swarm, max_robots=sw.n, clock=clock)
        self._cond = threading.Condition()
        self._ticks: deque[ClockTick] = deque()
        self._peers: set[int] = set()  # robots whose acknowledgements it has heard
        self._gone: set[int] = set()  # robots whose liveliness token it saw withdrawn
        self._sent_at: dict[int, float] = {}  # each peer's newest state stamp (sim clock)
        self._state_bytes: tuple[int, bytes] | None = None  # its newest state, with its step
        self._due = np.zeros(0, dtype=bool)  # the broadcast steps (sim clock)
        self._pub: Any = None
        self._active: tuple[int, np.ndarray] = (-1, np.zeros(0, dtype=bool))  # step, who
        self.members = Membership(cfg.robot, spec.comms.timeout)
        self.stats = AgentStats(cfg.robot)
        self.epoch = cfg.epoch if cfg.epoch is not None else time.time()
        self.period = 1.0 / cfg.rate if cfg.rate is not None else spec.dt  # scenario s
        self.stop = threading.Event()
        self._arrived: deque[tuple[float, bytes, str]] = deque()
        self._tokens: deque[tuple[int, bool]] = deque()
        self._heard_at: dict[int, float] = {}  # scenario time of the last accepted state
        self._heard: dict[int, tuple[float, float, float]] = {}
        self._center: CenterFix | None = None
        self._incarnation = secrets.randbits(64)
        self._seq = 0

    # -- time -------------------------------------------------------------------------

    def now(self) -> float:
        """Scenario time (s)."""
        return (time.time() - self.epoch) * self.cfg.time_scale

    def _wall(self, t: float) -> float:
        return self.epoch + t / self.cfg.time_scale

    # -- Zenoh callbacks (Zenoh's threads: they only queue) ---------------------------

    def _on_sample(self, sample: Any) -> None:
        payload, key = bytes(sample.payload.to_bytes()), str(sample.key_expr)
        if not self.sim:
            self._arrived.append((self.now(), payload, key))
            return
        if key.endswith(("/clock", "/ack")):
            msg = self.control.accept(payload, key)
            with self._cond:
                if isinstance(msg, ClockTick):
                    self._ticks.append(msg)
                elif isinstance(msg, StepAck) and msg.robot != self.cfg.robot:
                    self._peers.add(msg.robot)
                self._cond.notify_all()
            return
        with self._cond:
            self._arrived.append((self._t, payload, key))
            self._cond.notify_all()

    def _on_token(self, sample: Any) -> None:
        rid = robot_of_key(str(sample.key_expr))
        if rid is not None and 0 <= rid < self.spec.swarm.n:  # a token is a hint, not proof
            self._tokens.append((rid, str(sample.kind).endswith("PUT")))
            if self.sim:
                with self._cond:
                    self._cond.notify_all()
        else:
            self.stats.tokens_ignored += 1

    # -- one control step ---------------------------------------------------------------

    def _intake(self) -> None:
        """Tokens and arrived messages into the membership and the radio link."""
        while self._tokens:
            rid, up = self._tokens.popleft()
            self.members.token(rid, up)
            if up:
                self._gone.discard(rid)
            else:
                self._gone.add(rid)
        while self._arrived:
            at, payload, key = self._arrived.popleft()
            sender = robot_of_key(key)
            if self.sim:  # it arrived when it was sent: the stamp of the sender's step
                at, again = self._peek(payload, sender, at)
                if again:  # a copy sent again while the barrier waited: the first counts
                    self.stats.copies += 1
                    continue
            self.link.offer(at, CENTER if sender is None else sender, payload, key)

    def _peek(self, payload: bytes, sender: int | None, at: float) -> tuple[float, bool]:
        """Under the sim clock: a genuine message's stamp (its sender's step; a state's is
        noted), else ``at``; and whether it is a state of a step already had from that
        sender (a copy). The inbox judges it again when the link delivers it."""
        try:
            msg = decode(payload, self.key)
        except BadMessage:
            return at, False
        if not isinstance(msg, RobotState | CenterState) or not math.isfinite(msg.stamp):
            return at, False
        if isinstance(msg, RobotState) and msg.robot == sender:
            had = self._sent_at.get(sender, -math.inf)
            if msg.stamp <= had:
                return msg.stamp, True
            self._sent_at[sender] = msg.stamp
        return msg.stamp, False

    def _receive(self, t: float) -> None:
        self._intake()
        for payload, key in self.link.deliver(t):
            msg = self.inbox.accept(payload, key)
            if isinstance(msg, RobotState) and msg.robot != self.cfg.robot:
                self._heard_at[msg.robot] = t
                everyone = len(self._heard_at) >= self.spec.swarm.n - 1
                if everyone and self.stats.heard_all_at is None:
                    self.stats.heard_all_at = t
                self._heard[msg.robot] = (msg.x, msg.y, msg.heading)
            elif isinstance(msg, CenterState):
                self._center = CenterFix(msg.x, msg.y, msg.phi, msg.vx, msg.vy)

    def _believed(self, t: float) -> dict[int, tuple[float, float, float]]:
        alive = self.members.alive(self._heard_at, t)
        for j in sorted(self.members.believed - alive):
            if self.stop.is_set():  # the swarm is being stopped: a peer's leaving is no failure
                break
            why = "liveliness lost" if j not in self.members.tokens else "timeout"
            self.stats.failures_noticed.append((j, round(t, 3), why))
        self.members.believed = alive
        return {j: self._heard[j] for j in alive}

    def _broadcast(self, pub: Any, t: float, step: int | None = None) -> None:
        p = self.vehicle.pose()
        self._seq += 1
        stamp = t if self.sim else time.time()
        msg = RobotState(
            self.cfg.robot, self._incarnation, self._seq, stamp, p.x, p.y, p.heading, p.speed
        )
        data = encode(msg, self.key)
        pub.put(data)
        self.stats.broadcasts += 1
        if step is not None:  # sim clock: sent again while the barrier waits (_next_tick)
            self._state_bytes = (step, data)

    #: Called once its liveliness token is up, with its stop event: the epoch its launcher
    #: chose when every founding member was up (None: keep ``cfg.epoch``). Scenario time 0
    #: set before hundreds of agents have their sessions is passed by the time they do.
    await_epoch: Callable[[threading.Event], float | None] | None = None

    def run(self) -> AgentStats:
        """Run until the scenario's end, the deadline, or a stop; the stats."""
        cfg, spec = self.cfg, self.spec
        if self.stop.is_set():  # stopped before it began: no session to open and close
            self.stats.ended = "stopped"
            self._halt()
            return self._finish()
        if cfg.deadline is not None:
            deadline = cfg.deadline
        else:
            deadline = math.inf if self.sim else self._wall(spec.duration) + 30.0
        try:
            session = open_session(
                list(cfg.listen), list(cfg.connect), key=self.key, swarm=cfg.swarm
            )
        except InvalidInput as e:  # no swarm to run in: the stats say why
            self.stats.ended = "no session"
            self.stats.open_error = str(e)
            self._finish()
            raise
        token = pub = None
        try:
            session.declare_subscriber(swarm_pattern(cfg.swarm), self._on_sample)
            session.liveliness().declare_subscriber(
                alive_pattern(cfg.swarm), self._on_token, history=True
            )
            token = session.liveliness().declare_token(alive_key(cfg.swarm, cfg.robot))
            # The simulated clock needs no epoch: its ticks are the time.
            epoch = None if self.await_epoch is None or self.sim else self.await_epoch(self.stop)
            if epoch is not None:
                deadline += epoch - self.epoch  # the deadline moves with scenario time 0
                self.epoch = epoch
            if self.sim:
                pub = block_publisher(session, state_key(cfg.swarm, cfg.robot))
                acks = block_publisher(session, ack_key(cfg.swarm, cfg.robot))
                self._loop_sim(pub, acks, deadline)
            else:
                pub = session.declare_publisher(state_key(cfg.swarm, cfg.robot))
                self._loop(pub, deadline)
            if self.stats.ended == "duration":
                # Stay a member until the recorder has taken the final step (the launcher
                # stops everyone just after it): a token withdrawn at the end is no failure.
                self.stop.wait(min(2.0, max(deadline - time.time(), 0.0)))
        finally:
            # The vehicle first: a real one stops whatever else fails. Then the stats:
            # closing can time out when hundreds of sessions close at once, and the
            # launcher kills an agent still there GRACE seconds after SIGTERM.
            try:
                self._halt()
                self._finish()
            finally:
                self._close(session, token)
        return self.stats

    def _halt(self) -> None:
        """Tell a vehicle that can stop (an adapter's optional ``halt()``) that the agent
        ends; an error there goes into the stats (``halt_error``), never up."""
        halt = getattr(self.vehicle, "halt", None)
        if callable(halt):
            try:
                halt()
            except Exception as e:  # the agent ends either way: recorded, not raised
                self.stats.halt_error = f"{type(e).__name__}: {' '.join(str(e).split())}"

    def _close(self, session: Any, token: Any) -> None:
        """Withdraw the liveliness token and close the session; what fails (Zenoh's close
        times out on a loaded machine) goes into the stats (``close_error``), never up."""
        import zenoh

        errors = []
        steps = [("token", token.undeclare)] if token is not None else []
        for what, close in [*steps, ("session", session.close)]:
            try:
                close()
            except zenoh.ZError as e:
                errors.append(f"{what}: {' '.join(str(e).split())}")
        if errors:
            self.stats.close_error = "; ".join(errors)
            self._write_stats()

    def _loop(self, pub: Any, deadline: float) -> None:
        spec, period = self.spec, self.period
        bperiod = spec.comms.period if spec.comms.period > 0 else period
        t = self.now()
        start = max(self.cfg.start, 0.0)
        k = max(math.ceil(start / period - 1e-9), math.ceil(t / period))  # the next step
        if t < start and start == 0.0:
            # Announce the start pose before t = 0, so that the first step (and the record
            # at t = 0) finds every founding member; just before it, when the peers are up.
            lead = self._wall(0.0) - 0.3 - time.time()
            if lead > 0 and self.stop.wait(lead):
                self.stats.ended = "stopped"
                return
            self._broadcast(pub, self.now())
        next_b = -math.inf
        while not self.stop.is_set():
            tick = k * period
            if tick > spec.duration + 1e-9:
                self.stats.ended = "duration"
                return
            wait = self._wall(tick) - time.time()
            if time.time() >= deadline:
                self.stats.ended = "deadline"
                return
            if wait > 0:
                if self.stop.wait(min(wait, max(deadline - time.time(), 0.0))):
                    break
            elif wait < -period / self.cfg.time_scale:  # a whole period late: a deadline missed
                self.stats.deadlines_missed += 1
                k = max(k + 1, math.ceil(self.now() / period))
                continue
            t = tick
            self._receive(t)
            heard = self._believed(t)
            if self.stats.steps == 0 and self.cfg.start > 0:
                self._place(t, heard)
            d = self.controller.decide(t, self.vehicle.pose().array(), heard, self._center)
            self.vehicle.command(d.u, period)
            if t + 1e-9 >= next_b:
                self._broadcast(pub, t)
                next_b = t + bperiod
            self.stats.steps += 1
            k += 1
        self.stats.ended = "stopped"

    # -- the simulated clock --------------------------------------------------------------

    def _ready_for(self, step: int) -> tuple[set[int], set[int]]:
        """The peers this agent is ready to take step ``step`` with: it hears their
        acknowledgements and sees their token, and has their state of the step where it is a
        broadcast step and the scenario has them active (the digest of this set is what the
        launcher's barrier compares with the live agents); and the peers it hears."""
        t = step * self.period
        need = bool(self._due[step]) if step < self._due.shape[0] else False
        if self._active[0] != step:
            self._active = (step, self.spec.swarm.membership.active(t))
        active = self._active[1]
        with self._cond:
            peers = self._peers - self._gone
        ready = {
            j for j in peers
            if j in self.members.tokens and 0 <= j < active.shape[0]
            and not (need and active[j] and self._sent_at.get(j, -math.inf) < t - 1e-9)
        }  # fmt: skip
        return ready, peers

    def _ack(self, pub: Any, step: int) -> int:
        """Acknowledge that every step below ``step`` is done: its pose there, the digests of
        the peers it hears and of those it is ready to take ``step`` with (returned)."""
        self._intake()
        ready, peers = self._ready_for(step)
        heard = digest(ready)
        v = self.vehicle  # the record's pose: a simulated vehicle's truth, not its GPS fix
        p = Pose(*(float(a) for a in v.state[0])) if isinstance(v, SimulatedVehicle) else v.pose()
        self._seq += 1
        msg = StepAck(
            self.cfg.robot, self._incarnation, self._seq, step * self.period, step,
            p.x, p.y, p.heading, p.speed, digest(peers), heard,
        )  # fmt: skip
        pub.put(encode(msg, self.key))
        return heard

    def _next_tick(self, step: int, acks: Any, deadline: float) -> ClockTick | None:
        """Tick ``step`` (or a later one) when it comes; None on a stop, at ``deadline`` or
        after :data:`CLOCK_SILENCE` seconds without one. Meanwhile it acknowledges again as
        soon as it is ready with every peer it hears, and every :data:`RESEND` seconds in any
        case, with its state of the step sent again (a peer whose link to it came up after
        the first sending, at the start or on joining, gets it so; receivers keep only the
        first copy)."""
        silence = time.monotonic() + CLOCK_SILENCE
        sent = self._ack(acks, step)
        again = time.monotonic() + RESEND
        while not self.stop.is_set() and time.time() < deadline:
            with self._cond:
                while self._ticks and self._ticks[0].step < step:
                    self._ticks.popleft()
                if self._ticks:
                    return self._ticks.popleft()
                self._cond.wait(max(min(again - time.monotonic(), RESEND), 0.0))
                if self._ticks:
                    continue
            now = time.monotonic()
            if now > silence:
                self.stats.ended = "clock lost"
                return None
            self._intake()
            if now >= again:
                if self._state_bytes is not None and self._state_bytes[0] == step:
                    self._pub.put(self._state_bytes[1])
                sent, again = self._ack(acks, step), now + RESEND
                continue
            ready, peers = self._ready_for(step)
            if ready == peers and digest(ready) != sent:  # partial news helps no barrier
                sent = self._ack(acks, step)
        return None

    def _loop_sim(self, pub: Any, acks: Any, deadline: float) -> None:
        """Steps on the launcher's clock (see :mod:`.clock`)."""
        spec, period, me = self.spec, self.period, self.cfg.robot
        last = steps_of(spec.duration, period)
        self._due = due = broadcast_due(last, period, spec.comms.period)
        self._pub = pub
        membership = spec.swarm.membership
        k = min(max(math.ceil(max(self.cfg.start, 0.0) / period - 1e-9), 0), last)
        self._t = k * period
        if due[k] and membership.active(self._t)[me]:
            self._broadcast(pub, self._t, step=k)
        while k < last and not self.stop.is_set():
            tick = self._next_tick(k, acks, deadline)
            if tick is None:
                if not self.stats.ended:
                    self.stats.ended = "deadline" if time.time() >= deadline else "stopped"
                return
            k = tick.step
            t = self._t = k * period
            # The barrier let the tick out once everyone was ready with everyone: every
            # state of this step has arrived (counted where not: a clock gone on unsure).
            self._receive(t)
            if due[k]:
                active = membership.active(t)
                self.stats.late_states += sum(
                    1 for j in np.nonzero(active)[0].tolist()
                    if j != me and j not in self._gone
                    and self._sent_at.get(j, -math.inf) < t - 1e-9
                )  # fmt: skip
            heard = self._believed(t)
            if self.stats.steps == 0 and self.cfg.start > 0:
                self._place(t, heard)
            # The centre as the simulator's robots have it: the path's at t, or (with
            # [center] broadcast) the controller's own model of the centre's radio.
            d = self.controller.decide(t, self.vehicle.pose().array(), heard, None)
            self.vehicle.command(d.u, period)
            self.stats.steps += 1
            k += 1
            self._t = k * period
            if k >= last:  # its last step done: the stats now, before the blocking puts of
                # the end (an agent caught in one when the launcher's SIGKILL comes after its
                # SIGTERM still leaves its counters)
                self.stats.ended = "duration"
                self._finish()
            if due[k] and membership.active(self._t)[me]:
                self._broadcast(pub, self._t, step=k)
        if k >= last and not self.stop.is_set():
            # Until the launcher's last tick says the final step is recorded (acknowledging
            # meanwhile, as the barrier may still wait for everyone to hear everyone).
            self._next_tick(last, acks, deadline)
        if not self.stats.ended:
            self.stats.ended = "duration" if k >= last else "stopped"

    def _place(self, t: float, heard: dict[int, tuple[float, float, float]]) -> None:
        """A simulated robot that joins appears off any member standing where it was to
        appear, as in the simulator (:func:`~swarmband.sim.events.clear_spot`)."""
        v = self.vehicle
        if not isinstance(v, SimulatedVehicle) or not heard:
            return
        gap = 4.0 * float(np.max(self.spec.swarm.vehicle_radius, initial=0.0))
        p = v.state[0, :2].copy()
        spot = clear_spot(p, np.array([h[:2] for h in heard.values()]), gap)
        if not np.array_equal(spot, p):
            v.state[0, :2] = spot
            self.stats.placed = [round(float(spot[0]), 3), round(float(spot[1]), 3), round(t, 3)]

    def _finish(self) -> AgentStats:
        st = self.stats
        st.link_dropped = self.link.dropped
        counts = self.inbox.report()
        st.accepted = counts.pop("accepted", 0)
        st.drops = counts
        ru = resource.getrusage(resource.RUSAGE_SELF)
        st.cpu_s = ru.ru_utime + ru.ru_stime
        st.max_rss_mb = ru.ru_maxrss / 1024.0
        st.pss_mb = _pss_mb()
        self._write_stats()
        return st

    def _write_stats(self) -> None:
        if self.cfg.stats is not None:  # whole or not at all: the launcher may read it any time
            tmp = self.cfg.stats.with_suffix(".tmp")
            tmp.write_text(json.dumps(asdict(self.stats)) + "\n", encoding="utf-8")
            os.replace(tmp, self.cfg.stats)


def _pss_mb() -> float:
    """This process's proportional set size (MB), from /proc; NaN where it cannot be read."""
    try:
        with open("/proc/self/smaps_rollup", encoding="ascii") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    return math.nan


def run_agent(
    spec: RunSpec, cfg: AgentConfig, key: SwarmKey, vehicle: VehicleAdapter | None = None,
    *, await_epoch: Callable[[threading.Event], float | None] | None = None,
) -> AgentStats:  # fmt: skip
    """Run one agent in this process until it ends; SIGTERM and SIGINT stop it cleanly
    (its liveliness token is withdrawn, its stats written). ``await_epoch``: see
    :attr:`Agent.await_epoch`."""
    # The handlers first: a launcher that stops its swarm while this agent is still being
    # built must find it stopping cleanly (its stats written), not killed by the signal.
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: stop.set())
    agent = Agent(spec, cfg, key, vehicle)
    agent.stop = stop
    agent.await_epoch = await_epoch
    return agent.run()
