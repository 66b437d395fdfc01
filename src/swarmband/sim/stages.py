"""The targets phase of a step: what each robot steers to, as stages composed per run.

:class:`Formations` always begins it: the plan's formation for the member count each robot
knows, placed at the step's :class:`Pose` (the centre path's, the convoy's enclosing ellipse
or the centre a robot heard). The stages a run's spec needs follow, in this order, each
taking the :class:`Steer` so far and returning it refined (:func:`target_stages`):

- :class:`LeaderFollowerStage`: Section VI-B, each following robot steers to a line around
  its predecessor;
- :class:`CenterBroadcastStage`: Section VI-A, each robot steers to the centre it last
  received over the radio;
- :class:`SurfacesStage`: (5), each robot steers to its own surface (with the even mode, its
  dR_avoid re-chosen for the members it counts there);
- :class:`EvenStage`: the even mode's listening range and arc walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from swarmband.formations import Formation, Surfaces
from swarmband.sim.convoy import enclosing_ellipse
from swarmband.sim.events import stack_params
from swarmband.sim.targets import Targets

if TYPE_CHECKING:
    from swarmband.sim.engine import RunSpec
    from swarmband.sim.radio import CenterRadio
    from swarmband.sim.spacing import EvenSpacing

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]
Pairs = list[tuple[Formation, int]]


@dataclass(frozen=True, kw_only=True)
class Pose:
    """Where the formation is at one step: ``center`` (m), ``heading`` (rad), ``velocity``
    ``[2]`` (m/s), and the convoy's ellipse (``{"R_star": A, "gamma": B / A}``; None: the
    plan's own shape)."""

    center: tuple[float, float]
    heading: float
    velocity: Array
    shape: dict[str, Any] | None = None


@dataclass(frozen=True, kw_only=True)
class Sight:
    """What the targets phase knows of the m robots it lays out at time ``t``: each one's own
    fix ``[m, 2]``, who is active ``[m]``, the members each counts (None: the active ones;
    ``[m]`` one picture; ``[m, m]`` row i robot i's) and what each heard of the others over
    lossy links (``[m, m, 2]``; None: the fixes, shared).

    ``rows``: the ids of the robots the rows stand for, ``[m]`` in id order; None: row i is
    robot i of the whole swarm (the simulator). A robot's process lays out itself and the
    members it hears, and gives ``leads``: ``[m, 2]`` where each row's leader-follower
    predecessor is as that robot last heard it (Section VI-B), the predecessor being one it
    may not hear now."""

    t: float
    own: Array
    active: BoolArray
    members: BoolArray | None = None
    table: Array | None = None
    rows: IntArray | None = None
    leads: Array | None = None

    def ids(self) -> IntArray:
        """``[m]`` the ids of the robots the rows stand for."""
        return np.arange(self.active.shape[0]) if self.rows is None else self.rows


@dataclass(frozen=True, kw_only=True)
class Steer:
    """The targets so far, with what later stages read of how they were made: the
    formations of the member counts known (``forms``; robot i's is ``forms[inv[i]]``, all
    ``forms[0]`` where ``inv`` is None) and the even mode's ``(formation, count)`` entries
    (``pairs``; robot i's is ``pairs[entry[i]]``, all ``pairs[0]`` where ``entry`` is
    None)."""

    targets: Targets
    forms: list[Formation]
    inv: IntArray | None
    pairs: Pairs
    entry: IntArray | None


class Stage(Protocol):
    """One stage of the targets phase."""

    def __call__(self, steer: Steer, sight: Sight) -> Steer: ...


class PathPose:
    """The centre path's pose at time t."""

    def __init__(self, spec: RunSpec) -> None:
        self.path = spec.center

    def __call__(self, t: float) -> Pose:
        p = self.path.position(t)
        moving = self.path.t.shape[0] > 1
        return Pose(
            center=(float(p[0]), float(p[1])),
            heading=self.path.heading(t),
            velocity=self.path.velocity(t) if moving else np.zeros(2),
        )


