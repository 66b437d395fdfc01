"""The synchronous fixed-step engine.

Every step, all robots compute their vectors from the same snapshot (what each of them
measured and heard), then all move. The loop here does what every run shares (events,
communication, the formation each robot steers to, recording); a step backend chosen once
per run (:mod:`swarmband.sim.backends`: the NumPy reference or the compiled kernels) does
the computing and the moving.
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
from swarmband.fields import FieldParams
from swarmband.formations import Formation, Surfaces
from swarmband.sim.backends import Heard, Snapshot, StepBackend, choose_backend
from swarmband.sim.centers import CenterPath
from swarmband.sim.comms import CommsModel, Network
from swarmband.sim.convoy import Convoy, enclosing_ellipse
from swarmband.sim.events import FormationPlan, Membership, clear_spot, stack_params
from swarmband.sim.obstacles import Obstacles
from swarmband.sim.radio import CenterRadio
from swarmband.sim.recorder import Recorder, surface_changes
from swarmband.sim.resources import check_memory
from swarmband.sim.targets import Targets
from swarmband.sim.trajectory import Trajectory

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Search = Literal["auto", "dense", "kdtree"]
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
    gain: Array | float = 1.0  # [n]: vehicle gain, to turn the centre's velocity into field units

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
    convoy_margin: float = 10.0
    obstacles: Obstacles | None = None
    # Several surfaces summed, (5): robot i steers to surfaces.formations[surfaces.which[i]]
    # (placed around the centre) instead of the plan's formation; None: one surface.
    surfaces: Surfaces | None = None
    center_broadcast: bool = False  # the centre over the radio (Section VI-A), not exact
    leader_follower: LeaderFollower | None = None
    search: Search = "auto"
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
    """Runs a :class:`RunSpec` step by step and records a :class:`Trajectory`."""

    def __init__(self, spec: RunSpec) -> None:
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
        self._cache: dict[tuple[Any, ...], Formation] = {}
        self._surface_cache: dict[Any, tuple[Surfaces, list[tuple[Formation, int]]]] = {}
        self._was_active = np.zeros(n, dtype=bool)
        self._heard: Array | None = None  # [n, n, 2] what each robot last heard, with comms
        self._prev_center: Array | None = None
        self._backend: StepBackend | None = None
        lf = spec.leader_follower
        if lf is not None:
            if sorted(lf.order) != list(range(n)):
                raise InvalidInput("leader_follower.order must list every robot once")
            self._beta = spec.plan.base.replace(
                shape="line",
                R_star=lf.spacing,
                gamma=1.0,
                dR_in=lf.dR,
                dR_out=lf.dR,
                center=(0.0, 0.0),
                heading=0.0,
            )

    # -- the formation each robot steers to --------------------------------------------

    def _formation(self, t: float, n_known: int, shape: dict[str, Any] | None) -> Formation:
        """The formation's shape and size (centre and heading are the step's, kept apart),
        cached: it changes only with the scheduled changes applied, the members known and the
        convoy's ellipse."""
        plan = self.spec.plan
        applied = sum(1 for c in plan.changes if c.time <= t + 1e-9)
        key = (applied, n_known, tuple(sorted(shape.items())) if shape else None)
        f = self._cache.get(key)
        if f is None:
            if len(self._cache) > 4096:
                self._cache.clear()
            f = plan.formation(t, n_known, (0.0, 0.0), 0.0, shape)
            self._cache[key] = f
        return f

    def targets(
        self,
        t: float,
        own: Array,
        active: BoolArray,
        known: npt.NDArray[np.int64],
        vehicles: Array | None,
        lead_heading: float = 0.0,
        center_fix: tuple[tuple[float, float], float, Array] | None = None,
        members: BoolArray | None = None,
    ) -> Targets:
        """The formation terms of every robot at time t (see :class:`Targets`).

        ``center_fix``: ``((x, y), heading, velocity [2])``, the centre as one robot last
        heard it (the process runtime), in place of the path's. ``members``: ``[n]`` the
        robots counted on each surface by the even mode (default: the active ones; the
        process runtime: those the robot hears; ``[n, n]``, row i what robot i hears: the
        loop's lossy links)."""
        spec = self.spec
        n = spec.swarm.n
        shape: dict[str, Any] | None = None
        if vehicles is not None:
            # The convoy's axis runs from its last vehicle to its lead; bunched up, the lead's
            # heading on the road stands in for it.
            tail_to_lead = vehicles[0] - vehicles[-1]
            hdg = (
                math.atan2(tail_to_lead[1], tail_to_lead[0])
                if math.hypot(*tail_to_lead) > 1.0
                else lead_heading
            )
            c, hdg, A, B = enclosing_ellipse(vehicles, hdg, spec.convoy_margin)
            center = (float(c[0]), float(c[1]))
            shape = {"R_star": A, "gamma": B / A}
            prev = self._prev_center
            vel = np.zeros(2) if prev is None else (np.asarray(center) - prev) / spec.dt
            self._prev_center = np.asarray(center)
        else:
            p = spec.center.position(t)
            center, hdg = (float(p[0]), float(p[1])), spec.center.heading(t)
            vel = spec.center.velocity(t) if spec.center.t.shape[0] > 1 else np.zeros(2)
        if center_fix is not None:
            center, hdg, vel = center_fix
        heard_center = self._heard_center(t) if self.radio is not None else None
        # Robots that know different swarm sizes may steer to different formations.
        ka = known[active]
        inv: npt.NDArray[np.intp] | None = None
        uniq: npt.NDArray[np.int64] = ka[:1]
        if ka.size == 0 or ka.min() == ka.max():  # the usual case: one formation for all
            forms = [self._formation(t, int(ka[0]) if ka.size else 1, shape)]
            major = 0
        else:
            uniq, inv_a = np.unique(ka, return_inverse=True)
            forms = [self._formation(t, int(k), shape) for k in uniq]
            inv = np.zeros(n, dtype=np.intp)
            inv[active] = inv_a
            major = int(np.argmax(np.bincount(inv_a, minlength=len(uniq))))
        fp: FieldParams = forms[0].field_params() if inv is None else stack_params(forms, inv)
        # Shared terms stay scalars (they broadcast); a leader-follower line needs them per robot.
        centers: Array = np.asarray(center, dtype=np.float64)
        headings: Array | float = hdg
        cvel: Array = np.asarray(vel, dtype=np.float64)
        line: BoolArray | bool = forms[0].is_line
        lf = spec.leader_follower
        if lf is not None:
            alpha = lf.order[0]
            idx = np.asarray(lf.order[1:], dtype=np.intp)
            pred = np.asarray(lf.order[:-1], dtype=np.intp)
            major = 0 if inv is None else int(inv[alpha])
            allf = [forms[major], self._beta]
            which = np.ones(n, dtype=np.intp)
            which[alpha] = 0
            fp = stack_params(allf, which)
            centers = np.broadcast_to(centers, (n, 2)).copy()
            centers[idx] = own[pred] if self._heard is None else self._heard[idx, pred]
            headings = np.full(n, hdg)
            headings[idx] = 0.0
            cvel = np.broadcast_to(cvel, (n, 2)).copy()
            cvel[idx] = 0.0
            line = np.ones(n, dtype=bool)
            line[alpha] = allf[0].is_line
        if heard_center is not None:  # each robot steers to the centre it last received
            centers, headings, cvel = heard_center
        uniform = inv is None and lf is None and heard_center is None
        even = spec.plan.even
        group: npt.NDArray[np.intp] | None = None
        pairs: list[tuple[Formation, int]] = []
        sf = spec.surfaces
        if sf is not None:  # (5): each robot its own surface, around the centre
            group = sf.which
            if even is not None:  # its surface's dR_avoid for the members the robot knows
                sf, pairs = self._even_surfaces(sf, self._members_on_surface(sf, active, members))
            fp, centers, headings, line = sf.steer(centers, headings)
            cvel = np.broadcast_to(cvel, (n, 2))
            uniform = False
        wall: Array | float = math.inf
        reach = spec.swarm.sensing_radius
        own_reach: Array | float | None = None
        if even is not None:
            if sf is not None:  # one entry per (surface, count); sf.which: each robot's
                entry: npt.NDArray[np.intp] | None = sf.which
            else:
                counts = [int(ka[0]) if ka.size else 1] if inv is None else [int(k) for k in uniq]
                pairs = list(zip(forms, counts, strict=True))
                entry = inv
            # Each robot listens (m + 1) even gaps of the members it counts on its surface;
            # the neighbour query reaches the widest of the active robots'.
            r = np.array([even.spacing_range([even.gap(f, k)], reach) for f, k in pairs])
            own_reach = float(r[0]) if entry is None else r[entry]
            mine = np.broadcast_to(own_reach, (n,))[active]
            reach = float(mine.max()) if mine.size else float(r.max())
            if even.arc_fraction is not None:
                walls = np.array([even.walls(f, k) for f, k in pairs])
                wall = float(walls[0]) if entry is None else walls[entry]
        return Targets(
            centers, headings, fp, line, forms[major], cvel, center, hdg, uniform, wall, reach,
            group, own_reach,
        )  # fmt: skip

    @staticmethod
    def _members_on_surface(
        sf: Surfaces, active: BoolArray, members: BoolArray | None
    ) -> npt.NDArray[np.int64]:
        """``[n]`` how many members each robot counts on its own surface, itself included
        (at least 1).

        ``members``: None (the active robots, known to all), ``[n]`` (one picture for every
        robot: perfect links, or the process runtime's one robot) or ``[n, n]`` (row i: the
        members robot i heard from within the timeout, lossy or latent links). A robot
        counts the others of its surface it believes alive, and itself if it is active or
        among them (a silent member counts until the timeout)."""
        w = sf.which
        if members is None or members.ndim == 1:  # one picture, shared
            m = active if members is None else members
            others = np.bincount(w[m], minlength=sf.k)[w] - m
            itself = m | active
        else:
            itself = np.diagonal(members) | active
            m = members & (w[None, :] == w[:, None])
            np.fill_diagonal(m, False)
            others = m.sum(axis=1)
        return np.maximum(others + itself, 1).astype(np.int64)

    def _even_surfaces(
        self, sf: Surfaces, counts: npt.NDArray[np.int64]
    ) -> tuple[Surfaces, list[tuple[Formation, int]]]:
        """The surfaces as the robots steer to them, each robot's with dR_avoid re-chosen by
        the even mode for the members it counts there (``counts [n]``), and the
        ``(surface, count)`` of each of them (cached where each surface has one count).

        Robots of one surface that count its members alike share one entry; where they
        differ (lossy links), each count is a surface of its own, placed alike."""
        even = self.spec.plan.even
        assert even is not None
        uniq, inv = np.unique(np.stack([sf.which, counts]), axis=1, return_inverse=True)
        alike = uniq.shape[1] == sf.k  # then entry s is surface s, and inv is sf.which
        got = self._surface_cache.get(uniq.tobytes()) if alike else None
        if got is None:
            if len(self._surface_cache) > 4096:
                self._surface_cache.clear()
            pairs = [(sf.formations[int(s)], int(c)) for s, c in uniq.T]
            forms = tuple(even.shaped(f, c) for f, c in pairs)
            if alike:
                got = (sf if forms == sf.formations else Surfaces(forms, sf.which), pairs)
                self._surface_cache[uniq.tobytes()] = got
            else:  # counts that change from step to step: nothing worth keeping
                got = (Surfaces(forms, inv.reshape(-1).astype(np.intp)), pairs)
        return got

    def _heard_center(self, t: float) -> tuple[Array, Array, Array]:
        """``(centre [n, 2], heading [n], velocity [n, 2])`` of the newest centre broadcast
        each robot has at time t, as the centre was when it was sent."""
        assert self.radio is not None
        path = self.spec.center
        sent = self.radio.heard(t)
        times, which = np.unique(sent, return_inverse=True)
        moving = path.t.shape[0] > 1
        c = np.array([path.position(float(s)) for s in times])
        h = np.array([path.heading(float(s)) for s in times])
        v = np.array([path.velocity(float(s)) if moving else np.zeros(2) for s in times])
        which = which.reshape(-1)
        return c[which], h[which], v[which]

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
            return Heard(q, self.net.alive(t))
        heard, fresh = self.net.view(t)
        self._heard = heard
        return Heard(heard, fresh)

    def compiled(self) -> bool:
        """Whether the run takes the compiled kernels (:mod:`swarmband.kernels`): always for
        ``kernel = "numba"`` (every scenario runs there), for ``"auto"`` from KERNEL_MIN
        robots on."""
        spec = self.spec
        return spec.kernel == "numba" or (spec.kernel == "auto" and spec.swarm.n >= KERNEL_MIN)

    def backend(self) -> StepBackend:
        """The step backend of this run, chosen once (see :mod:`swarmband.sim.backends`)."""
        if self._backend is None:
            self._backend = choose_backend(self.spec, self.compiled())
        return self._backend

    def run(
        self,
        progress: Callable[[int, int], None] | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Trajectory:
        """Simulate the whole run and return what was recorded.

        One loop over a backend chosen once: the loop does the events, the communication,
        the formation each robot steers to and the recording; the backend computes the
        commands and moves the robots.

        Args:
            progress: called after each step with (steps done, steps in all).
            stop: asked before each move; when it answers True the run ends there, as after
                Ctrl-C (``KeyboardInterrupt``): the trajectory holds the steps recorded so
                far and the step reached, and ``meta["interrupted"]`` is True.
        """
        spec = self.spec
        sw = spec.swarm
        backend = self.backend()
        everyone = np.ones(sw.n, dtype=bool)
        known_all = np.full(sw.n, sw.n, dtype=np.int64)
        steps = spec.steps
        # Every record_every-th step and always the final one (record_every = 0: only that);
        # an interruption records the step it stopped at as well (one slot more).
        n_veh = spec.convoy.n_vehicles if spec.convoy is not None else 0
        obs = spec.obstacles if spec.obstacles is not None and spec.obstacles.k else None
        k_surf = spec.surfaces.k if spec.surfaces is not None else 0
        rec = Recorder(
            spec.recorded_steps + 1, sw.n, n_veh + (obs.k if obs is not None else 0), k_surf
        )
        # The convoy's vehicles are points to avoid; the scenario's obstacles have radii.
        radii = None if obs is None else np.concatenate([np.zeros(n_veh), obs.radius])
        kappas = None if obs is None else np.concatenate([np.full(n_veh, np.nan), obs.kappa])
        veh_all = veh_hdg = None
        if spec.convoy is not None:
            veh_all, veh_hdg = spec.convoy.positions(np.arange(steps + 1) * spec.dt)
        perp_state: float | None = None
        last_shape: tuple[float, float, float] | None = None
        last_avoid: tuple[float, ...] | None = None  # each surface's dR_avoid
        interrupted = False
        k = 0
        recorded_k = -1  # the last step recorded
        k_state = 0  # the step the state has reached
        snap: tuple[Any, ...] | None = None  # what the last step steered to, for the record
        try:
            for k in range(steps + 1):
                t = k * spec.dt
                if backend.static:  # all active, exact positions: nothing to keep track of
                    active, known, fixes = everyone, known_all, self.state[:, :2]
                    heard = Heard(fixes, everyone)
                else:
                    active = sw.membership.active(t)
                    self.state[~active, 3] = 0.0  # a failed (or unjoined) robot stands still
                    self._events(t, active)
                    fixes = self.net.gps(self.state[:, :2])
                    self.net.exchange(t, fixes, active)
                    known = self.net.members_known(t, active)
                    heard = self.hear(t, fixes, active)
                vehicles = veh_all[k] if veh_all is not None else None
                lead_heading = float(veh_hdg[k, 0]) if veh_hdg is not None else 0.0
                tg = self.targets(
                    t, fixes, active, known, vehicles, lead_heading, members=heard.fresh
                )
                if obs is not None:  # after the convoy shaped the formation from its vehicles
                    here = obs.at(t)
                    vehicles = here if vehicles is None else np.concatenate([vehicles, here])
                perp = 1.0 if spec.plan.perp_on(t) else 0.0
                if perp_state is not None and perp != perp_state:
                    self.log.append(f"t = {t:.2f} s: N_perp switched {'on' if perp else 'off'}")
                perp_state = perp
                f = tg.record
                shape = (f.R_star, f.gamma, f.dR_avoid)
                avoid: tuple[float, ...] | None = None
                if spec.surfaces is not None:  # the one formation is only their template
                    avoid = _surface_avoid(tg, active, spec.surfaces.k)
                    self.log.extend(surface_changes(t, last_avoid, avoid))
                    last_avoid = avoid
                elif last_shape is not None and shape != last_shape and spec.convoy is None:
                    self.log.append(
                        f"t = {t:.2f} s: formation now R_star = {f.R_star:g}, "
                        f"gamma = {f.gamma:g}, dR_avoid = {f.dR_avoid:.3g}"
                    )
                last_shape = shape
                snap = (active, f, tg.record_center, tg.record_heading, vehicles, avoid)
                if k == steps or (spec.record_every and k % spec.record_every == 0):
                    rec.add(t, backend.read(self.state), *snap)
                    recorded_k = k
                if k == steps:
                    break
                if stop is not None and stop():
                    raise KeyboardInterrupt
                self.state = backend.step(
                    self.state, Snapshot(t, fixes, active, tg, perp, vehicles, heard, radii, kappas)
                )
                k_state = k + 1
                if progress is not None:
                    progress(k + 1, steps)
        except KeyboardInterrupt:
            interrupted = True
            if snap is not None and k_state > recorded_k:
                # Keep the state reached too (with the formation of the step that led to it).
                rec.add(k_state * spec.dt, backend.read(self.state), *snap)
            self.log.append(
                f"interrupted at t = {k_state * spec.dt:.2f} s; kept {rec.count} recorded "
                + ("step" if rec.count == 1 else "steps")
            )
        self.state = backend.read(self.state)
        meta = spec.run_meta()
        meta.update(
            seed=spec.seed,
            dt=spec.dt,
            record_every=spec.record_every,
            log=self.log,
            interrupted=interrupted,
            steps_done=rec.count,
        )
        return rec.trajectory(sw.vehicle_radius, meta)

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


def simulate(spec: RunSpec, progress: Callable[[int, int], None] | None = None) -> Trajectory:
    """Run a simulation and return its trajectory (a truncated one, marked, on Ctrl-C)."""
    return Engine(spec).run(progress)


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
