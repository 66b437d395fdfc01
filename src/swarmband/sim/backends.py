"""The step backends: given one snapshot, the command phase (every robot's field vector)
and the vehicle phase (every robot moved), each backend saying which runs it supports.

The engine's loop (:class:`swarmband.sim.Engine`) runs the phases every backend shares
(membership, communication, targets, record); a backend, chosen once per run by
:func:`choose_backend` (the first of the preferred ones whose :meth:`~StepBackend.supports`
answers None) or named by the caller (:func:`backend_for`), runs the command and vehicle
phases:

- :class:`NumpyStep` (``"numpy"``), the reference: the vectorised functions of
  :mod:`swarmband.fields` and :mod:`swarmband.dynamics`; it supports every run.
- :class:`CompiledStep` (``"compiled"``): the compiled kernels of :mod:`swarmband.kernels`
  for any run the kernels can read (not (25)'s printed square root), state copied in and out
  each step.
- :class:`ResidentStep` (``"resident"``): the same kernels with the swarm kept inside them
  between steps, where nothing per robot changes (all robots active, exact positions,
  perfect links, no convoy, one holonomic or unicycle model); the state is read back only to
  record it.

``sim.search`` is honoured by each: ``dense`` all pairs, ``kdtree`` a spatial index (a k-d
tree for NumPy, the cell list compiled), ``auto`` by the swarm's size. The backends are
told what the robots heard (:class:`Heard`) and do their own neighbour search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from swarmband.control.sensing import sense_mask
from swarmband.dynamics import HolonomicParams, UnicycleParams
from swarmband.errors import InvalidInput
from swarmband.fields import formation_field, pairwise_avoidance, sparse_avoidance
from swarmband.fields.avoid import edge_avoidance
from swarmband.fields.combined import feedforward, steering
from swarmband.fields.even import spacing_correction as reference_correction
from swarmband.fields.neighbours import DENSE_LIMIT
from swarmband.formations import Formation
from swarmband.sim.dispersion import DISPERSED
from swarmband.sim.spacing import Guard, even_commands
from swarmband.sim.targets import Targets

if TYPE_CHECKING:
    from swarmband.kernels import FastSwarm

# The compiled backends import swarmband.kernels where they run (typed, as every import):
# Numba and the kernels take about half a second to import, which a run on the reference
# backend (and every start of the command line) need not pay.

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


#: ``sim.search`` -> the compiled kernels' neighbour search.
COMPILED_SEARCH: dict[str, Literal["auto", "dense", "cells"]] = {
    "auto": "auto",
    "dense": "dense",
    "kdtree": "cells",
}

#: A snapshot's obstacles where it has none: ``[0, 2]``.
NO_OBSTACLES: Array = np.zeros((0, 2))


@dataclass(frozen=True, kw_only=True)
class Heard:
    """What the robots believe of each other in one step (from :class:`~.comms.Network`).

    With perfect links one picture is shared: ``positions [n, 2]`` (each member's last
    broadcast) and ``fresh [n]`` (heard from within the timeout). With lossy or latent links
    each robot has its own: ``positions [n, n, 2]``, row i what robot i last heard, and
    ``fresh [n, n]``.
    """

    positions: Array
    fresh: BoolArray

    @property
    def shared(self) -> bool:
        return self.positions.ndim == 2


@dataclass(frozen=True, kw_only=True)
class Snapshot:
    """What a step starts from: the time, what each robot measured of itself, who is active,
    what each steers to, N_perp on (1) or off (0), the obstacles (convoy vehicles), and what
    the robots heard of each other."""

    t: float
    fixes: Array  # [n, 2]
    active: BoolArray  # [n]
    targets: Targets
    perp: float
    obstacles: Array | None  # [k, 2]
    heard: Heard
    obstacle_radii: Array | None = None  # [k]; None: every obstacle a point
    obstacle_kappa: Array | None = None  # [k]; NaN (or None): the robots' kappa


class StepBackend(Protocol):
    """Computes every robot's command from one snapshot, then moves them all."""

    #: How a caller names it (``simulate(..., backend="numpy")``).
    name: ClassVar[str]
    #: The backend holds the state between steps, and membership and positions are exact
    #: and fixed: the loop may skip its per-robot bookkeeping.
    static: ClassVar[bool]

    def supports(self, spec: Any) -> str | None:
        """None where the backend can run ``spec``; else why not, in one line."""
        ...

    def step(self, state: Array, snap: Snapshot) -> Array:
        """The state ``[n, 4]`` after one step from ``state`` (a static backend returns its
        argument unchanged and keeps the state itself; see :meth:`read`)."""
        ...

    def read(self, state: Array) -> Array:
        """The current state ``[n, 4]`` (``state`` itself unless the backend holds it)."""
        ...