class ConvoyPose:
    """The convoy's enclosing ellipse (its axis from the last vehicle to the lead; bunched
    up, the lead's heading on the road), moving as its centre moved since the last step."""

    def __init__(self, spec: RunSpec) -> None:
        self.spec = spec
        self.margin, self.dt = spec.convoy_margin, spec.dt
        self.prev: Array | None = None
        self.road: tuple[Array, Array] | None = None

    def vehicles(self, k: int) -> tuple[Array, float]:
        """Where the convoy's vehicles are at step k (``[m, 2]``) and its lead's heading."""
        if self.road is None:  # the whole road at once (the run's steps)
            assert self.spec.convoy is not None
            self.road = self.spec.convoy.positions(np.arange(self.spec.steps + 1) * self.dt)
        pos, hdg = self.road
        return pos[k], float(hdg[k, 0])

    def __call__(self, vehicles: Array, lead_heading: float) -> Pose:
        tail_to_lead = vehicles[0] - vehicles[-1]
        hdg = (
            math.atan2(tail_to_lead[1], tail_to_lead[0])
            if math.hypot(*tail_to_lead) > 1.0
            else lead_heading
        )
        c, hdg, A, B = enclosing_ellipse(vehicles, hdg, self.margin)
        center = (float(c[0]), float(c[1]))
        vel = np.zeros(2) if self.prev is None else (np.asarray(center) - self.prev) / self.dt
        self.prev = np.asarray(center)
        return Pose(center=center, heading=hdg, velocity=vel, shape={"R_star": A, "gamma": B / A})


class Formations:
    """The first stage: the plan's formation for the member count each active robot knows
    (robots that know different swarm sizes may steer to different formations), as the
    plan hands it out (:meth:`~swarmband.sim.events.FormationPlan.at`, cached with its field
    constants: it changes only with the scheduled changes applied, the members known and
    the convoy's ellipse)."""

    def __init__(self, spec: RunSpec) -> None:
        self.plan = spec.plan
        self.reach = spec.swarm.sensing_radius

    def __call__(
        self, t: float, known: npt.NDArray[np.int64], pose: Pose, active: BoolArray
    ) -> Steer:
        """The formations of the rows laid out: ``known`` ``[m]`` the member count each row
        knows, ``active`` ``[m]``."""
        ka = known[active]
        inv: IntArray | None = None
        if ka.size == 0 or ka.min() == ka.max():  # the usual case: one formation for all
            counts = [int(ka[0]) if ka.size else 1]
            f, fp = self.plan.at(t, counts[0], pose.shape)
            forms = [f]
            major = 0
        else:
            uniq, inv_a = np.unique(ka, return_inverse=True)
            counts = [int(k) for k in uniq]
            forms = [self.plan.at(t, int(k), pose.shape)[0] for k in uniq]
            inv = np.zeros(active.shape[0], dtype=np.intp)
            inv[active] = inv_a
            major = int(np.argmax(np.bincount(inv_a, minlength=len(uniq))))
            fp = stack_params(forms, inv)
        # Shared terms stay scalars (they broadcast); later stages make them per robot.
        tg = Targets(
            center=np.asarray(pose.center, dtype=np.float64), heading=pose.heading, fp=fp,
            line=forms[0].is_line, record=forms[major],
            center_velocity=np.asarray(pose.velocity, dtype=np.float64),
            record_center=pose.center, record_heading=pose.heading, uniform=inv is None,
            spacing_range=self.reach,
        )  # fmt: skip
        pairs = list(zip(forms, counts, strict=True))
        return Steer(targets=tg, forms=forms, inv=inv, pairs=pairs, entry=inv)


class LeaderFollowerStage:
    """Section VI-B: robot ``order[0]`` (alpha) steers to its formation; each following robot
    to the line (30) around its predecessor, where it measures or heard it."""

    def __init__(self, spec: RunSpec) -> None:
        lf = spec.leader_follower
        assert lf is not None
        self.alpha = lf.order[0]
        #: ``[n]`` each robot's predecessor (-1: alpha's).
        self.pred = np.full(spec.swarm.n, -1, dtype=np.intp)
        self.pred[np.asarray(lf.order[1:], dtype=np.intp)] = lf.order[:-1]
        self.beta = spec.plan.base.replace(
            shape="line", R_star=lf.spacing, gamma=1.0, dR_in=lf.dR, dR_out=lf.dR,
            center=(0.0, 0.0), heading=0.0,
        )  # fmt: skip

    def __call__(self, steer: Steer, sight: Sight) -> Steer:
        tg, ids = steer.targets, sight.ids()
        m = ids.shape[0]
        alpha = ids == self.alpha
        beta = np.flatnonzero(~alpha)  # the rows that follow
        major = 0 if steer.inv is None or not alpha.any() else int(steer.inv[alpha][0])
        allf = [steer.forms[major], self.beta]
        which = (~alpha).astype(np.intp)
        centers = np.broadcast_to(tg.center, (m, 2)).copy()
        centers[beta] = self.leads(sight, beta, self.pred[ids[beta]])
        headings = np.full(m, tg.heading)
        headings[beta] = 0.0
        cvel = np.broadcast_to(tg.center_velocity, (m, 2)).copy()
        cvel[beta] = 0.0
        line = np.ones(m, dtype=bool)
        line[alpha] = allf[0].is_line
        tg = replace(
            tg, center=centers, heading=headings, fp=stack_params(allf, which), line=line,
            record=allf[0], center_velocity=cvel, uniform=False,
        )  # fmt: skip
        return replace(steer, targets=tg)

    @staticmethod
    def leads(sight: Sight, beta: IntArray, pred: IntArray) -> Array:
        """``[k, 2]`` where the following rows ``beta`` know their predecessors (ids
        ``pred``): as given, as heard over lossy links, or their fixes."""
        if sight.leads is not None:
            return sight.leads[beta]
        assert sight.rows is None, "a robot's own layout gives where its predecessor is"
        return sight.own[pred] if sight.table is None else sight.table[beta, pred]


