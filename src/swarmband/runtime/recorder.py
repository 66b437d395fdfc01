"""The swarm's recorder: everything the robots broadcast, as the simulator's trajectory.

It listens to every state and centre message of the swarm (through an
:class:`~.inbox.Inbox` of its own, so forged or malformed messages never reach the record,
and with no injected radio faults: it records what was sent) and, every recorded step of the
scenario, keeps each robot's last broadcast pose. A robot is active in the record while its
liveliness token is up and it was heard within the comms timeout, as the agents believe. The
formation recorded is the one the scenario's plan gives for the members alive, around the
centre broadcast last, so the run folder holds the same files, metrics and figures as a
simulated run's.

A liveliness token is a hint, never proof: one for an id outside the swarm is ignored, and
one of a robot whose state was never accepted makes no member; both are counted
(:meth:`SwarmRecorder.report`). A failure of its thread or of its Zenoh callbacks stops the
recording and is kept in :attr:`SwarmRecorder.error` for the launcher, never swallowed.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from swarmband.runtime.auth import SwarmKey
from swarmband.runtime.inbox import Inbox
from swarmband.runtime.messages import (
    CenterState,
    RobotState,
    alive_pattern,
    robot_of_key,
    swarm_pattern,
)
from swarmband.sim import RunSpec
from swarmband.sim.recorder import Recorder, StepRecord, surface_changes
from swarmband.sim.trajectory import Trajectory


class SwarmRecorder:
    """Records a swarm of processes into a :class:`~swarmband.sim.trajectory.Trajectory`.

    Args:
        session: an open Zenoh session.
        spec: the run.
        swarm: the swarm's name.
        key: the swarm key.
        epoch, time_scale: scenario time ``(wall - epoch) * time_scale``.
        clock: the simulated clock's scenario time (runtime.clock): the launcher records
            each step with :meth:`record` and no thread samples; None: the wall clock.
    """

    def __init__(
        self, session: Any, spec: RunSpec, swarm: str, key: SwarmKey, epoch: float,
        time_scale: float = 1.0, clock: Callable[[], float] | None = None,
    ) -> None:  # fmt: skip
        self.spec, self.epoch, self.scale = spec, epoch, time_scale
        n = spec.swarm.n
        self.n = n
        self.driven = clock is not None
        self.inbox = Inbox(key, swarm=swarm, max_robots=n, clock=clock or time.time)
        self.every = spec.dt * max(spec.record_every, 1)
        steps = math.floor(spec.duration / self.every + 1e-9) + 2
        obs = spec.obstacles if spec.obstacles is not None and spec.obstacles.k else None
        self._obs = obs
        sf = spec.surfaces
        self.rec = Recorder(steps, n, obs.k if obs is not None else 0, sf.k if sf else 0)
        self._avoid: tuple[float, ...] | None = None  # each surface's dR_avoid, (5)
        self.state = np.zeros((n, 4))
        self.state[:, :2] = spec.swarm.init_pos
        self.state[:, 2] = spec.swarm.init_heading
        self.heard_at = np.full(n, -math.inf)  # scenario time of each robot's last state
        self.tokens: set[int] = set()
        self._token_seen: set[int] = set()  # every robot whose token came up
        self.tokens_outside = 0  # token changes for ids outside the swarm, ignored
        #: The first failure of the recording thread or a Zenoh callback; None while none.
        self.error: BaseException | None = None
        #: Asked before each sample: true once the run is being stopped (Ctrl-C, SIGTERM),
        #: so that the shutdown of the agents is never recorded as their failure.
        self.stopping: Callable[[], bool] = lambda: False
        self.center = (float(spec.center.position(0.0)[0]), float(spec.center.position(0.0)[1]))
        self.center_heading = float(spec.center.heading(0.0))
        self.log: list[str] = []
        self.stop = threading.Event()
        self._lock = threading.Lock()
        self._was: np.ndarray[Any, np.dtype[np.bool_]] = np.zeros(n, dtype=bool)
        self._shape: tuple[float, float, float] | None = None
        self.messages: Counter[str] = Counter()
        self._subs = [
            session.declare_subscriber(swarm_pattern(swarm), self._on_sample),
            session.liveliness().declare_subscriber(
                alive_pattern(swarm), self._on_token, history=True
            ),
        ]
        self._thread = threading.Thread(target=self._supervised, name="recorder", daemon=True)

    def now(self) -> float:
        return (time.time() - self.epoch) * self.scale

    def _failed(self, err: BaseException) -> None:
        with self._lock:
            if self.error is None:
                self.error = err
        self.stop.set()

    def _supervised(self) -> None:
        try:
            self._run()
        except BaseException as err:  # kept for the launcher, which ends the run failed
            self._failed(err)

    def _on_sample(self, sample: Any) -> None:
        try:
            self._take_sample(sample)
        except BaseException as err:  # Zenoh's thread would only log it
            self._failed(err)

    def _take_sample(self, sample: Any) -> None:
        msg = self.inbox.accept(bytes(sample.payload.to_bytes()), str(sample.key_expr))
        t = self.now()
        with self._lock:
            if isinstance(msg, RobotState):
                self.state[msg.robot] = (msg.x, msg.y, msg.heading, msg.speed)
                self.heard_at[msg.robot] = t
                self.messages["state"] += 1
            elif isinstance(msg, CenterState):
                self.center = (msg.x, msg.y)
                self.center_heading = msg.phi
                self.messages["center"] += 1

    def _on_token(self, sample: Any) -> None:
        try:
            self._take_token(sample)
        except BaseException as err:
            self._failed(err)

    def _take_token(self, sample: Any) -> None:
        rid = robot_of_key(str(sample.key_expr))
        with self._lock:
            if rid is None or not 0 <= rid < self.n:
                self.tokens_outside += 1
            elif str(sample.kind).endswith("PUT"):
                self.tokens.add(rid)
                self._token_seen.add(rid)
            else:
                self.tokens.discard(rid)

    def start(self) -> None:
        self._thread.start()

    def record(self, t: float, state: np.ndarray, active: np.ndarray) -> None:
        """Sim clock: record step ``t`` from every robot's acknowledged state ``[n, 4]`` and
        who is ``active [n]``, around the path's centre at ``t`` (the simulator's record)."""
        self._sample(t, (state, active))

    def _sample(self, t: float, given: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        spec = self.spec
        if self.stopping():
            return
        with self._lock:
            token = np.zeros(self.n, dtype=bool)
            token[list(self.tokens)] = True
            active = token & (t - self.heard_at <= spec.comms.timeout)
            state = self.state.copy()
            center, heading = self.center, self.center_heading
        if given is not None:  # the simulated clock's step: the poses acknowledged
            state, active = given[0].copy(), given[1].copy()
            p = spec.center.position(t)
            center, heading = (float(p[0]), float(p[1])), float(spec.center.heading(t))
        joined, left = active & ~self._was, ~active & self._was
        if joined.any() and t > 0:
            self.log.append(f"t = {t:.2f} s: robots {np.nonzero(joined)[0].tolist()} joined")
        if left.any():
            self.log.append(f"t = {t:.2f} s: robots {np.nonzero(left)[0].tolist()} failed")
        self._was = active
        state[~active, 3] = 0.0
        f = spec.plan.formation(t, max(int(active.sum()), 1), center, heading)
        shape = (f.R_star, f.gamma, f.dR_avoid)
        avoid = None
        if spec.surfaces is not None:  # the one formation is only their template
            avoid = self._surface_avoid(active)
            self.log.extend(surface_changes(t, self._avoid, avoid))
            self._avoid = avoid
        elif self._shape is not None and shape != self._shape:
            self.log.append(
                f"t = {t:.2f} s: formation now R_star = {f.R_star:g}, gamma = {f.gamma:g}, "
                f"dR_avoid = {f.dR_avoid:.3g}"
            )
        self._shape = shape
        obs = None if self._obs is None else self._obs.at(t)
        row = StepRecord(
            active=active, formation=f, center=center, heading=heading, obstacles=obs,
            surface_avoid=avoid,
        )
        self.rec.add(t, state, row)

    def _surface_avoid(self, active: np.ndarray) -> tuple[float, ...]:
        """Each surface's dR_avoid for the members on it that the recorder hears (the even
        mode re-chooses it for them; the robots count what they hear); nan without any."""
        sf, even = self.spec.surfaces, self.spec.plan.even
        assert sf is not None
        on = np.bincount(sf.which[active], minlength=sf.k)
        return tuple(
            float((f if even is None else even.shaped(f, int(c))).dR_avoid) if c else math.nan
            for f, c in zip(sf.formations, on, strict=True)
        )

    def _run(self) -> None:
        if self.driven:  # the launcher records on the simulated clock
            return
        k = 0
        end = self.spec.duration
        while not self.stop.is_set() and self.rec.count < self.rec.t.shape[0] - 1:
            t = min(k * self.every, end)
            wait = self.epoch + t / self.scale - time.time()
            if wait > 0 and self.stop.wait(wait):
                return
            self._sample(t)
            if t >= end - 1e-9:
                return
            k += 1

    def finish(self) -> None:
        """Stop recording (before the agents are stopped: their leaving is not recorded)."""
        self.stop.set()
        if self._thread.ident is not None:  # started
            self._thread.join(timeout=5.0)

    def close(self) -> None:
        self.finish()
        for s in self._subs:
            s.undeclare()

    def report(self) -> dict[str, int]:
        """The liveliness tokens ignored: ``tokens_outside_swarm`` (changes of tokens of ids
        outside the swarm) and ``tokens_no_state`` (robots whose token came up but whose state
        was never accepted)."""
        with self._lock:
            heard = {int(i) for i in np.nonzero(np.isfinite(self.heard_at))[0]}
            return {
                "tokens_outside_swarm": self.tokens_outside,
                "tokens_no_state": len(self._token_seen - heard),
            }

    def trajectory(self, meta: dict[str, Any]) -> Trajectory:
        """What was recorded so far."""
        return self.rec.trajectory(self.spec.swarm.vehicle_radius, meta)
