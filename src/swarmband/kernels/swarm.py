"""One swarm on the compiled path: :class:`FastSwarm`, :func:`field` and :func:`repulsion`.

The meaning is that of the NumPy reference: :func:`field` is
``swarmband.control.swarm_velocity`` (perfect sensing within a radius), one
:meth:`FastSwarm.step` is ``desired_velocities`` followed by the vehicle model's ``step``.
The engine's compiled backend (``swarmband.sim.backends.CompiledStep``) steps a run's robots
through an :class:`EngineWorkspace`'s swarm, :func:`repulsion` and :func:`integrate`.
"""

from __future__ import annotations

import math
from typing import Any, Literal, Protocol, cast

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import Flow
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.combined import feedforward
from swarmband.fields.neighbours import DENSE_LIMIT
from swarmband.fields.params import FieldParams
from swarmband.kernels import _dense
from swarmband.kernels._pack import (
    CAR_MODELS,
    MODELS,
    N_PARAMS,
    V_GAIN,
    FormationLike,
    VehicleLike,
    pack_field_params,
    pack_formation,
    pack_vehicle,
    set_pose,
)
from swarmband.kernels._records import Drive, State
from swarmband.kernels._threads import PARALLEL_MIN, prepare_threads
from swarmband.kernels.grid import CellList

Search = Literal["auto", "dense", "cells"]
Vehicle = VehicleLike
Formation = FormationLike


class FleetLike(Protocol):
    """What the kernels read of a fleet (``swarmband.dynamics.Fleet`` is one): its models'
    names and each model's parameters."""

    @property
    def kinds(self) -> tuple[str, ...]: ...

    def params(self, kind: str) -> Any: ...


MODEL_FIELD = -1


def choose_search(n: int, sensing_radius: float, search: str = "auto") -> Literal["dense", "cells"]:
    """The neighbour search for n robots: ``"dense"`` (all pairs) or ``"cells"`` (cell list).

    ``"auto"`` takes all pairs up to :data:`DENSE_LIMIT` robots or for an infinite sensing
    radius, else the cell list. ``"dense"`` and ``"cells"`` force a path.

    Raises:
        ValueError: an unknown name, or ``"cells"`` with an infinite or non-positive radius.
    """
    if search == "dense":
        return "dense"
    if search == "cells":
        if not (math.isfinite(sensing_radius) and sensing_radius > 0.0):
            raise InvalidInput(
                f"search = 'cells' needs a finite sensing_radius > 0, got {sensing_radius!r}"
            )
        return "cells"
    if search != "auto":
        raise InvalidInput(
            f"search = {search!r} is not allowed: must be 'auto', 'dense' or 'cells'"
        )
    if n <= DENSE_LIMIT or not (math.isfinite(sensing_radius) and sensing_radius > 0.0):
        return "dense"
    return "cells"


def _packed(
    formation: Formation | npt.NDArray[Any],
    dtype: np.dtype[Any],
    sensing_radius: float,
    perp: bool | float,
    flow: Flow | float,
) -> npt.NDArray[Any]:
    if not isinstance(formation, np.ndarray | list | tuple):
        fl: Flow = flow if isinstance(flow, str) else ("front" if flow >= 0 else "back")
        pk = pack_formation(formation, sensing_radius=sensing_radius, perp=perp, flow=fl,
                            dtype=dtype)
    else:
        pk = np.asarray(formation)
        if pk.shape != (N_PARAMS,):
            raise InvalidInput(f"a packed formation has shape [{N_PARAMS}], got {pk.shape}")
        pk = pk.astype(dtype)
    return np.ascontiguousarray(pk.reshape(N_PARAMS, 1))


def _tie_ids(ids: ArrayLike | None, n: int) -> npt.NDArray[np.int64]:
    """The robots' ids for the tie-break of E23, ``[n]`` int64 (default ``0 .. n - 1``).

    Raises:
        ValueError: not ``[n]`` distinct integers.
    """
    if ids is None:
        return np.arange(n, dtype=np.int64)
    a = np.asarray(ids)
    if a.shape != (n,) or (a.size and a.dtype.kind not in "iu"):
        raise InvalidInput(
            f"ids must be [n] = [{n}] integers, got shape {a.shape}, dtype {a.dtype}"
        )
    out = np.ascontiguousarray(a, dtype=np.int64)
    if np.unique(out).size != n:
        raise InvalidInput("ids must be distinct (one per robot)")
    return out


