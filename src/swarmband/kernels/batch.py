"""Many independent small swarms at once: :class:`BatchedSwarms` and :func:`step_batched`.

For parameter sweeps, Monte-Carlo studies and reinforcement learning: B swarms of n robots,
each with its own formation parameters, centre, heading and sensing radius (the columns of a
packed ``[N_PARAMS, B]`` array from :func:`~swarmband.kernels.pack_formations` or
:func:`~swarmband.kernels.pack_field_params`), all pairs within each swarm, parallel over swarms.
Swarm b evolves exactly as a :class:`~swarmband.kernels.FastSwarm` of its own would.

:meth:`BatchedSwarms.step` runs the paper's field (28)/(30); :meth:`BatchedSwarms.advance`
runs a step with everything given per swarm (formations, feedforward, the even mode's packed
terms, a residual per robot): the command and vehicle phases of the simulator's batched path
(``swarmband.envs.batched.BatchedSteps``, whose template engine lays out the other phases).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.kernels import _batched
from swarmband.kernels._even import N_EVEN
from swarmband.kernels._pack import (
    MODEL_ACKERMANN,
    N_PARAMS,
    N_VEHICLE,
    V_GAIN,
    pack_vehicle,
    set_pose,
)
from swarmband.kernels._records import EnvMode, Look, State
from swarmband.kernels._threads import PARALLEL_MIN, prepare_threads
from swarmband.kernels.swarm import MODEL_FIELD, Vehicle


class BatchedSwarms:
    """B swarms of n robots, state held as ``[n, B]`` columns (one SIMD lane per swarm).

    Args:
        state: ``[B, n, 4]`` states ``(x, y, theta, v)``, or ``[B, n, 2]`` positions.
        packed: ``[N_PARAMS, B]`` the swarms' formations (one column each).
        vehicle: one :class:`~swarmband.dynamics.HolonomicParams`,
            :class:`~swarmband.dynamics.UnicycleParams` or
            :class:`~swarmband.dynamics.AckermannParams` for every swarm.
        dtype: ``np.float64`` or ``np.float32`` (Ackermann cars: float64).
        parallel: parallel over swarms on Numba's thread pool; None: from ``PARALLEL_MIN``
            robots in all.
    """

    def __init__(
        self,
        state: ArrayLike,
        packed: npt.NDArray[Any],
        *,
        vehicle: Vehicle | None = None,
        dtype: Any = np.float64,
        parallel: bool | None = None,
    ) -> None:
        self.dtype = np.dtype(dtype)
        s = np.asarray(state, dtype=np.float64)
        if s.ndim != 3 or s.shape[2] not in (2, 4):
            raise InvalidInput(f"state must have shape [B, n, 4] or [B, n, 2], got {s.shape}")
        self.B, self.n = int(s.shape[0]), int(s.shape[1])
        pk = np.asarray(packed)
        if pk.ndim == 1:
            pk = np.repeat(pk[:, None], self.B, axis=1)
        if pk.shape != (N_PARAMS, self.B):
            raise InvalidInput(f"packed must have shape [{N_PARAMS}, B = {self.B}], got {pk.shape}")
        self.pk = np.ascontiguousarray(pk, dtype=self.dtype)
        self.model, veh = pack_vehicle(vehicle, self.dtype, cars=True)
        if self.model == MODEL_ACKERMANN and self.dtype != np.float64:
            raise InvalidInput(f"dtype = {self.dtype.name} is not allowed with Ackermann cars: "
                               "their batched step is float64")  # fmt: skip
        self.veh = np.ascontiguousarray(np.repeat(veh[:, None], self.B, axis=1))
        self.gain = float(veh[V_GAIN])
        self.cols = [np.ascontiguousarray(s[:, :, k].T, dtype=self.dtype) for k in range(2)]
        if s.shape[2] == 4:
            self.cols += [np.ascontiguousarray(s[:, :, k].T, dtype=self.dtype) for k in (2, 3)]
        else:
            self.cols += [np.zeros((self.n, self.B), dtype=self.dtype) for _ in range(2)]
        self.spare = [np.empty_like(self.cols[0]) for _ in range(4)]
        self.ff = np.zeros((2, self.B), dtype=self.dtype)
        self.parallel = self.B * self.n >= PARALLEL_MIN if parallel is None else bool(parallel)
        if self.parallel:
            prepare_threads()
        self._kernel = _batched.batched_step if self.parallel else _batched.batched_step_serial
        self._env_kernel = _batched.env_step if self.parallel else _batched.env_step_serial
        # (nothing observed: arrays of the types a Look holds, so that one compiled kernel
        # serves both)
        self._blind = Look(False, np.zeros((1, 1)), np.zeros((1, 1)), 0, 0.0, 0.0,
                           np.zeros((1, 1, 1), dtype=np.float32), np.zeros((1, 1, 1)))
        assert self.veh.shape == (N_VEHICLE, self.B)

    def set_pose(self, center: ArrayLike, heading: ArrayLike | None = None) -> None:
        """New centres ``[B, 2]`` (or ``[2]`` for all) and optionally headings ``[B]``."""
        p64 = self.pk.astype(np.float64)
        cen = np.broadcast_to(np.asarray(center, dtype=np.float64), (self.B, 2))
        hd = None if heading is None else np.broadcast_to(
            np.asarray(heading, dtype=np.float64), (self.B,))
        set_pose(p64, cen, hd)
        self.pk[:] = p64.astype(self.dtype)

    def _set_ff(self, center_velocity: ArrayLike | None) -> None:
        if center_velocity is None:
            self.ff[:] = 0.0
        else:
            cv = np.broadcast_to(np.asarray(center_velocity, dtype=np.float64), (self.B, 2))
            self.ff[:] = (cv / self.gain).T

    def step(
        self,
        dt: float,
        *,
        center: ArrayLike | None = None,
        heading: ArrayLike | None = None,
        center_velocity: ArrayLike | None = None,
    ) -> None:
        """Advance every swarm ``dt`` seconds.

        Args:
            dt: seconds.
            center: ``[B, 2]`` this step's centres (None keeps them); heading: ``[B]``.
            center_velocity: ``[B, 2]`` m/s, feedforward ``center_velocity / gain``.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInput(f"dt = {dt!r} is not allowed: must be finite and > 0 (seconds)")
        if center is not None:
            self.set_pose(center, heading)
        elif heading is not None:
            self.set_pose(self.pk[:2].T.astype(np.float64), heading)
        self._set_ff(center_velocity)
        if self.model == MODEL_ACKERMANN:  # (the paper's field, on the kernel that has cars)
            self.advance(self.pk, self.ff, dt)
            return
        c, o = self.cols, self.spare
        self._kernel(State(*c), self.pk, self.veh, self.ff, self.model, self.dtype.type(dt),
                     State(*o))
        self.cols, self.spare = o, c

    def advance(
        self,
        pk: npt.NDArray[np.float64],
        ff: npt.NDArray[np.float64],
        dt: float,
        *,
        even: bool = False,
        neighbours: int = 1,
        closed: bool = True,
        ev: npt.NDArray[np.float64] | None = None,
        residual: npt.NDArray[np.float64] | None = None,
        look: Look | None = None,
    ) -> None:
        """One step of every swarm with all its terms given (float64): the paper's field
        (28)/(30) or, with ``even``, the even mode's command with its contact guard
        (``swarmband.kernels._even``), plus a residual, then the vehicle model, then
        (``look``) the learning environments' observations of the new state.

        Args:
            pk: ``[N_PARAMS, B]`` this step's packed formations.
            ff: ``[2, B]`` the feedforward, in field units (``center_velocity / gain``).
            dt: seconds.
            even: the even mode (else the paper's field), with ``neighbours`` a side, on
                ``closed`` ellipses (else arcs).
            ev: ``[N_EVEN, B]`` the even mode's packed terms (``_even.pack_even``); None with
                the paper's field.
            residual: ``[2, n, B]`` field units added to every robot's command (None: 0).
            look: what to observe after the step (``_records.Look``; None: nothing).
        """
        if self.dtype != np.float64:
            raise InvalidInput(f"advance() is float64; these swarms are {self.dtype.name}")
        if even and ev is None:
            raise InvalidInput("the even mode needs its packed terms ev [N_EVEN, B]")
        ev = np.zeros((N_EVEN, self.B)) if ev is None else ev
        res = np.zeros((2, self.n, self.B)) if residual is None else residual
        c, o = self.cols, self.spare
        mode = EnvMode(self.model, bool(even), int(neighbours), bool(closed), float(dt))
        if look is None:
            look = self._blind
        self._env_kernel(State(*c), pk, ev, self.veh, ff, res, mode, look, State(*o))
        self.cols, self.spare = o, c

    def run(self, steps: int, dt: float) -> None:
        """``steps`` steps with every formation held where it is."""
        for _ in range(int(steps)):
            self.step(dt)

    @property
    def state(self) -> FloatArray:
        """``[B, n, 4]`` float64 states."""
        return np.stack([c.T for c in self.cols], axis=-1).astype(np.float64)

    @property
    def positions(self) -> FloatArray:
        """``[B, n, 2]`` float64 positions."""
        return np.stack([self.cols[0].T, self.cols[1].T], axis=-1).astype(np.float64)

    def velocities(self, center_velocity: ArrayLike | None = None) -> FloatArray:
        """``[B, n, 2]`` the field vectors of (28)/(30) at the current state."""
        self._set_ff(center_velocity)
        c, o = self.cols, self.spare
        self._kernel(State(*c), self.pk, self.veh, self.ff, MODEL_FIELD, self.dtype.type(0.0),
                     State(*o))
        return np.stack([o[0].T, o[1].T], axis=-1).astype(np.float64)


def step_batched(
    state: ArrayLike,
    packed: npt.NDArray[Any],
    dt: float,
    vehicle: Vehicle | None = None,
    *,
    center: ArrayLike | None = None,
    heading: ArrayLike | None = None,
    center_velocity: ArrayLike | None = None,
    dtype: Any = np.float64,
) -> FloatArray:
    """One step of B swarms: ``[B, n, 4]`` -> ``[B, n, 4]`` (copies in and out; for many
    steps keep a :class:`BatchedSwarms`)."""
    bs = BatchedSwarms(state, packed, vehicle=vehicle, dtype=dtype)
    bs.step(dt, center=center, heading=heading, center_velocity=center_velocity)
    return bs.state
