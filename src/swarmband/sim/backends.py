"""The step backends: given one snapshot, compute every robot's command and move them all.

The engine's loop (:class:`swarmband.sim.Engine`) does what every backend shares: events,
communication, the formation centre, recording. A backend, chosen once per run by
:func:`choose_backend`, does "compute the commands and move":

- :class:`NumpyStep`, the reference: the vectorised functions of :mod:`swarmband.fields` and
  :mod:`swarmband.dynamics`, for every vehicle model, per-robot formations, leader-follower
  lines and the communication model.
- :class:`CompiledStep`: the compiled kernels of :mod:`swarmband.kernels` for any run (every
  vehicle model, per-robot formations, lossy links), state copied in and out each step.
- :class:`ResidentStep`: the same kernels with the swarm kept inside them between steps,
  where nothing per robot changes (all robots active, exact positions, perfect links, no
  convoy, one holonomic or unicycle model); the state is read back only to record it.

``sim.search`` is honoured by each: ``dense`` all pairs, ``kdtree`` a spatial index (a k-d
tree for NumPy, the cell list compiled), ``auto`` by the swarm's size. The backends are
told what the robots heard (:class:`Heard`) and do their own neighbour search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from swarmband.control.sensing import sense_mask
from swarmband.dynamics import HolonomicParams, UnicycleParams
from swarmband.errors import InvalidInput
from swarmband.fields import field_by_shape, pairwise_avoidance, sparse_avoidance
from swarmband.fields.avoid import edge_avoidance
from swarmband.fields.even import spacing_correction as reference_correction
from swarmband.formations import Formation
from swarmband.sim.spacing import Guard, even_commands
from swarmband.sim.targets import Targets

if TYPE_CHECKING:
    from swarmband.kernels import FastSwarm

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def _kernels() -> Any:
    """:mod:`swarmband.kernels`, imported by the compiled backends only: Numba and the
    kernels take about a second to import, which a run on the reference backend (and every
    start of the command line) need not pay."""
    import swarmband.kernels

    return swarmband.kernels


#: ``sim.search`` -> the compiled kernels' neighbour search.
COMPILED_SEARCH: dict[str, Literal["auto", "dense", "cells"]] = {
    "auto": "auto",
    "dense": "dense",
    "kdtree": "cells",
}

#: Above this many robots the reference's neighbour search is a k-d tree, not an [n, n] mask.
DENSE_LIMIT = 400


@dataclass(frozen=True)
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


@dataclass(frozen=True)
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

    #: The backend holds the state between steps, and membership and positions are exact
    #: and fixed: the loop may skip its per-robot bookkeeping.
    static: bool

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
    own: Array,
    targets: Targets,
    perp: float,
    flow: float,
    active: BoolArray,
    neighbours: tuple[Any, ...],
    obstacles: Array,
    sensing_radius: float,
    radii: Array | None = None,
    kappa: Array | None = None,
    sqrt: bool = False,
) -> Array:
    """Every robot's field vector of (28)/(30) from one snapshot.

    Args:
        own: ``[n, 2]`` each robot's own position as it measures it.
        targets: the formation terms per robot.
        perp, flow: N_perp on (1) or off (0); flow direction.
        active: ``[n]``; inactive robots get zero vectors.
        neighbours: either ``(q [n, m, 2] or [m, 2], mask [n, m])`` or sparse pairs
            ``(positions [n, 2], i [P], j [P])``.
        obstacles: ``[k, 2]`` positions every robot avoids within its sensing radius.
        sensing_radius: metres.
        radii: ``[k]`` the obstacles' radii (None: points); kappa: ``[k]`` their own kappa
            (NaN: the robots'); sqrt: (25) read with its printed square root.

    Returns:
        ``[n, 2]``.
    """
    v = field_by_shape(
        own, targets.center, targets.heading, targets.fp, perp=perp, flow=flow,
        line=targets.line,
    )  # fmt: skip
    v = reference_repulsion(
        own, targets.fp, neighbours, obstacles, sensing_radius, v, radii, kappa, sqrt
    )  # fmt: skip
    return np.where(active[:, None], v, 0.0)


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
) -> Array:
    """``base`` plus the repulsion (26) summed as in (28): from the sensed neighbours (as
    :func:`desired_velocities` takes them), then from the obstacles (of ``radii``),
    ``[n, 2]``; ``sqrt``: (25) read with its printed square root."""
    if len(neighbours) == 2:
        q, mask = neighbours
        v = base + pairwise_avoidance(
            own, q, mask, fp.alpha_avoid, fp.dR_avoid, fp.kappa, sqrt=sqrt
        )
    else:
        q, i, j = neighbours
        v = base + sparse_avoidance(q, i, j, fp.alpha_avoid, fp.dR_avoid, fp.kappa, sqrt=sqrt)
    if obstacles.shape[0]:
        v = v + obstacle_avoidance(own, obstacles, sensing_radius, fp, radii, kappa, sqrt)
    out: Array = v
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
    of the fleet."""

    static = False

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.gain = np.reshape(spec.swarm.gain, (-1, 1))
        self._no_obstacles = np.zeros((0, 2))
        even = spec.plan.even
        self.guard = (
            None if even is None else Guard.of(even, spec.swarm.fleet, spec.swarm.vehicle_radius)
        )
        self.sqrt = spec.plan.base.avoid == "sqrt"  # (25)'s printed reading (E6)

    def step(self, state: Array, snap: Snapshot) -> Array:
        return self.move(state, self.commands(snap, state), snap)

    def commands(self, snap: Snapshot, state: Array | None = None) -> Array:
        """Every robot's field vector (28)/(30), or the even mode's (zero for inactive
        robots; with its contact guard where the ``state`` ``[n, 4]`` is given)."""
        spec, sw = self.spec, self.spec.swarm
        nb = reference_neighbours(spec, snap.fixes, snap.active, snap.heard)
        obstacles = snap.obstacles if snap.obstacles is not None else self._no_obstacles
        even = spec.plan.even
        if even is None:
            return desired_velocities(
                snap.fixes, snap.targets, snap.perp, spec.plan.flow, snap.active, nb,
                obstacles, sw.sensing_radius, snap.obstacle_radii, snap.obstacle_kappa,
                self.sqrt,
            )  # fmt: skip
        rep = reference_repulsion(
            snap.fixes, snap.targets.fp, nb, obstacles, sw.sensing_radius,
            radii=snap.obstacle_radii, kappa=snap.obstacle_kappa, sqrt=self.sqrt,
        )  # fmt: skip
        tg = snap.targets
        if tg.spacing_range != sw.sensing_radius:
            nb = reference_neighbours(spec, snap.fixes, snap.active, snap.heard, tg.spacing_range)
        return even_commands(
            even, snap.fixes, tg, snap.perp, spec.plan.flow, snap.active, nb, rep,
            reference_correction, self.guard, None if state is None else state[:, 2],
        )  # fmt: skip

    def move(self, state: Array, u: Array, snap: Snapshot) -> Array:
        """The fleet's vehicle models driven by the field vectors ``u`` ``[n, 2]`` (plus the
        formation's own motion where the run feeds it forward); inactive robots stay."""
        spec = self.spec
        if spec.feedforward:
            # The paper's remedy for lag (Section VI-C): supply the formation's motion.
            u = u + np.where(snap.active[:, None], snap.targets.center_velocity / self.gain, 0.0)
        new = spec.swarm.fleet.step(state, u, spec.dt)
        moved: Array = np.where(snap.active[:, None], new, state)
        return moved

    def read(self, state: Array) -> Array:
        return state


class CompiledStep:
    """The compiled step for any run, the state copied in and out.

    Where every active robot steers to one formation, the fleet is one holonomic or unicycle
    model and nobody silent is still avoided, the fused kernel of :mod:`swarmband.kernels`
    takes the whole step (:func:`~swarmband.kernels.engine_step`). Otherwise (Ackermann or
    mixed fleets, per-robot formations after a join or a failure, a leader-follower line,
    silent members avoided until the timeout, lossy or latent links) the pair sums, the
    O(n k) part, run compiled (:func:`~swarmband.kernels.repulsion`, or
    :func:`~swarmband.kernels.table_repulsion` over what each robot heard), and the
    per-robot O(n) parts (the formation terms, the vehicle models) are the reference's own
    vectorised functions.
    """

    static = False

    def __init__(self, spec: Any, reference: NumpyStep) -> None:
        self.spec = spec
        self.reference = reference
        self.k = _kernels()
        self.workspace = self.k.EngineWorkspace()
        self.repel_workspace = self.k.EngineWorkspace()
        self.search = COMPILED_SEARCH[spec.search]
        self.fused = self.k.fast_path_supported(spec.swarm.fleet)

    def step(self, state: Array, snap: Snapshot) -> Array:
        tg, heard = snap.targets, snap.heard
        silent = heard.shared and bool(np.any(heard.fresh & ~snap.active))
        even = self.spec.plan.even is not None
        # The fused kernel avoids the convoy's vehicles only (points of the robots' kappa).
        discs = snap.obstacle_radii is not None
        if even or discs or not (self.fused and tg.uniform and heard.shared and not silent):
            return self.reference.move(state, self.commands(snap, state), snap)
        spec, sw = self.spec, self.spec.swarm
        new: Array = self.k.engine_step(
            state, tg.record, spec.dt, sw.fleet, center=tg.record_center,
            heading=tg.record_heading, sensing_radius=sw.sensing_radius, perp=snap.perp,
            flow=spec.plan.flow, active=snap.active,
            center_velocity=tg.center_velocity if spec.feedforward else None,
            fixes=snap.fixes if spec.comms.gps_sigma > 0 else None, obstacles=snap.obstacles,
            workspace=self.workspace, search=self.search,
        )  # fmt: skip
        return new

    def commands(self, snap: Snapshot, state: Array | None = None) -> Array:
        """Every robot's field vector (28)/(30), as :func:`desired_velocities`, or the even
        mode's (guarded where the ``state`` is given), with the pair sums compiled."""
        spec, tg = self.spec, snap.targets
        even = spec.plan.even
        if even is not None:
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
                self.k.spacing_correction, self.reference.guard,
                None if state is None else state[:, 2],
            )  # fmt: skip
        v = field_by_shape(
            snap.fixes, tg.center, tg.heading, tg.fp, perp=snap.perp, flow=spec.plan.flow,
            line=tg.line,
        )  # fmt: skip
        out: Array = np.where(snap.active[:, None], self._repulsion(snap, v), 0.0)
        return out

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
            mask = _table_mask(own, heard, active, sw.sensing_radius)
            rx, ry = np.empty(n), np.empty(n)
            q = heard.positions
            k = self.k
            run = k.table_repulsion if n >= k.PARALLEL_MIN else k.table_repulsion_serial
            run(
                np.ascontiguousarray(own[:, 0]),
                np.ascontiguousarray(own[:, 1]),
                np.ascontiguousarray(q[..., 0]),
                np.ascontiguousarray(q[..., 1]),
                mask,
                np.ascontiguousarray(alpha),
                np.ascontiguousarray(dR),
                np.ascontiguousarray(kappa),
                rx,
                ry,
            )
            v += np.stack([rx, ry], axis=-1)
        if snap.obstacles is not None and snap.obstacles.shape[0]:
            v += obstacle_avoidance(
                own, snap.obstacles, sw.sensing_radius, fp, snap.obstacle_radii, snap.obstacle_kappa
            )  # fmt: skip
        return v

    def _among(
        self, p: Array, ids: npt.NDArray[np.intp], alpha: Array, dR: Array, kappa: Array
    ) -> Array:
        """The active robots' repulsion among themselves: one compiled pass per set of
        S_avoid constants (robots that know different member counts may hold different
        dR_avoid; each set's robots take the rows of its pass)."""
        sw = self.spec.swarm
        sets, which = np.unique(np.stack([alpha, dR, kappa], axis=-1), axis=0, return_inverse=True)
        which = which.reshape(-1)
        out = np.empty_like(p)
        for g, (a, r, k) in enumerate(sets):
            ws = self.repel_workspace if len(sets) == 1 else self.k.EngineWorkspace()
            u = self.k.repulsion(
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


class ResidentStep:
    """The compiled swarm kept inside the kernels between steps (no copies in and out); the
    formation is repacked only when it changes (the plan's formation, or N_perp)."""

    static = True

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.swarm: FastSwarm | None = None
        self._packed: tuple[Formation, float] | None = None
        self.search = COMPILED_SEARCH[spec.search]

    def step(self, state: Array, snap: Snapshot) -> Array:
        spec, sw, tg = self.spec, self.spec.swarm, snap.targets
        here = tg.record.replace(center=tg.record_center, heading=tg.record_heading)
        if self.swarm is None:
            vehicle = sw.fleet.params(sw.fleet.kinds[0])
            assert isinstance(vehicle, HolonomicParams | UnicycleParams)
            self.swarm = _kernels().FastSwarm(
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


def choose_backend(spec: Any, compiled: bool) -> StepBackend:
    """The backend of a run, chosen once: the reference unless ``compiled``; resident where
    nothing per robot changes (all robots active throughout, exact positions, perfect links,
    no convoy, no obstacles, one surface) and the fleet is one holonomic or unicycle model."""
    reference = NumpyStep(spec)
    if not compiled:
        return reference
    if reference.sqrt:
        raise InvalidInput(
            "formation.reading.avoid = 'sqrt' is not allowed with the compiled kernels: "
            "it runs on sim.kernel = 'numpy' only"
        )
    ms = spec.swarm.membership
    static = (
        not np.any(ms.join_time > 0)
        and not np.any(np.isfinite(ms.fail_time))
        and spec.comms.gps_sigma == 0.0
        and spec.comms.perfect_links
        and spec.convoy is None
        and spec.obstacles is None
        and spec.leader_follower is None
        and _kernels().fast_path_supported(spec.swarm.fleet)
        and spec.plan.even is None
        and spec.surfaces is None
    )
    return ResidentStep(spec) if static else CompiledStep(spec, reference)