def _state_columns(state: ArrayLike, dtype: np.dtype[Any]) -> list[npt.NDArray[Any]]:
    s = np.asarray(state, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] not in (2, 4):
        raise InvalidInput(
            f"state must have shape [n, 4] (x, y, theta, v) or [n, 2], got {s.shape}"
        )
    cols = [np.ascontiguousarray(s[:, k], dtype=dtype) for k in range(2)]
    if s.shape[1] == 4:
        cols += [np.ascontiguousarray(s[:, k], dtype=dtype) for k in (2, 3)]
    else:
        cols += [np.zeros(s.shape[0], dtype=dtype) for _ in range(2)]
    return cols


class FastSwarm:
    """A swarm stepped by the compiled kernels, its state kept between steps.

    Args:
        state: ``[n, 4]`` initial states ``(x, y, theta, v)`` (or ``[n, 2]`` positions, at
            rest, heading 0).
        formation: the formation (its centre and heading are the initial pose), or a packed
            ``[N_PARAMS]`` array from :func:`~swarmband.kernels.pack_formation`.
        vehicle: :class:`~swarmband.dynamics.HolonomicParams` (default) or
            :class:`~swarmband.dynamics.UnicycleParams`, scalar fields.
        sensing_radius: metres (``inf``: every member).
        perp: N_perp band flow on/off (or a weight); flow: ``"front"`` / ``"back"``.
        dtype: ``np.float64`` (agrees with the reference to 1e-9) or ``np.float32`` (see
            docs/performance.md for its measured error).
        search: ``"auto"``, ``"dense"`` or ``"cells"`` (see :func:`choose_search`).
        parallel: the cell list on Numba's thread pool; None (default): from
            ``PARALLEL_MIN`` robots on. The results do not depend on it.
        ids: ``[n]`` distinct integer ids of the robots, for the tie-break that pushes two
            robots at the very same point apart (E23); None (default): ``0 .. n - 1``, as
            ``control.swarm_velocity``.

    With the cell list the robots are stored sorted by cell; :attr:`state` and
    :meth:`velocities` return them in the caller's order.
    """

    def __init__(
        self,
        state: ArrayLike,
        formation: Formation | npt.NDArray[Any],
        *,
        vehicle: Vehicle | None = None,
        sensing_radius: float = math.inf,
        perp: bool | float = True,
        flow: Flow | float = "front",
        dtype: Any = np.float64,
        search: Search = "auto",
        parallel: bool | None = None,
        ids: ArrayLike | None = None,
    ) -> None:
        self.dtype = np.dtype(dtype)
        self.perp, self.flow = perp, flow
        self.pk = _packed(formation, self.dtype, float(sensing_radius), perp, flow)
        self.model, self.veh = pack_vehicle(vehicle, self.dtype)
        self.cols = _state_columns(state, self.dtype)
        self.n = int(self.cols[0].shape[0])
        self.sensing_radius = float(sensing_radius)
        self.search = choose_search(self.n, self.sensing_radius, search)
        self.ids = np.arange(self.n, dtype=np.int32)
        self.tie = _tie_ids(ids, self.n)
        self.spare_ids = np.empty(self.n, dtype=np.int32)
        self.spare = [np.empty(self.n, dtype=self.dtype) for _ in range(4)]
        self._field: tuple[npt.NDArray[Any], npt.NDArray[Any]] = (self.spare[0], self.spare[1])
        self.cells: CellList | None = None
        if self.search == "cells":
            self.cells = CellList(self.n, self.dtype, self.sensing_radius, parallel=parallel)
            self.cells.regrid(self.cols[0], self.cols[1])
            self._resort()

    def set_state(self, state: ArrayLike) -> None:
        """Replace every robot's state (``[n, 4]`` in the caller's order), keeping the
        buffers, the grid and the robots' storage order (a near-sorted order stays fast)."""
        s = np.asarray(state, dtype=np.float64)
        if s.shape != (self.n, 4):
            raise InvalidInput(f"state must have shape [{self.n}, 4], got {s.shape}")
        for k in range(4):
            self.cols[k][:] = s[self.ids, k]
        if self.cells is not None:
            self.cells.rekey(self.cols[0], self.cols[1])

    def set_formation(self, formation: Formation, perp: bool | float | None = None) -> None:
        """Steer to another formation (with its centre and heading) from the next step on,
        and optionally switch the N_perp band flow."""
        if perp is not None:
            self.perp = perp
        self.pk = _packed(formation, self.dtype, self.sensing_radius, self.perp, self.flow)

    # -- the pose of the formation ---------------------------------------------------------

    def set_pose(self, center: ArrayLike, heading: float | None = None) -> None:
        """Move the formation: new centre ``[2]`` and (optionally) heading in radians."""
        p64 = self.pk[:, 0].astype(np.float64)
        set_pose(p64, center, heading)
        self.pk[:, 0] = p64.astype(self.dtype)

    def _ff(self, center_velocity: ArrayLike | None) -> tuple[Any, Any]:
        t = self.dtype.type
        if center_velocity is None:
            return t(0.0), t(0.0)
        cv = np.asarray(center_velocity, dtype=np.float64).reshape(2)
        g = float(self.veh[V_GAIN])
        return t(feedforward(cv[0], g)), t(feedforward(cv[1], g))

    # -- stepping -------------------------------------------------------------------------

    def step(
        self,
        dt: float,
        *,
        center: ArrayLike | None = None,
        heading: float | None = None,
        center_velocity: ArrayLike | None = None,
    ) -> None:
        """Advance every robot ``dt`` seconds (one synchronous step).

        Args:
            dt: seconds, > 0.
            center, heading: the formation's pose for this step (None keeps the last).
            center_velocity: ``[2]`` m/s, the formation's own motion, added to every field
                vector as ``center_velocity / gain`` (the engine's feedforward).
        """
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInput(f"dt = {dt!r} is not allowed: must be finite and > 0 (seconds)")
        if center is not None:
            self.set_pose(center, heading)
        elif heading is not None:
            self.set_pose(self.pk[:2, 0].astype(np.float64), heading)
        ffx, ffy = self._ff(center_velocity)
        self._run_kernel(self.model, self.dtype.type(dt), ffx, ffy)

    def run(self, steps: int, dt: float) -> None:
        """``steps`` steps with the formation held where it is."""
        for _ in range(int(steps)):
            self.step(dt)

    def _run_kernel(self, model: int, dt: Any, ffx: Any, ffy: Any) -> None:
        c = State(*self.cols)
        o = State(*self.spare)
        drive = Drive(model, dt, ffx, ffy)
        if self.cells is None:
            _dense.dense_step(c, self.tie, self.pk, self.veh, drive, o)
            if model >= 0:
                self.cols, self.spare = self.spare, self.cols
            return
        cl = self.cells
        g = cl.grid
        assert g is not None
        cl.build_bands(c.x, c.y)
        step = cl.kernels.cells_step[self.model]  # (drive.model -1: the field vectors only)
        step(c, self.ids, self.tie, cl.bands(), g.keys(), self.pk, self.veh, drive, o, cl.bbox)
        if model < 0:
            self._field = (o.x.copy(), o.y.copy())
            return
        self.cols, self.spare = self.spare, self.cols
        if cl.after_step(o.x, o.y) or cl.due_for_resort():
            self._resort()

    def _resort(self) -> None:
        """Put the robots in key order (memory locality of the band scan)."""
        assert self.cells is not None
        self.cells.resort(self.cols, self.ids, self.spare, self.spare_ids)
        self.cols, self.spare = self.spare, self.cols
        self.ids, self.spare_ids = self.spare_ids, self.ids

    # -- reading the state ------------------------------------------------------------------

    @property
    def state(self) -> FloatArray:
        """``[n, 4]`` float64 ``(x, y, theta, v)`` in the caller's robot order."""
        out = np.empty((self.n, 4), dtype=np.float64)
        for k in range(4):
            out[self.ids, k] = self.cols[k]
        return out

    @property
    def positions(self) -> FloatArray:
        """``[n, 2]`` float64 positions in the caller's robot order."""
        out = np.empty((self.n, 2), dtype=np.float64)
        out[self.ids, 0] = self.cols[0]
        out[self.ids, 1] = self.cols[1]
        return out

    def velocities(self, center_velocity: ArrayLike | None = None) -> FloatArray:
        """``[n, 2]`` the field vectors of (28)/(30) at the current state (caller's order),
        plus ``center_velocity / gain`` when given."""
        ffx, ffy = self._ff(center_velocity)
        zero = self.dtype.type(0.0)
        if self.cells is None:
            o = State(*self.spare)
            _dense.dense_step(State(*self.cols), self.tie, self.pk, self.veh,
                              Drive(MODEL_FIELD, zero, ffx, ffy), o)
            return np.stack([o.x, o.y], axis=-1).astype(np.float64)
        self._run_kernel(MODEL_FIELD, zero, ffx, ffy)
        out = np.empty((self.n, 2), dtype=np.float64)
        out[self.ids, 0] = self._field[0]
        out[self.ids, 1] = self._field[1]
        return out