class CenterBroadcastStage:
    """Section VI-A: each robot steers to the newest centre broadcast it has, the centre as
    it was when it was sent (``[n, 2]`` centres, ``[n]`` headings, ``[n, 2]`` velocities)."""

    def __init__(self, spec: RunSpec, radio: CenterRadio) -> None:
        self.path = spec.center
        self.radio = radio

    def __call__(self, steer: Steer, sight: Sight) -> Steer:
        path = self.path
        sent = self.radio.heard(sight.t)
        if sight.rows is not None:
            sent = sent[sight.rows]
        times, which = np.unique(sent, return_inverse=True)
        moving = path.t.shape[0] > 1
        c = np.array([path.position(float(s)) for s in times])
        h = np.array([path.heading(float(s)) for s in times])
        v = np.array([path.velocity(float(s)) if moving else np.zeros(2) for s in times])
        which = which.reshape(-1)
        tg = replace(
            steer.targets, center=c[which], heading=h[which], center_velocity=v[which],
            uniform=False,
        )  # fmt: skip
        return replace(steer, targets=tg)


class SurfacesStage:
    """(5): each robot steers to its own surface, ``surfaces.formations[surfaces.which[i]]``
    placed around the centre; with the even mode, each robot's with dR_avoid re-chosen for
    the members it counts there."""

    def __init__(self, spec: RunSpec) -> None:
        assert spec.surfaces is not None
        self.surfaces = spec.surfaces
        self.even = spec.plan.even
        self.cache: dict[bytes, tuple[Surfaces, Pairs]] = {}

    def __call__(self, steer: Steer, sight: Sight) -> Steer:
        sf, pairs, entry = self.surfaces, steer.pairs, steer.entry
        group = sf.which if sight.rows is None else sf.which[sight.rows]
        placed, which = sf, group
        if self.even is not None:  # its surface's dR_avoid for the members the robot knows
            counts = members_on_surface(group, sf.k, sight.active, sight.members)
            placed, pairs = self.shaped(group, counts, whole=sight.rows is None)
            entry = which = placed.which  # one entry per (surface, count)
        tg = steer.targets
        fp, centers, headings, line = placed.steer(tg.center, tg.heading, which)
        tg = replace(
            tg, center=centers, heading=headings, fp=fp, line=line,
            center_velocity=np.broadcast_to(tg.center_velocity, (group.shape[0], 2)),
            uniform=False, group=group,
        )  # fmt: skip
        return replace(steer, targets=tg, pairs=pairs, entry=entry)

    def shaped(
        self, group: IntArray, counts: npt.NDArray[np.int64], whole: bool = True
    ) -> tuple[Surfaces, Pairs]:
        """The surfaces as the rows steer to them, each row's with dR_avoid re-chosen by the
        even mode for the members it counts on its surface ``group`` (``counts [m]``), and
        the ``(surface, count)`` of each of them. ``whole``: the rows are the whole swarm.

        Robots of one surface that count its members alike share one entry; where they
        differ (lossy links), each count is a surface of its own, placed alike. Kept where
        each surface has one count, and for a robot's own layout (its few rows)."""
        even, sf = self.even, self.surfaces
        assert even is not None
        uniq, inv = np.unique(np.stack([group, counts]), axis=1, return_inverse=True)
        inv = inv.reshape(-1).astype(np.intp)
        alike = whole and uniq.shape[1] == sf.k  # then entry s is surface s, and inv is which
        key = uniq.tobytes() if alike else uniq.tobytes() + inv.tobytes()
        got = self.cache.get(key)
        if got is None:
            if len(self.cache) > 4096:
                self.cache.clear()
            pairs = [(sf.formations[int(s)], int(c)) for s, c in uniq.T]
            forms = tuple(even.shaped(f, c) for f, c in pairs)
            if alike:
                got = (sf if forms == sf.formations else Surfaces(forms, sf.which), pairs)
            else:
                got = (Surfaces(forms, inv), pairs)
            if alike or not whole:  # counts that change from step to step: not worth it
                self.cache[key] = got
        return got


