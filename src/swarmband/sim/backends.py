"""The step backends: given one snapshot, compute every robot's command and move them all.

The engine's loop (:class:`swarmband.sim.Engine`) does what every backend shares: events,
communication, the formation centre, recording. A backend, chosen once per run by
:func:`choose_backend`, does "compute the commands and move":

- :class:`NumpyStep`, the reference: the vectorised functions of :mod:`swarmband.fields` and
  :mod:`swarmband.dynamics`, for every vehicle model, per-robot formations, leader-follower
  lines and the communication model.
- :class:`CompiledStep`: the fused compiled step of :mod:`swarmband.kernels` (holonomic and
  unicycle fleets, perfect links), state copied in and out each step.
- :class:`ResidentStep`: the same kernels with the swarm kept inside them between steps,
  where nothing per robot changes (all robots active, exact positions, no convoy); the state
  is read back only to record it.

``sim.search`` is honoured by each: ``dense`` all pairs, ``kdtree`` a spatial index (a k-d
tree for NumPy, the cell list compiled), ``auto`` by the swarm's size.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from swarmband.dynamics import HolonomicParams, UnicycleParams
from swarmband.fields import field_by_shape, pairwise_avoidance, sparse_avoidance
from swarmband.formations import Formation
from swarmband.kernels import EngineWorkspace, FastSwarm, engine_step
from swarmband.sim.targets import Targets

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Neighbours = Callable[[float, Array, BoolArray], Any]

#: ``sim.search`` -> the compiled kernels' neighbour search.
COMPILED_SEARCH: dict[str, Literal["auto", "dense", "cells"]] = {
    "auto": "auto",
    "dense": "dense",
    "kdtree": "cells",
}


@dataclass(frozen=True)
class Snapshot:
    """What a step starts from: the time, what each robot measured of itself, who is active,
    what each steers to, N_perp on (1) or off (0), and the obstacles (convoy vehicles)."""

    t: float
    fixes: Array  # [n, 2]
    active: BoolArray  # [n]
    targets: Targets
    perp: float
    obstacles: Array | None  # [k, 2]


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


def desired_velocities(
    own: Array,
    targets: Targets,
    perp: float,
    flow: float,
    active: BoolArray,
    neighbours: tuple[Array, BoolArray] | tuple[Array, Array, Array],
    obstacles: Array,
    sensing_radius: float,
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

    Returns:
        ``[n, 2]``.
    """
    fp = targets.fp
    v = field_by_shape(
        own, targets.center, targets.heading, fp, perp=perp, flow=flow, line=targets.line
    )
    if len(neighbours) == 2:
        q, mask = neighbours
        v = v + pairwise_avoidance(own, q, mask, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    else:
        q, i, j = neighbours
        v = v + sparse_avoidance(q, i, j, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    if obstacles.shape[0]:
        d = own[:, None, :] - obstacles[None, :, :]
        seen = np.hypot(d[..., 0], d[..., 1]) <= sensing_radius
        v = v + pairwise_avoidance(own, obstacles, seen, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    return np.where(active[:, None], v, 0.0)


class NumpyStep:
    """The reference step: (28)/(30) from :mod:`swarmband.fields`, the repulsion over the
    neighbours the engine reports (its sensing and communication model), the vehicle models
    of the fleet."""

    static = False

    def __init__(self, spec: Any, neighbours: Neighbours) -> None:
        self.spec = spec
        self.neighbours = neighbours
        self.gain = np.reshape(spec.swarm.gain, (-1, 1))
        self._no_obstacles = np.zeros((0, 2))

    def step(self, state: Array, snap: Snapshot) -> Array:
        spec, sw, tg = self.spec, self.spec.swarm, snap.targets
        nb = self.neighbours(snap.t, snap.fixes, snap.active)
        obstacles = snap.obstacles if snap.obstacles is not None else self._no_obstacles
        u = desired_velocities(
            snap.fixes, tg, snap.perp, spec.plan.flow, snap.active, nb, obstacles,
            sw.sensing_radius,
        )  # fmt: skip
        if spec.feedforward:
            # The paper's remedy for lag (Section VI-C): supply the formation's motion.
            u = u + np.where(snap.active[:, None], tg.center_velocity / self.gain, 0.0)
        new = sw.fleet.step(state, u, spec.dt)
        moved: Array = np.where(snap.active[:, None], new, state)
        return moved

    def read(self, state: Array) -> Array:
        return state


class CompiledStep:
    """The fused compiled step of :mod:`swarmband.kernels`, the state copied in and out.

    A step where robots steer to formations of their own (members known differ after a
    join or a failure, until the news has reached everyone) is taken by the reference step:
    the kernels take one formation per swarm.
    """

    static = False

    def __init__(self, spec: Any, reference: NumpyStep) -> None:
        self.spec = spec
        self.reference = reference
        self.workspace = EngineWorkspace()
        self.search = COMPILED_SEARCH[spec.search]

    def step(self, state: Array, snap: Snapshot) -> Array:
        tg = snap.targets
        if not tg.uniform:
            return self.reference.step(state, snap)
        spec, sw = self.spec, self.spec.swarm
        new: Array = engine_step(
            state, tg.record, spec.dt, sw.fleet, center=tg.record_center,
            heading=tg.record_heading, sensing_radius=sw.sensing_radius, perp=snap.perp,
            flow=spec.plan.flow, active=snap.active,
            center_velocity=tg.center_velocity if spec.feedforward else None,
            fixes=snap.fixes if spec.comms.gps_sigma > 0 else None, obstacles=snap.obstacles,
            workspace=self.workspace, search=self.search,
        )  # fmt: skip
        return new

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


def choose_backend(spec: Any, compiled: bool, neighbours: Neighbours) -> StepBackend:
    """The backend of a run, chosen once: the reference unless ``compiled``; resident where
    nothing per robot changes (all robots active throughout, exact positions, no convoy)."""
    reference = NumpyStep(spec, neighbours)
    if not compiled:
        return reference
    ms = spec.swarm.membership
    static = (
        not np.any(ms.join_time > 0)
        and not np.any(np.isfinite(ms.fail_time))
        and spec.comms.gps_sigma == 0.0
        and spec.convoy is None
    )
    return ResidentStep(spec) if static else CompiledStep(spec, reference)