# --- functional API ------------------------------------------------------------------------


def field(
    positions: ArrayLike,
    formation: Formation | npt.NDArray[Any],
    *,
    sensing_radius: float = math.inf,
    perp: bool | float = True,
    flow: Flow | float = "front",
    dtype: Any = np.float64,
    search: Search = "auto",
) -> FloatArray:
    """Every robot's field vector, as ``swarmband.control.swarm_velocity`` (no obstacles,
    all robots active): ``[n, 2]`` float64."""
    return FastSwarm(positions, formation, sensing_radius=sensing_radius, perp=perp,
                     flow=flow, dtype=dtype, search=search).velocities()


def _fleet_vehicle(vehicle: FleetLike | Vehicle | None, cars: bool = False) -> Vehicle | None:
    if vehicle is None or not hasattr(vehicle, "kinds"):
        return vehicle  # a params object (or None: holonomic)
    fleet = cast(FleetLike, vehicle)
    kinds = tuple(fleet.kinds)
    models = CAR_MODELS if cars else MODELS
    if len(kinds) != 1 or kinds[0] not in models:
        raise InvalidInput(
            f"the fast path needs a fleet of one model, {' or '.join(models)}; got {kinds}"
        )
    p: Vehicle = fleet.params(kinds[0])
    return p


