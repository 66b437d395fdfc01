"""The synchronous fixed-step engine.

Every step, all robots compute their vectors from the same snapshot (what each of them
measured and heard), then all move. A step is six named phases: membership (joins,
failures, the plan's N_perp events), communication (GPS fixes, broadcasts, latency, loss),
targets (what each robot steers to: the formation for the members it knows, refined by the
stages the run needs, :mod:`swarmband.sim.stages`), command (field vectors) and vehicle
(the vehicle models), both in the step backend chosen once per run
(:mod:`swarmband.sim.backends`: the NumPy reference or the compiled kernels), and record.
The phases hand each other keyword-only records (:class:`Exchange`,
:class:`~swarmband.sim.backends.Snapshot`, :class:`~swarmband.sim.recorder.StepRecord`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from swarmband.dynamics import Fleet
from swarmband.errors import InvalidInput
from swarmband.formations import Surfaces
from swarmband.sim.backends import Heard, Snapshot, StepBackend, backend_for
from swarmband.sim.centers import CenterPath
from swarmband.sim.comms import CommsModel, Network
from swarmband.sim.convoy import Convoy
from swarmband.sim.dispersion import DISPERSED, DISPERSED_CV, equally_dispersed
from swarmband.sim.events import FormationPlan, Membership, clear_spot
from swarmband.sim.obstacles import Obstacles
from swarmband.sim.radio import CenterRadio
from swarmband.sim.recorder import Recorder, StepRecord, surface_changes
from swarmband.sim.resources import check_memory
from swarmband.sim.stages import (
    Avoided,
    ConvoyPose,
    Formations,
    PathPose,
    Sight,
    target_stages,
)
from swarmband.sim.targets import Targets
from swarmband.sim.trajectory import Trajectory

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
#: ``sim.search``: the neighbour search a run asks for (the compiled kernels read "kdtree"
#: as their cell list, :data:`swarmband.sim.backends.COMPILED_SEARCH`).
SearchSetting = Literal["auto", "dense", "kdtree"]
Kernel = Literal["auto", "numpy", "numba"]

# From this many robots "auto" takes the compiled kernels (swarmband.kernels).
KERNEL_MIN = 2000


@dataclass(frozen=True)
class Swarm:
    """The robots: vehicles, sizes, sensing, where they start and when they take part."""

    fleet: Fleet
    vehicle_radius: Array
    sensing_radius: float
    init_pos: Array
    init_heading: Array
    membership: Membership
    gain: Array | float = 2.0  # [n]: vehicle gain, to turn the centre's velocity into field units

    @property
    def n(self) -> int:
        return int(self.init_pos.shape[0])


@dataclass(frozen=True)
class LeaderFollower:
    """Section VI-B: robot ``order[0]`` (alpha) steers to the formation; each following robot
    is pulled towards its predecessor by the line field (30) of a circle of radius
    ``spacing`` around it (no push outwards, so it trails at about that distance)."""

    order: tuple[int, ...]
    spacing: float = 10.0
    dR: float = 1.0


@dataclass(frozen=True, kw_only=True)
class Exchange:
    """The communication phase's result: each robot's own fix ``[n, 2]``, the member count
    each knows ``[n]`` and what it heard of the others."""

    fixes: Array
    known: npt.NDArray[np.int64]
    heard: Heard


@dataclass(frozen=True)
class RunSpec:
    """Everything a run needs; built from a scenario by ``swarmband.scenarios``."""

    swarm: Swarm
    plan: FormationPlan
    center: CenterPath
    duration: float
    dt: float
    seed: int = 0
    record_every: int = 1
    comms: CommsModel = field(default_factory=CommsModel)
    convoy: Convoy | None = None
    convoy_margin: float = 12.0
    obstacles: Obstacles | None = None
    # Several surfaces summed, (5): robot i steers to surfaces.formations[surfaces.which[i]]
    # (placed around the centre) instead of the plan's formation; None: one surface.
    surfaces: Surfaces | None = None
    center_broadcast: bool = False  # the centre over the radio (Section VI-A), not exact
    leader_follower: LeaderFollower | None = None
    search: SearchSetting = "auto"
    kernel: Kernel = "auto"
    feedforward: bool = True
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise InvalidInput(f"sim.dt = {self.dt!r} is not allowed: must be > 0 (seconds)")
        if not (math.isfinite(self.duration) and self.duration >= self.dt):
            raise InvalidInput(f"sim.duration = {self.duration!r} is not allowed: must be >= dt")
        if self.record_every < 0:
            raise InvalidInput(
                f"sim.record_every = {self.record_every!r} is not allowed: must be >= 0 "
                "(0: keep only the final step)"
            )
        if self.surfaces is not None:
            self._check_surfaces(self.surfaces)

    def _check_surfaces(self, sf: Surfaces) -> None:
        """Several surfaces replace the plan's one formation: nothing that reshapes that one
        formation at run time may come with them."""
        if sf.n != self.swarm.n:
            raise InvalidInput(
                f"surfaces: they place {sf.n} robots, the swarm has n_robots = {self.swarm.n}"
            )
        plan = self.plan
        clashes = {
            "[convoy]": self.convoy is not None,
            "[leader_follower]": self.leader_follower is not None,
            "formation.stages": bool(plan.stages),
            "formation.dR_avoid_fill": plan.dR_avoid_fill is not None,
            "events of kind 'set'": bool(plan.changes),
        }
        for what, present in clashes.items():
            if present:
                raise InvalidInput(
                    f"surfaces: not allowed with {what}: each surface keeps the parameters it "
                    "is given (the even mode re-chooses only each surface's dR_avoid)"
                )

    def run_meta(self) -> dict[str, Any]:
        """What a trajectory of this run carries in its ``meta``: the spec's, and the surfaces
        (several summed, (5)) that the metrics and figures measure each robot against."""
        meta = dict(self.meta)
        if self.surfaces is not None:
            meta["surfaces"] = self.surfaces.to_json()
        return meta

    @property
    def steps(self) -> int:
        """The number of steps of the run (duration / dt, rounded)."""
        return round(self.duration / self.dt)

    @property
    def recorded_steps(self) -> int:
        """How many steps the trajectory keeps: every ``record_every``-th from t = 0 and
        always the final one (only the final one for ``record_every = 0``)."""
        steps, every = self.steps, self.record_every
        if not every:
            return 1
        return steps // every + 1 + (1 if steps % every else 0)


class Engine:
    """Runs a :class:`RunSpec` step by step and records a :class:`Trajectory`.

    A step is six phases, each one method: :meth:`membership` (joins, failures, the plan's
    N_perp events), :meth:`communication` (what each robot hears), :meth:`targets` (what
    each robot steers to: :mod:`swarmband.sim.stages`), then the backend's command phase
    (field vectors) and vehicle phase (the vehicle models), then :meth:`record`.

    Args:
        spec: the run.
        backend: the step backend: None (chosen from the spec, :func:`choose_backend`), a
            name of :data:`~swarmband.sim.backends.BACKENDS` or a backend object; one that
            does not support the spec is an :class:`~swarmband.errors.InvalidInput`.
    """

    def __init__(self, spec: RunSpec, backend: str | StepBackend | None = None) -> None:
        # Before the network's tables and the recorder ask for memory: a clear error, not
        # the OOM killer.
        check_memory(spec)
        self.spec = spec
        n = spec.swarm.n
        ss = np.random.SeedSequence(spec.seed)
        self.net = Network(spec.comms, n, np.random.default_rng(ss.spawn(1)[0]))
        cm = spec.comms
        self.radio = (
            CenterRadio(n, cm.period, cm.latency, cm.loss,
                        np.random.default_rng(np.random.SeedSequence([spec.seed, 7])))
            if spec.center_broadcast else None
        )  # fmt: skip
        self.state = np.zeros((n, 4))
        self.state[:, :2] = spec.swarm.init_pos
        if not spec.comms.perfect_links:
            # Before a robot hears a member, it knows where the scenario starts it (as the
            # process runtime's robots do): a leader-follower beta steers there, not to 0.
            self.net.heard_pos[:] = spec.swarm.init_pos[None, :, :]
        self.state[:, 2] = spec.swarm.init_heading
        self.log: list[str] = list(spec.center.log)
        self._was_active = np.zeros(n, dtype=bool)
        self._heard: Array | None = None  # [n, n, 2] what each robot last heard, with comms
        self._choice = backend
        self._backend: StepBackend | None = None
        lf = spec.leader_follower
        if lf is not None and sorted(lf.order) != list(range(n)):
            raise InvalidInput("leader_follower.order must list every robot once")
        self.path_pose = PathPose(spec)
        self.convoy = ConvoyPose(spec)
        self.formations = Formations(spec)
        self.stages = target_stages(spec, self.radio)
        self.avoided = Avoided(spec)
        self._perp: float | None = None
        self._dispersed = False  # perp_until = "dispersed": the robots were, N_perp is off
        self._shape: tuple[float, float, float] | None = None
        self._avoid: tuple[float, ...] | None = None  # each surface's dR_avoid

    # -- the phases of a step -----------------------------------------------------------

    def membership(self, t: float, static: bool = False) -> tuple[BoolArray, float]:
        """The membership phase: who is active at t (a failed or unjoined robot stands
        still; joiners are placed clear of the members; joins and failures are logged) and
        N_perp on (1) or off (0) as the plan's events have it (its switches logged).
        ``static``: the backend keeps every robot active."""
        if static:  # all active, exact positions: nothing to keep track of
            active = np.ones(self.spec.swarm.n, dtype=bool)
        else:
            active = self.spec.swarm.membership.active(t)
            self.state[~active, 3] = 0.0
            self._events(t, active)
        perp = 1.0 if self.spec.plan.perp_on(t) and not self._dispersed else 0.0
        if self._perp is not None and perp != self._perp:
            self.log.append(f"t = {t:.2f} s: N_perp switched {'on' if perp else 'off'}")
        self._perp = perp
        return active, perp

    def communication(self, t: float, active: BoolArray, static: bool = False) -> Exchange:
        """The communication phase: each robot's GPS fix, this step's broadcasts (latency,
        loss), the member count each robot knows and what it heard of the others.
        ``static``: exact positions heard at once by everyone (a resident backend)."""
        n = self.spec.swarm.n
        if static:
            fixes = self.state[:, :2]
            heard = Heard(positions=fixes, fresh=active)
            return Exchange(fixes=fixes, known=np.full(n, n, dtype=np.int64), heard=heard)
        fixes = self.net.gps(self.state[:, :2])
        self.net.exchange(t, fixes, active)
        known = self.net.members_known(t, active)
        return Exchange(fixes=fixes, known=known, heard=self.hear(t, fixes, active))

    def targets(
        self,
        t: float,
        own: Array,
        active: BoolArray,
        known: npt.NDArray[np.int64],
        vehicles: Array | None,
        lead_heading: float = 0.0,
        members: BoolArray | None = None,
    ) -> Targets:
        """The targets phase: what every robot steers to at time t (see :class:`Targets`):
        the formation for the members it knows at the step's pose (the path's, or the
        convoy's ellipse around ``vehicles [k, 2]``), refined by the run's stages.

        ``members``: ``[n]`` the robots counted on each surface by the even mode (default:
        the active ones; ``[n, n]``, row i what robot i hears: lossy links)."""
        at = self.path_pose(t) if vehicles is None else self.convoy(vehicles, lead_heading)
        steer = self.formations(t, known, at, active)
        sight = Sight(t=t, own=own, active=active, members=members, table=self._heard)
        for stage in self.stages:
            steer = stage(steer, sight)
        return steer.targets

    def snapshot(self, k: int, static: bool = False) -> Snapshot:
        """The membership, communication and targets phases of step k: what the command
        phase starts from (with the convoy's vehicles and the obstacles where they are)."""
        t = k * self.spec.dt
        active, perp = self.membership(t, static)
        ex = self.communication(t, active, static)
        convoy = self.spec.convoy is not None
        vehicles, lead = self.convoy.vehicles(k) if convoy else (None, 0.0)
        tg = self.targets(t, ex.fixes, active, ex.known, vehicles, lead, members=ex.heard.fresh)
        av = self.avoided
        return Snapshot(
            t=t, fixes=ex.fixes, active=active, targets=tg, perp=perp,
            obstacles=av.at(t, vehicles), heard=ex.heard, obstacle_radii=av.radii,
            obstacle_kappa=av.kappa,
        )  # fmt: skip

    def record(self, snap: Snapshot) -> StepRecord:
        """The record phase: what the trajectory keeps of the step besides the state (the
        formation most robots steer to and its pose; with several surfaces, each one's
        dR_avoid), the formation's changes logged; with ``perp_until = "dispersed"``,
        Section V-A's test (:func:`~swarmband.sim.dispersion.equally_dispersed`), which
        switches N_perp off from the next step."""
        spec, t, tg = self.spec, snap.t, snap.targets
        f = tg.record
        shape = (f.R_star, f.gamma, f.dR_avoid)
        avoid: tuple[float, ...] | None = None
        if spec.surfaces is not None:  # the one formation is only their template
            avoid = _surface_avoid(tg, snap.active, spec.surfaces.k)
            self.log.extend(surface_changes(t, self._avoid, avoid))
            self._avoid = avoid
        elif self._shape is not None and shape != self._shape and spec.convoy is None:
            self.log.append(
                f"t = {t:.2f} s: formation now R_star = {f.R_star:g}, "
                f"gamma = {f.gamma:g}, dR_avoid = {f.dR_avoid:.3g}"
            )
        self._shape = shape
        if spec.plan.perp_until == DISPERSED and snap.perp and not self._dispersed:
            a = snap.active
            if equally_dispersed(snap.fixes[a], f, tg.record_center, tg.record_heading):
                self._dispersed = True  # N_perp off from the next step (membership logs it)
                self.log.append(f"t = {t:.2f} s: the robots are equally dispersed "
                                f"(all in the band, spacing_cv <= {DISPERSED_CV:g})")  # fmt: skip
        return StepRecord(
            active=snap.active, formation=f, center=tg.record_center, heading=tg.record_heading,
            obstacles=snap.obstacles, surface_avoid=avoid,
        )  # fmt: skip

    # -- the run ------------------------------------------------------------------------

    def hear(self, t: float, fixes: Array, active: BoolArray) -> Heard:
        """What the robots believe of each other at time t (after this step's exchange).

        With perfect links everyone hears every broadcast at once; a member that has gone
        silent is still believed alive, where it last was, until the timeout (as with
        per-receiver tables). The per-receiver picture is kept for the leader-follower
        line's centres.
        """
        if self.spec.comms.perfect_links:
            self._heard = None
            q = np.where(active[:, None], fixes, self.net.last_pos)
            return Heard(positions=q, fresh=self.net.alive(t))
        heard, fresh = self.net.view(t)
        self._heard = heard
        return Heard(positions=heard, fresh=fresh)

    def compiled(self) -> bool:
        """Whether the run takes the compiled kernels (:mod:`swarmband.kernels`): always for
        ``kernel = "numba"`` (every scenario runs there), for ``"auto"`` from KERNEL_MIN
        robots on."""
        spec = self.spec
        return spec.kernel == "numba" or (spec.kernel == "auto" and spec.swarm.n >= KERNEL_MIN)

    def backend(self) -> StepBackend:
        """The step backend of this run, chosen once: the one given, else the first of the
        preferred ones that supports the spec (see :mod:`swarmband.sim.backends`)."""
        if self._backend is None:
            self._backend = backend_for(self.spec, self._choice, self.compiled())
        return self._backend

    def run(
        self,
        progress: Callable[[int, int], None] | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Trajectory:
        """Simulate the whole run and return what was recorded.

        Each step: :meth:`snapshot` (membership, communication, targets), :meth:`record`
        (kept every ``record_every``-th step and at the last), then the backend's command
        and vehicle phases (``backend.step``).

        Args:
            progress: called after each step with (steps done, steps in all).
            stop: asked before each move; when it answers True the run ends there, as after
                Ctrl-C (``KeyboardInterrupt``): the trajectory holds the steps recorded so
                far and the step reached, and ``meta["interrupted"]`` is True.
        """
        spec, backend = self.spec, self.backend()
        steps, every = spec.steps, spec.record_every
        # An interruption records the step it stopped at as well (one slot more).
        rec = Recorder(spec.recorded_steps + 1, spec.swarm.n, self.avoided.k,
                       spec.surfaces.k if spec.surfaces is not None else 0)  # fmt: skip
        interrupted = False
        recorded_k = -1  # the last step recorded
        k_state = 0  # the step the state has reached
        row: StepRecord | None = None  # what the last step steered to, for the record
        try:
            for k in range(steps + 1):
                snap = self.snapshot(k, backend.static)
                row = self.record(snap)
                if k == steps or (every and k % every == 0):
                    rec.add(snap.t, backend.read(self.state), row)
                    recorded_k = k
                if k == steps:
                    break
                if stop is not None and stop():
                    raise KeyboardInterrupt
                self.state = backend.step(self.state, snap)  # the command and vehicle phases
                k_state = k + 1
                if progress is not None:
                    progress(k + 1, steps)
        except KeyboardInterrupt:
            interrupted = True
            if row is not None and k_state > recorded_k:
                # Keep the state reached too (with the formation of the step that led to it).
                rec.add(k_state * spec.dt, backend.read(self.state), row)
            self.log.append(
                f"interrupted at t = {k_state * spec.dt:.2f} s; kept {rec.count} recorded "
                + ("step" if rec.count == 1 else "steps")
            )
        self.state = backend.read(self.state)
        meta = spec.run_meta()
        meta.update(seed=spec.seed, dt=spec.dt, record_every=every, log=self.log,
                    interrupted=interrupted, steps_done=rec.count)  # fmt: skip
        return rec.trajectory(spec.swarm.vehicle_radius, meta)

    def _events(self, t: float, active: BoolArray) -> None:
        joined = active & ~self._was_active
        left = ~active & self._was_active
        if t > 0 and joined.any():
            self.log.append(f"t = {t:.2f} s: robots {np.nonzero(joined)[0].tolist()} joined")
            self._place_joiners(t, joined, active)
        if left.any():
            self.log.append(f"t = {t:.2f} s: robots {np.nonzero(left)[0].tolist()} failed")
        self._was_active = active

    def _place_joiners(self, t: float, joined: BoolArray, active: BoolArray) -> None:
        """Move each robot joining at ``t`` off any member standing where it was to appear
        (closer than the start spacing, 4 vehicle radii: :func:`clear_spot`)."""
        sw = self.spec.swarm
        gap = 4.0 * float(np.max(sw.vehicle_radius, initial=0.0))
        placed = active & ~joined
        for i in np.nonzero(joined)[0]:
            p = self.state[i, :2].copy()
            spot = clear_spot(p, self.state[placed, :2], gap)
            if not np.array_equal(spot, p):
                self.state[i, :2] = spot
                d = float(np.hypot(*(spot - p)))
                self.log.append(
                    f"t = {t:.2f} s: robot {i} joined {d:.2f} m from its start: "
                    "a member stood there"
                )
            placed[i] = True


def simulate(
    spec: RunSpec,
    progress: Callable[[int, int], None] | None = None,
    *,
    backend: str | StepBackend | None = None,
) -> Trajectory:
    """Run a simulation and return its trajectory (a truncated one, marked, on Ctrl-C).

    ``backend``: as in :class:`Engine` (None: chosen from the spec)."""
    return Engine(spec, backend).run(progress)


def _surface_avoid(tg: Targets, active: BoolArray, k: int) -> tuple[float, ...]:
    """Each of the k surfaces' dR_avoid as most of its active robots steer with it (the even
    mode re-chooses it for the members each robot counts there; otherwise the surface's
    own); nan for one with no active robot."""
    d = np.broadcast_to(np.asarray(tg.fp.dR_avoid, dtype=np.float64), active.shape)
    assert tg.group is not None
    out = []
    for s_k in range(k):
        on = d[active & (tg.group == s_k)]
        if not on.size:
            out.append(math.nan)
        elif on.min() == on.max():  # the usual case, and O(n): one value for the surface
            out.append(float(on[0]))
        else:  # robots that count differently (lossy links): the most common value
            vals, cnt = np.unique(on, return_counts=True)
            out.append(float(vals[np.argmax(cnt)]))
    return tuple(out)