def kdtree_pairs(
    pos: Array, seen: BoolArray, radius: float
) -> tuple[Array, npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """The sensing pairs ``(pos, i, j)`` (both directions) among the ``seen`` robots."""
    idx = np.nonzero(seen)[0]
    if idx.size < 2 or not math.isfinite(radius):
        m = sense_mask(pos, radius, seen)
        i, j = np.nonzero(m)
        return pos, i, j
    pairs = cKDTree(pos[idx]).query_pairs(radius, output_type="ndarray")
    a, b = idx[pairs[:, 0]], idx[pairs[:, 1]]
    return pos, np.r_[a, b], np.r_[b, a]


def _table_mask(own: Array, heard: Heard, active: BoolArray, radius: float) -> BoolArray:
    """``[n, n]`` whom each robot senses in its own picture: fresh, within the radius of its
    own fix, never itself; inactive robots sense nobody."""
    d = own[:, None, :] - heard.positions
    mask = heard.fresh & (np.hypot(d[..., 0], d[..., 1]) <= radius) & active[:, None]
    np.fill_diagonal(mask, False)
    return mask


def reference_neighbours(
    spec: Any, own: Array, active: BoolArray, heard: Heard, radius: float | None = None
) -> tuple[Any, ...]:
    """Who each robot senses, and where it believes they are, as :func:`desired_velocities`
    takes it: ``(q, mask)`` or, for a large swarm with perfect links, sparse pairs
    ``(positions, i, j)``. A member gone silent is still avoided, where it was last heard,
    until the timeout. ``radius``: metres, the sensing radius unless given."""
    sw = spec.swarm
    rad = sw.sensing_radius if radius is None else radius
    if not heard.shared:
        return heard.positions, _table_mask(own, heard, active, rad)
    q, seen = heard.positions, heard.fresh
    if spec.search == "dense" or (spec.search == "auto" and sw.n <= DENSE_LIMIT):
        return q, sense_mask(q, rad, seen) & active[:, None]
    pos, i, j = kdtree_pairs(q, seen, rad)
    keep = active[i]
    return pos, i[keep], j[keep]


def desired_velocities(
    snap: Snapshot,
    neighbours: tuple[Any, ...],
    flow: float,
    sensing_radius: float,
    sqrt: bool = False,
    ids: npt.NDArray[np.intp] | None = None,
) -> Array:
    """Every robot's field vector of (28)/(30) from one snapshot: the field of its targets,
    the repulsion of the neighbours it senses and of the snapshot's obstacles (within the
    sensing radius); zero for inactive robots.

    Args:
        snap: the snapshot (``fixes`` ``[n, 2]``, the robots' own positions as they
            measure them).
        neighbours: either ``(q [n, m, 2] or [m, 2], mask [n, m])`` or sparse pairs
            ``(positions [n, 2], i [P], j [P])`` (:func:`reference_neighbours`).
        flow: the N_perp flow direction (+1 front, -1 back).
        sensing_radius: metres.
        sqrt: (25) read with its printed square root.
        ids: ``[n]`` the robots' ids for the tie-break of coincident robots (E23); None:
            their rows.

    Returns:
        ``[n, 2]``.
    """
    own, tg = snap.fixes, snap.targets
    obstacles = snap.obstacles if snap.obstacles is not None else NO_OBSTACLES
    v = formation_field(
        own, tg.center, tg.heading, tg.fp, perp=snap.perp, flow=flow, line=tg.line
    )  # fmt: skip
    v = reference_repulsion(
        own, tg.fp, neighbours, obstacles, sensing_radius, v, snap.obstacle_radii,
        snap.obstacle_kappa, sqrt, ids,
    )  # fmt: skip
    out: Array = np.where(snap.active[:, None], v, 0.0)
    return out


def reference_repulsion(
    own: Array,
    fp: Any,
    neighbours: tuple[Any, ...],
    obstacles: Array,
    sensing_radius: float,
    base: Array | float = 0.0,
    radii: Array | None = None,
    kappa: Array | None = None,
    sqrt: bool = False,
    ids: npt.NDArray[np.intp] | None = None,
) -> Array:
    """``base`` (the field, or 0) plus the repulsion (26), summed as (28) sums them
    (:func:`~swarmband.fields.combined.steering`): from the sensed neighbours (as
    :func:`desired_velocities` takes them), then from the obstacles (of ``radii``),
    ``[n, 2]``; ``sqrt``: (25) read with its printed square root; ``ids`` ``[n]``: the
    robots' ids for the tie-break (E23), None: their rows."""
    if len(neighbours) == 2:
        q, mask = neighbours
        members = pairwise_avoidance(
            own, q, mask, fp.alpha_avoid, fp.dR_avoid, fp.kappa, p_ids=ids, q_ids=ids,
            sqrt=sqrt,
        )  # fmt: skip
    else:
        q, i, j = neighbours
        members = sparse_avoidance(
            q, i, j, fp.alpha_avoid, fp.dR_avoid, fp.kappa, ids=ids, sqrt=sqrt
        )  # fmt: skip
    rest: Array | float = 0.0
    if obstacles.shape[0]:
        rest = obstacle_avoidance(own, obstacles, sensing_radius, fp, radii, kappa, sqrt)
    out: Array = steering(base, members, rest, 0.0)
    return out


def obstacle_avoidance(
    own: Array,
    obstacles: Array,
    sensing_radius: float,
    fp: Any,
    radii: Array | None = None,
    kappa: Array | None = None,
    sqrt: bool = False,
) -> Array:
    """The repulsion (26) of ``obstacles`` ``[k, 2]`` on each robot ``[n, 2]`` that senses them
    within its radius, with each robot's S_avoid constants (``fp``: scalars or ``[n]``); with
    ``radii`` ``[k]``, from their edges, with their own ``kappa`` ``[k]`` where not NaN
    (:func:`~swarmband.fields.avoid.edge_avoidance`)."""
    d = own[:, None, :] - obstacles[None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    if radii is not None:
        seen = dist - radii[None, :] <= sensing_radius
        return edge_avoidance(
            own, obstacles, radii, seen, fp.alpha_avoid, fp.dR_avoid, fp.kappa, kappa, sqrt
        )  # fmt: skip
    out: Array = pairwise_avoidance(
        own,
        obstacles,
        dist <= sensing_radius,
        fp.alpha_avoid,
        fp.dR_avoid,
        fp.kappa,
        sqrt=sqrt,
    )
    return out


class NumpyStep:
    """The reference step: (28)/(30) from :mod:`swarmband.fields`, the repulsion over the
    neighbours each robot senses or hears (:func:`reference_neighbours`), the vehicle models
    of the fleet. It supports every run."""

    name: ClassVar[str] = "numpy"
    static: ClassVar[bool] = False

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.gain = np.reshape(spec.swarm.gain, (-1, 1))
        even = spec.plan.even
        self.guard = (
            None if even is None else Guard.of(even, spec.swarm.fleet, spec.swarm.vehicle_radius)
        )
        self.sqrt = spec.plan.base.avoid == "sqrt"  # (25)'s printed reading (E6)
        # The command phase, chosen once: the paper's field or the even mode's.
        self._command = self._paper if even is None else self._even

    @classmethod
    def supports(cls, spec: Any) -> str | None:
        return None

    def step(self, state: Array, snap: Snapshot) -> Array:
        return self.move(state, self._command(snap, state, None), snap)

    def commands(
        self, snap: Snapshot, state: Array | None = None, ids: npt.NDArray[np.intp] | None = None
    ) -> Array:
        """The command phase: every robot's field vector (28)/(30), or the even mode's (zero
        for inactive robots; with its contact guard where the ``state`` ``[n, 4]`` is
        given).

        ``ids`` ``[m]``: which robots the snapshot's m rows are, in the order of their ids,
        where it lays out only some of the swarm (a robot's own process: itself and the
        members it hears); the spec's per-robot terms are cut to those rows and the
        tie-break of coincident robots (E23) takes their ids. None: every robot, in order.
        """
        return self._command(snap, state, ids)

    def _paper(
        self, snap: Snapshot, state: Array | None, ids: npt.NDArray[np.intp] | None
    ) -> Array:
        """(28)/(30) over the neighbours each robot senses or hears, and the obstacles (as
        :func:`desired_velocities`)."""
        spec, sw = self.spec, self.spec.swarm
        nb = reference_neighbours(spec, snap.fixes, snap.active, snap.heard)
        return desired_velocities(snap, nb, spec.plan.flow, sw.sensing_radius, self.sqrt, ids)

    def _even(self, snap: Snapshot, state: Array | None, ids: npt.NDArray[np.intp] | None) -> Array:
        """The even mode's field: the repulsion (26) as in (28), the spacing correction over
        the neighbours each robot hears within its listening range, the contact guard."""
        spec, sw, tg = self.spec, self.spec.swarm, snap.targets
        even = spec.plan.even
        assert even is not None
        nb = reference_neighbours(spec, snap.fixes, snap.active, snap.heard)
        obstacles = snap.obstacles if snap.obstacles is not None else NO_OBSTACLES
        rep = reference_repulsion(
            snap.fixes, tg.fp, nb, obstacles, sw.sensing_radius,
            radii=snap.obstacle_radii, kappa=snap.obstacle_kappa, sqrt=self.sqrt, ids=ids,
        )  # fmt: skip
        if tg.spacing_range != sw.sensing_radius:
            nb = reference_neighbours(spec, snap.fixes, snap.active, snap.heard, tg.spacing_range)
        guard = self.guard if ids is None or self.guard is None else _guard_rows(self.guard, ids)
        return even_commands(
            even, snap.fixes, tg, snap.perp, spec.plan.flow, snap.active, nb, rep,
            reference_correction, guard, None if state is None else state[:, 2],
        )  # fmt: skip

    def move(self, state: Array, u: Array, snap: Snapshot) -> Array:
        """The vehicle phase: the fleet's vehicle models driven by the field vectors ``u``
        ``[n, 2]`` (plus the formation's own motion where the run feeds it forward);
        inactive robots stay."""
        spec = self.spec
        if spec.feedforward:
            # The paper's remedy for lag (Section VI-C): supply the formation's motion.
            ff = feedforward(snap.targets.center_velocity, self.gain)
            u = u + np.where(snap.active[:, None], ff, 0.0)
        new = spec.swarm.fleet.step(state, u, spec.dt)
        moved: Array = np.where(snap.active[:, None], new, state)
        return moved

    def read(self, state: Array) -> Array:
        return state


def _guard_rows(guard: Guard, rows: npt.NDArray[np.intp]) -> Guard:
    """The contact guard's per-robot terms of the robots ``rows`` ``[m]``."""
    return replace(
        guard, gain=guard.gain[rows], brake=guard.brake[rows], steered=guard.steered[rows],
        turn_radius=guard.turn_radius[rows], reverse=guard.reverse[rows],
        top_speed=guard.top_speed[rows],
    )  # fmt: skip


def _compiled_reason(spec: Any) -> str | None:
    """Why the compiled kernels cannot run ``spec`` (None: they can)."""
    if spec.plan.base.avoid == "sqrt":
        return (
            "formation.reading.avoid = 'sqrt' is not allowed with the compiled kernels: "
            "it runs on sim.kernel = 'numpy' only"
        )
    return None


class CompiledStep:
    """The compiled step for any run the kernels can read, the state copied in and out.

    Where every active robot steers to one formation, the fleet is one holonomic or unicycle
    model and nobody silent is still avoided, the fused kernels take both phases of the step
    (:meth:`step`: an :class:`~swarmband.kernels.EngineWorkspace`'s swarm). Otherwise
    (Ackermann or mixed fleets, per-robot formations after a join or a failure, a
    leader-follower line, the even mode, discs, silent members avoided until the timeout,
    lossy or latent links) the pair sums, the O(n k) part, run compiled
    (:func:`~swarmband.kernels.repulsion`, or :func:`~swarmband.kernels.table_repulsion`
    over what each robot heard), and the per-robot O(n) parts (the formation terms, the
    vehicle models) are the reference's own vectorised functions.
    """

    name: ClassVar[str] = "compiled"
    static: ClassVar[bool] = False

    def __init__(self, spec: Any) -> None:
        from swarmband.kernels import EngineWorkspace, fast_path_supported

        self.spec = spec
        self.reference = NumpyStep(spec)
        self.workspace = EngineWorkspace()
        self.repel_workspace = EngineWorkspace()
        self.search = COMPILED_SEARCH[spec.search]
        fleet = spec.swarm.fleet
        self.vehicle: HolonomicParams | UnicycleParams | None = (
            fleet.params(fleet.kinds[0]) if fast_path_supported(fleet) else None
        )
        # Chosen once: the command phase (the paper's field or the even mode's), and
        # whether the fused kernels may take a step (not the even mode's).
        even = spec.plan.even is not None
        self._command = self._even if even else self._paper
        self._fuses = self.vehicle is not None and not even

    @classmethod
    def supports(cls, spec: Any) -> str | None:
        return _compiled_reason(spec)

    def fuses(self, snap: Snapshot) -> bool:
        """Whether the fused kernels take both phases of the step from ``snap``: every active
        robot steers to one formation, all heard alike, nobody silent avoided and no discs
        (the fused kernels avoid the convoy's vehicles only, points of the robots' kappa)."""
        heard = snap.heard
        silent = heard.shared and bool(np.any(heard.fresh & ~snap.active))
        discs = snap.obstacle_radii is not None
        return self._fuses and snap.targets.uniform and heard.shared and not (silent or discs)

    def step(self, state: Array, snap: Snapshot) -> Array:
        """The new state ``[n, 4]``. Where :meth:`fuses`, both phases in the fused kernels:
        every active robot steers to the one formation ``targets.record`` (at the record's
        pose) by its fix, senses the active robots and the convoy's vehicles within the
        sensing radius, and moves; the inactive robots stand (speed 0). Else the command
        phase with the pair sums compiled and the reference's vehicle phase."""
        if not self.fuses(snap):
            return self.reference.move(state, self._command(snap, state), snap)
        from swarmband.kernels import integrate

        spec, tg, vehicle = self.spec, snap.targets, self.vehicle
        assert vehicle is not None
        new = np.array(state, dtype=np.float64)
        idx = np.flatnonzero(snap.active)
        obs = snap.obstacles if snap.obstacles is not None and snap.obstacles.shape[0] else None
        noisy = spec.comms.gps_sigma > 0  # the robots steer by their fixes
        if idx.size:
            sub, tie = new[idx], idx.astype(np.int64)  # robot i is the engine's idx[i] (E23)
            own = snap.fixes[idx] if noisy else sub[:, :2]
            at = sub
            if noisy or obs is not None:  # the field at the fixes; the vehicles move apart
                at = np.zeros((idx.size, 4))
                at[:, :2] = own
            fs = self.workspace.swarm_for(
                at, tg.record, center=tg.record_center, heading=tg.record_heading, ids=tie,
                vehicle=vehicle, sensing_radius=spec.swarm.sensing_radius, perp=snap.perp,
                flow=spec.plan.flow, search=self.search,
            )  # fmt: skip
            cv = tg.center_velocity if spec.feedforward else None
            if at is sub:
                fs.step(spec.dt, center_velocity=cv)
                new[idx] = fs.state
            else:
                rest: Array | float = 0.0
                if obs is not None:
                    d = own[:, None, :] - obs[None, :, :]
                    seen = np.hypot(d[..., 0], d[..., 1]) <= spec.swarm.sensing_radius
                    fp = tg.fp
                    rest = pairwise_avoidance(
                        own, obs, seen, fp.alpha_avoid, fp.dR_avoid, fp.kappa, p_ids=tie
                    )
                ff: Array | float = 0.0
                if cv is not None:
                    ff = feedforward(np.asarray(cv, dtype=np.float64), float(vehicle.gain))
                # the kernels' field vectors hold (23) and the members' repulsion already
                u = steering(fs.velocities(), 0.0, rest, ff)
                new[idx] = integrate(sub, u, spec.dt, vehicle)
        new[~snap.active, 3] = 0.0
        return new

    def commands(self, snap: Snapshot, state: Array | None = None) -> Array:
        """The command phase: every robot's field vector (28)/(30), as
        :func:`desired_velocities`, or the even mode's (guarded where the ``state`` is
        given), with the pair sums compiled."""
        return self._command(snap, state)

    def _paper(self, snap: Snapshot, state: Array | None) -> Array:
        """(28)/(30): the formation terms of the reference, the repulsion compiled."""
        tg = snap.targets
        v = formation_field(
            snap.fixes, tg.center, tg.heading, tg.fp, perp=snap.perp, flow=self.spec.plan.flow,
            line=tg.line,
        )  # fmt: skip
        out: Array = np.where(snap.active[:, None], self._repulsion(snap, v), 0.0)
        return out

    def _even(self, snap: Snapshot, state: Array | None) -> Array:
        """The even mode's field, the repulsion and the spacing correction compiled."""
        from swarmband.kernels import spacing_correction

        spec, tg = self.spec, snap.targets
        even = spec.plan.even
        assert even is not None
        rep = self._repulsion(snap, np.zeros_like(snap.fixes))
        heard = snap.heard
        if heard.shared:  # the pairs from a k-d tree at every size (not an [n, n] mask)
            pos, i, j = kdtree_pairs(heard.positions, heard.fresh, tg.spacing_range)
            keep = snap.active[i]
            nb: tuple[Any, ...] = (pos, i[keep], j[keep])
        else:
            nb = reference_neighbours(spec, snap.fixes, snap.active, heard, tg.spacing_range)
        return even_commands(
            even, snap.fixes, tg, snap.perp, spec.plan.flow, snap.active, nb, rep,
            spacing_correction, self.reference.guard, None if state is None else state[:, 2],
        )  # fmt: skip

    def _repulsion(self, snap: Snapshot, v: Array) -> Array:
        """``v`` plus the repulsion (26) of every robot, summed as in (28) (added in place),
        the pair sums compiled: the active robots among themselves, silent members until
        the timeout (or what each robot heard, over lossy links), and the obstacles."""
        sw, tg = self.spec.swarm, snap.targets
        own, active, heard, fp = snap.fixes, snap.active, snap.heard, tg.fp
        n = own.shape[0]
        alpha, dR, kappa = (
            np.broadcast_to(np.asarray(x, dtype=np.float64), (n,))
            for x in (fp.alpha_avoid, fp.dR_avoid, fp.kappa)
        )
        if heard.shared:
            idx = np.flatnonzero(active)
            if idx.size:
                v[idx] += self._among(own[idx], idx, alpha[idx], dR[idx], kappa[idx])
            silent = np.flatnonzero(heard.fresh & ~active)
            if silent.size:  # failed members, avoided where last heard until the timeout
                q = heard.positions[silent]
                d = own[:, None, :] - q[None, :, :]
                seen = (np.hypot(d[..., 0], d[..., 1]) <= sw.sensing_radius) & active[:, None]
                v += pairwise_avoidance(
                    own, q, seen, alpha, dR, kappa, p_ids=np.arange(n), q_ids=silent
                )
        else:
            v += self._table(own, heard, active, alpha, dR, kappa)
        if snap.obstacles is not None and snap.obstacles.shape[0]:
            v += obstacle_avoidance(
                own, snap.obstacles, sw.sensing_radius, fp, snap.obstacle_radii, snap.obstacle_kappa
            )  # fmt: skip
        return v

    def _table(
        self, own: Array, heard: Heard, active: BoolArray, alpha: Array, dR: Array, kappa: Array
    ) -> Array:
        """``[n, 2]`` the repulsion of what each robot heard (its own table, lossy or latent
        links), compiled."""
        from swarmband import kernels

        n = own.shape[0]
        mask = _table_mask(own, heard, active, self.spec.swarm.sensing_radius)
        rx, ry = np.empty(n), np.empty(n)
        q = heard.positions
        run = (
            kernels.table_repulsion if n >= kernels.PARALLEL_MIN else kernels.table_repulsion_serial
        )
        c = np.ascontiguousarray
        run(
            c(own[:, 0]), c(own[:, 1]), c(q[..., 0]), c(q[..., 1]), mask, c(alpha), c(dR),
            c(kappa), rx, ry,
        )  # fmt: skip
        return np.stack([rx, ry], axis=-1)

    def _among(
        self, p: Array, ids: npt.NDArray[np.intp], alpha: Array, dR: Array, kappa: Array
    ) -> Array:
        """The active robots' repulsion among themselves: one compiled pass per set of
        S_avoid constants (robots that know different member counts may hold different
        dR_avoid; each set's robots take the rows of its pass)."""
        from swarmband.kernels import EngineWorkspace, repulsion

        sw = self.spec.swarm
        sets, which = np.unique(np.stack([alpha, dR, kappa], axis=-1), axis=0, return_inverse=True)
        which = which.reshape(-1)
        out = np.empty_like(p)
        for g, (a, r, k) in enumerate(sets):
            ws = self.repel_workspace if len(sets) == 1 else EngineWorkspace()
            u = repulsion(
                p,
                alpha_avoid=float(a),
                dR_avoid=float(r),
                kappa=float(k),
                sensing_radius=sw.sensing_radius,
                ids=ids,
                search=self.search,
                workspace=ws,
            )
            rows = which == g
            out[rows] = u[rows]
        return out

    def read(self, state: Array) -> Array:
        return state


def static_reason(spec: Any, who: str, cars: bool = False) -> str | None:
    """Why ``who`` (kernels that keep every robot as it started, one formation for all,
    the targets a function of time alone) cannot run ``spec``; None: they can. The even
    mode is the caller's to judge; ``cars``: the kernels take a fleet of Ackermann cars
    too."""
    from swarmband.kernels import fast_path_supported

    one_model = fast_path_supported(spec.swarm.fleet, cars=cars)
    models = "holonomic, unicycle or Ackermann" if cars else "holonomic or unicycle"
    reason = _compiled_reason(spec)
    if reason is not None:
        return reason
    ms = spec.swarm.membership
    needs = (
        (not np.any(ms.join_time > 0), "robots that join after the start"),
        (not np.any(np.isfinite(ms.fail_time)), "robots that fail"),
        (spec.comms.gps_sigma == 0.0, "GPS noise (comms.gps_sigma > 0)"),
        (spec.comms.perfect_links, "lossy or latent links"),
        (spec.convoy is None, "a [convoy]"),
        (spec.obstacles is None, "[obstacles]"),
        (spec.leader_follower is None, "a [leader_follower] line"),
        (one_model, f"a fleet other than one {models} model (one value per parameter)"),
        (spec.surfaces is None, "[[surfaces]]"),
        # Section V-A's test reads every robot's position each step, which stays inside
        (spec.plan.perp_until != DISPERSED, f"formation.perp_until = '{DISPERSED}'"),
    )  # fmt: skip
    for ok, what in needs:
        if not ok:
            return f"{who} keep every robot as it started: not with {what}"
    return None


class ResidentStep:
    """The compiled swarm kept inside the kernels between steps (no copies in and out); the
    formation is repacked only when it changes (the plan's formation, or N_perp)."""

    name: ClassVar[str] = "resident"
    static: ClassVar[bool] = True

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.swarm: FastSwarm | None = None
        self._packed: tuple[Formation, float] | None = None
        self.search = COMPILED_SEARCH[spec.search]

    @classmethod
    def supports(cls, spec: Any) -> str | None:
        """None where nothing per robot changes: all robots active throughout, exact
        positions, perfect links, no convoy, no obstacles, one surface, no leader-follower
        line, no even mode, N_perp not switched by the robots' dispersion, and the fleet one
        holonomic or unicycle model."""
        reason = static_reason(spec, "the resident kernels")
        if reason is None and spec.plan.even is not None:
            return (
                "the resident kernels keep every robot as it started: not with "
                "formation.spacing = 'even'"
            )
        return reason

    def step(self, state: Array, snap: Snapshot) -> Array:
        from swarmband.kernels import FastSwarm

        spec, sw, tg = self.spec, self.spec.swarm, snap.targets
        here = tg.record.replace(center=tg.record_center, heading=tg.record_heading)
        if self.swarm is None:
            vehicle = sw.fleet.params(sw.fleet.kinds[0])
            assert isinstance(vehicle, HolonomicParams | UnicycleParams)
            self.swarm = FastSwarm(
                state, here, vehicle=vehicle, sensing_radius=sw.sensing_radius,
                perp=snap.perp, flow=spec.plan.flow, search=self.search,
            )  # fmt: skip
        elif self._packed != (tg.record, snap.perp):  # the formation itself changed
            self.swarm.set_formation(here, perp=snap.perp)
        self._packed = (tg.record, snap.perp)
        self.swarm.step(
            spec.dt, center=tg.record_center, heading=tg.record_heading,
            center_velocity=tg.center_velocity if spec.feedforward else None,
        )  # fmt: skip
        return state

    def read(self, state: Array) -> Array:
        return state if self.swarm is None else self.swarm.state


class BackendKind(Protocol):
    """A backend class: built from a run's spec, and saying beforehand whether it can run it."""

    name: str

    def __call__(self, spec: Any) -> StepBackend: ...

    def supports(self, spec: Any) -> str | None: ...


#: The backends by name, as ``simulate(..., backend=NAME)`` takes them.
BACKENDS: dict[str, BackendKind] = {
    cls.name: cls for cls in (NumpyStep, CompiledStep, ResidentStep)
}


def choose_backend(spec: Any, compiled: bool) -> StepBackend:
    """The backend of a run, chosen once: the first that supports it of the compiled ones
    (resident, then copying) where the run takes the compiled kernels, else the reference.

    Raises:
        InvalidInput: no preferred backend supports the run (the last one's reason).
    """
    reason = None
    for kind in (ResidentStep, CompiledStep) if compiled else (NumpyStep,):
        reason = kind.supports(spec)
        if reason is None:
            return kind(spec)
    raise InvalidInput(reason)


def backend_for(spec: Any, backend: str | StepBackend | None, compiled: bool) -> StepBackend:
    """The backend a caller named (one of :data:`BACKENDS`, or a backend object), checked
    against ``spec``; None: :func:`choose_backend`.

    Raises:
        InvalidInput: an unknown name, or a backend that does not support the run (why).
    """
    if backend is None:
        return choose_backend(spec, compiled)
    if isinstance(backend, str):
        kind = BACKENDS.get(backend)
        if kind is None:
            raise InvalidInput(
                f"backend = {backend!r} is not allowed: must be one of {', '.join(BACKENDS)}"
            )
        _check(kind, spec)
        return kind(spec)
    _check(backend, spec)
    return backend


def _check(backend: BackendKind | StepBackend, spec: Any) -> None:
    reason = backend.supports(spec)
    if reason is not None:
        raise InvalidInput(f"backend {backend.name!r} does not support this run: {reason}")