def fast_path_supported(vehicle: FleetLike | Vehicle | None, cars: bool = False) -> bool:
    """Whether the fused kernels can take this fleet: one model (holonomic or unicycle; with
    ``cars``, the batched environments' kernel, Ackermann too) and one value per parameter
    for the whole fleet."""
    try:
        pack_vehicle(_fleet_vehicle(vehicle, cars), cars=cars)
    except ValueError:
        return False
    return True


class EngineWorkspace:
    """Buffers the compiled step keeps between calls (one per run): the compiled path's sort
    buffers, grid and robot order survive from step to step instead of being rebuilt."""

    def __init__(self) -> None:
        self.swarm: FastSwarm | None = None
        self.key: tuple[Any, ...] | None = None

    def swarm_for(
        self,
        state: FloatArray,
        formation: Formation,
        *,
        center: ArrayLike,
        heading: float,
        ids: npt.NDArray[np.int64],
        vehicle: Vehicle | None,
        sensing_radius: float,
        perp: float,
        flow: float,
        search: Search = "auto",
        dtype: Any = np.float64,
    ) -> FastSwarm:
        """A :class:`FastSwarm` of the robots ``ids`` (distinct: the caller's robot numbers,
        for the tie-break of E23) at ``state`` ``[m, 4]``, steering to ``formation`` moved to
        ``center`` ``[2]`` / ``heading``: the kept one, refilled, while the robots' count, the
        search, the radius and the vehicle stay."""
        fl: Flow = "front" if flow >= 0 else "back"
        pk = pack_field_params(
            formation.field_params(), center, heading, sensing_radius=sensing_radius,
            perp=float(perp), flow=1.0 if flow >= 0 else -1.0, line=formation.is_line,
            dtype=dtype,
        )  # fmt: skip
        key = (ids.size, np.dtype(dtype).name, search, float(sensing_radius), vehicle)
        fs = self.swarm
        if fs is not None and self.key == key:
            fs.set_state(state)
            fs.pk = _packed(pk, fs.dtype, fs.sensing_radius, perp, fl)
        else:
            fs = FastSwarm(state, pk, vehicle=vehicle, sensing_radius=sensing_radius, perp=perp,
                           flow=fl, dtype=dtype, search=search)
            self.swarm, self.key = fs, key
        fs.tie = ids
        return fs