def members_on_surface(
    group: IntArray, k: int, active: BoolArray, members: BoolArray | None
) -> npt.NDArray[np.int64]:
    """``[m]`` how many members each row counts on its own surface ``group`` ``[m]`` (of
    ``k``), itself included (at least 1).

    ``members``: None (the active robots, known to all), ``[m]`` (one picture for every
    row: perfect links, or a robot's own layout of those it hears) or ``[m, m]`` (row i:
    the members robot i heard from within the timeout, lossy or latent links). A robot
    counts the others of its surface it believes alive, and itself if it is active or among
    them (a silent member counts until the timeout)."""
    w = group
    if members is None or members.ndim == 1:  # one picture, shared
        m = active if members is None else members
        others = np.bincount(w[m], minlength=k)[w] - m
        itself = m | active
    else:
        itself = np.diagonal(members) | active
        m = members & (w[None, :] == w[:, None])
        np.fill_diagonal(m, False)
        others = m.sum(axis=1)
    return np.maximum(others + itself, 1).astype(np.int64)


class EvenStage:
    """The even mode: each robot listens (m + 1) even gaps of the members it counts on its
    surface (the neighbour query reaches the widest of the active robots'); along an arc,
    the walls half a gap beyond its end robots' places."""

    def __init__(self, spec: RunSpec) -> None:
        assert spec.plan.even is not None
        self.even: EvenSpacing = spec.plan.even
        self.reach = spec.swarm.sensing_radius

    def __call__(self, steer: Steer, sight: Sight) -> Steer:
        even, pairs, entry = self.even, steer.pairs, steer.entry
        r = np.array([even.spacing_range([even.gap(f, k)], self.reach) for f, k in pairs])
        own_reach = float(r[0]) if entry is None else r[entry]
        mine = np.broadcast_to(own_reach, sight.active.shape)[sight.active]
        reach = float(mine.max()) if mine.size else float(r.max())
        wall: Array | float = math.inf
        if even.arc_fraction is not None:
            walls = np.array([even.walls(f, k) for f, k in pairs])
            wall = float(walls[0]) if entry is None else walls[entry]
        tg = replace(steer.targets, wall=wall, spacing_range=reach, spacing_reach=own_reach)
        return replace(steer, targets=tg)


class Avoided:
    """What every robot avoids besides the swarm: the convoy's vehicles (points, of the
    robots' kappa) and the scenario's obstacles (discs of their own radii and kappa)."""

    def __init__(self, spec: RunSpec) -> None:
        obs = spec.obstacles if spec.obstacles is not None and spec.obstacles.k else None
        n_veh = spec.convoy.n_vehicles if spec.convoy is not None else 0
        self.obstacles = obs
        self.k = n_veh + (obs.k if obs is not None else 0)
        #: ``[k]`` radii (0: a vehicle) and kappas (NaN: the robots'); None without obstacles.
        self.radii = None if obs is None else np.concatenate([np.zeros(n_veh), obs.radius])
        self.kappa = None if obs is None else np.concatenate([np.full(n_veh, np.nan), obs.kappa])

    def at(self, t: float, vehicles: Array | None) -> Array | None:
        """``[k, 2]`` where they are at time t (the convoy's vehicles first); None: none."""
        if self.obstacles is None:
            return vehicles
        here = self.obstacles.at(t)
        return here if vehicles is None else np.concatenate([vehicles, here])


def target_stages(spec: RunSpec, radio: CenterRadio | None) -> list[Stage]:
    """The stages after :class:`Formations` that ``spec`` needs, in their order."""
    stages: list[Stage] = []
    if spec.leader_follower is not None:
        stages.append(LeaderFollowerStage(spec))
    if radio is not None:
        stages.append(CenterBroadcastStage(spec, radio))
    if spec.surfaces is not None:
        stages.append(SurfacesStage(spec))
    if spec.plan.even is not None:
        stages.append(EvenStage(spec))
    return stages