def repulsion(
    positions: ArrayLike,
    *,
    alpha_avoid: float,
    dR_avoid: float,
    kappa: float,
    sensing_radius: float = math.inf,
    ids: ArrayLike | None = None,
    search: Search = "auto",
    workspace: EngineWorkspace | None = None,
) -> FloatArray:
    """The repulsion term of (28) alone, the robots among themselves, compiled.

    ``fields.pairwise_avoidance(p, p, sense_mask(p, sensing_radius), alpha_avoid, dR_avoid,
    kappa)`` with the robots' ``ids`` for the tie-break of coincident robots (E23), through
    the all-pairs or cell-list kernels with the formation terms weighted 0.

    Args:
        positions: ``[n, 2]`` (m).
        alpha_avoid, dR_avoid, kappa: the S_avoid constants of (26), one set for all.
        sensing_radius: metres (``inf``: every robot senses every other).
        ids: ``[n]`` distinct integer ids (None: ``0 .. n - 1``).
        search: as in :class:`FastSwarm`.
        workspace: kept between calls of one run (the cell list survives).

    Returns:
        ``[n, 2]`` float64.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInput(f"positions must have shape [n, 2], got {p.shape}")
    one = 1.0  # the formation's constants: unused (formation_weight 0)
    fp = FieldParams(
        R_star=one, gamma=one, dR_in=one, dR_out=one, alpha_in=one, alpha_out=one,
        alpha_perp_in=one, alpha_perp_out=one, dR_avoid=dR_avoid, alpha_avoid=alpha_avoid,
        kappa=kappa,
    )  # fmt: skip
    pk = pack_field_params(fp, sensing_radius=sensing_radius, perp=0.0, formation_weight=0.0)
    n = p.shape[0]
    radius = float(sensing_radius)
    key = ("repulsion", n, search, radius)
    ws = workspace if workspace is not None else EngineWorkspace()
    fs = ws.swarm
    if fs is not None and ws.key == key:
        fs.set_state(np.column_stack([p, np.zeros((n, 2))]))
        fs.tie = _tie_ids(ids, n)
        fs.pk = np.ascontiguousarray(pk.reshape(N_PARAMS, 1))
    else:
        fs = FastSwarm(p, pk, sensing_radius=radius, search=search, ids=ids)
        ws.swarm, ws.key = fs, key
    return fs.velocities()


def integrate(
    state: ArrayLike, u: ArrayLike, dt: float, vehicle: Vehicle | None = None, *,
    dtype: Any = np.float64,
) -> FloatArray:
    """The vehicle step alone: ``dynamics.holonomic.step`` / ``unicycle.step`` compiled."""
    if np.shape(state)[0] >= PARALLEL_MIN:
        prepare_threads()
    dt_ = np.dtype(dtype)
    model, veh = pack_vehicle(vehicle, dt_)
    cols = _state_columns(state, dt_)
    uu = np.asarray(u, dtype=np.float64)
    ux = np.ascontiguousarray(uu[:, 0], dtype=dt_)
    uy = np.ascontiguousarray(uu[:, 1], dtype=dt_)
    out = [np.empty_like(cols[0]) for _ in range(4)]
    run = _dense.integrate if cols[0].shape[0] >= PARALLEL_MIN else _dense.integrate_serial
    run(cols[0], cols[1], cols[2], cols[3], ux, uy, veh, model, dt_.type(dt), out[0], out[1],
        out[2], out[3])
    return np.stack(out, axis=-1).astype(np.float64)

