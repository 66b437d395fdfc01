"""The fused step of a large swarm through its cell list, and the cell-list kernel sets.

The step works on blocks of consecutive robots (robots are kept sorted by grid key, so a
block's band ranges are near one another), one block per task of the thread pool, in named
phases: the formation terms (vectorised), the repulsion over each robot's band range
(:func:`~swarmband.kernels._bands.block_repulsion`), the vehicle step, and the new keys and
the block's bounding box.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange

from swarmband.kernels import _cellsort
from swarmband.kernels._bands import block_repulsion, pair_test
from swarmband.kernels._cellsort import key_of
from swarmband.kernels._core import (
    formation_params,
    formation_velocity,
    holonomic,
    steering,
    unicycle,
    vehicle_params,
)
from swarmband.kernels._fastmath import c
from swarmband.kernels._jit import block, twins
from swarmband.kernels._pack import MODEL_HOLONOMIC, MODEL_UNICYCLE
from swarmband.kernels._records import Bands, Drive, GridKeys, State

Arr = Any

BLOCK = 256  # robots per task


# The phases read and write the block's own robots through views indexed by the loop counter:
# indexed x[s0 + t], with the block an argument that LLVM cannot prove >= 0, every access kept
# Numba's negative-index select and the loops gathered and scattered. (Plain local views: a
# named tuple of views built inside a kernel lost its stores, Numba 0.68.)
#
# Each phase is a function of its own (``block``), compiled once and called by every step
# kernel, and the vehicle model is fixed when a step kernel is compiled: inlined into one
# body with both models behind a run-time branch, the step took 18-22 s to compile from an
# empty cache (9 s of it the vehicle phase), most of it Numba's IR inlining and typing of
# the model that the swarm does not drive.


@block
def _formation_terms(s: State, s0: int, m: int, fp: Any, ux: Arr, uy: Arr) -> None:
    """``ux, uy`` ``[m]`` = the formation terms of (28)/(30) at robots ``s0 .. s0 + m``."""
    xb = s.x[s0:s0 + m]
    yb = s.y[s0:s0 + m]
    for t in range(m):
        u = np.uint64(t)  # (unsigned: LLVM did not prove this t >= 0, and gathered again)
        ux[u], uy[u] = formation_velocity(xb[u], yb[u], fp)


@block
def _field_out(s0: int, m: int, ux: Arr, uy: Arr, drive: Drive, out: State) -> None:
    """``out.x, out.y`` of robots ``s0 .. s0 + m`` = their field vectors plus the
    feedforward (model -1)."""
    oxb = out.x[s0:s0 + m]
    oyb = out.y[s0:s0 + m]
    ffx, ffy = drive.ffx, drive.ffy
    zero = c(0.0, ffx)
    for t in range(m):  # (28): ux, uy hold the field and the members' repulsion already
        oxb[t] = steering(ux[t], zero, zero, ffx)
        oyb[t] = steering(uy[t], zero, zero, ffy)


def _vehicle_steps_for(model: int) -> Any:
    """The vehicle phase of ``model`` (a constant of the compiled code): ``out`` = robots
    ``s0 .. s0 + m`` moved by the field vectors ``ux, uy`` plus the feedforward."""

    def vehicle_steps(s: State, s0: int, m: int, ux: Arr, uy: Arr, veh: Arr, drive: Drive,
                      out: State) -> None:
        xb = s.x[s0:s0 + m]
        yb = s.y[s0:s0 + m]
        thb = s.th[s0:s0 + m]
        vb = s.v[s0:s0 + m]
        oxb = out.x[s0:s0 + m]
        oyb = out.y[s0:s0 + m]
        othb = out.th[s0:s0 + m]
        ovb = out.v[s0:s0 + m]
        vp = vehicle_params(veh)
        dt, ffx, ffy = drive.dt, drive.ffx, drive.ffy
        zero = c(0.0, ffx)
        if model == MODEL_HOLONOMIC:
            for t in range(m):
                oxb[t], oyb[t], othb[t], ovb[t] = holonomic(
                    xb[t], yb[t], thb[t], steering(ux[t], zero, zero, ffx),
                    steering(uy[t], zero, zero, ffy), vp, dt)
        else:
            for t in range(m):
                oxb[t], oyb[t], othb[t], ovb[t] = unicycle(
                    xb[t], yb[t], thb[t], vb[t], steering(ux[t], zero, zero, ffx),
                    steering(uy[t], zero, zero, ffy), vp, dt)

    return block(vehicle_steps)


_HOLONOMIC_STEPS = _vehicle_steps_for(MODEL_HOLONOMIC)
_UNICYCLE_STEPS = _vehicle_steps_for(MODEL_UNICYCLE)


@block
def _new_keys(out: State, s0: int, m: int, g: GridKeys,
              key: Arr) -> tuple[float, float, float, float]:
    """``key`` of robots ``s0 .. s0 + m`` = the keys of their new positions; returns the
    positions' bounding box ``(xmin, xmax, ymin, ymax)`` in float64."""
    oxb = out.x[s0:s0 + m]
    oyb = out.y[s0:s0 + m]
    keyb = key[s0:s0 + m]
    bx0 = np.inf
    bx1 = -np.inf
    by0 = np.inf
    by1 = -np.inf
    for t in range(m):
        nx = oxb[t]
        ny = oyb[t]
        keyb[t] = key_of(nx, ny, g)
        bx0 = min(bx0, np.float64(nx))
        bx1 = max(bx1, np.float64(nx))
        by0 = min(by0, np.float64(ny))
        by1 = max(by1, np.float64(ny))
    return bx0, bx1, by0, by1


def _cells_block_for(model: int) -> Any:
    """The block of one step of a swarm of vehicle ``model``, compiled as a function of its
    own: ``model`` is a constant of the compiled code, so only its own vehicle phase is
    compiled (``drive.model`` -1 still asks for the field vectors only)."""

    def cells_block(blk: Any, state: State, ids: Arr, tie: Arr, bands: Bands,
                    grid: GridKeys, pk: Arr, veh: Arr, drive: Drive, out: State,
                    bbox: Arr) -> None:
        """Block ``blk`` (the robots from ``blk * BLOCK`` on) of one synchronous step of a
        swarm through its bands (see the module docstring).

        Args:
            state: the columns ``[n]`` (float64 or float32), any order (cell order is
                faster).
            ids: ``[n]`` the caller's index of the robot stored at each slot; tie: ``[n]``
                int64 the robots' ids in the caller's order, for the tie-break of coincident
                robots (E23): robot s has the id ``tie[ids[s]]``.
            bands: this step's bands; its ``key`` is overwritten with the keys of the new
                positions.
            grid: the grid the keys are of.
            pk: ``[N_PARAMS, 1]`` packed formation; veh: ``[N_VEHICLE]``.
            drive: the model, dt and feedforward; model -1: ``out.x, out.y`` = the field
                vectors, keys unchanged.
            out: ``[n]`` the new state, same order.
            bbox: ``[nblocks, 4]`` each block's (xmin, xmax, ymin, ymax) of the new
                positions.
        """
        s0 = blk * BLOCK
        m = min(state.x.shape[0], s0 + BLOCK) - s0
        ux = np.empty(m, dtype=state.x.dtype)
        uy = np.empty(m, dtype=state.x.dtype)
        _formation_terms(state, s0, m, formation_params(pk, 0), ux, uy)
        block_repulsion(s0, m, state.x, state.y, bands, grid.k, pair_test(pk, state.x[s0]),
                        ids, tie, ux, uy)
        if drive.model < 0:
            _field_out(s0, m, ux, uy, drive, out)
            bbox[blk, 0] = np.inf
            bbox[blk, 1] = -np.inf
            bbox[blk, 2] = np.inf
            bbox[blk, 3] = -np.inf
            return
        if model == MODEL_HOLONOMIC:
            _HOLONOMIC_STEPS(state, s0, m, ux, uy, veh, drive, out)
        else:
            _UNICYCLE_STEPS(state, s0, m, ux, uy, veh, drive, out)
        box = _new_keys(out, s0, m, grid, bands.key)
        bbox[blk, 0] = box[0]
        bbox[blk, 1] = box[1]
        bbox[blk, 2] = box[2]
        bbox[blk, 3] = box[3]

    return block(cells_block)


BLOCKS = {model: _cells_block_for(model) for model in (MODEL_HOLONOMIC, MODEL_UNICYCLE)}
"""The compiled block of each vehicle model, which the step kernels of that model call,
thread-pool and serial alike: Numba's parallel passes over the whole block inlined into the
thread-pool loop took minutes to compile."""
# (by name in the step kernels: a compiled function held in a closure would go into the key
# of their disk cache, which holds the closure's values)
_HOLONOMIC_BLOCK, _UNICYCLE_BLOCK = BLOCKS[MODEL_HOLONOMIC], BLOCKS[MODEL_UNICYCLE]


def _cells_step_for(model: int) -> tuple[Any, Any]:
    """``(parallel, serial)`` step kernels of vehicle ``model``: one step (the block's
    arguments), a block per task."""

    def cells_step(state: State, ids: Arr, tie: Arr, bands: Bands, grid: GridKeys, pk: Arr,
                   veh: Arr, drive: Drive, out: State, bbox: Arr) -> None:
        for blk in prange((state.x.shape[0] + BLOCK - 1) // BLOCK):
            # (blk as int64: prange's index is unsigned, and the block compiled for a
            # second integer type took as long again)
            b = np.int64(blk)
            if model == MODEL_HOLONOMIC:
                _HOLONOMIC_BLOCK(b, state, ids, tie, bands, grid, pk, veh, drive, out, bbox)
            else:
                _UNICYCLE_BLOCK(b, state, ids, tie, bands, grid, pk, veh, drive, out, bbox)

    return twins(cells_step)


class Kernels:
    """The cell-list kernels of one kind: on the thread pool, or on the calling thread."""

    def __init__(self, parallel: bool) -> None:
        self.parallel = parallel
        k = _cellsort
        self.compute_keys = k.compute_keys if parallel else k.compute_keys_serial
        self.bounding_box = k.bounding_box if parallel else k.bounding_box_serial
        self.histogram = k.histogram if parallel else k.histogram_serial
        self.offsets = k.offsets if parallel else k.offsets_serial
        self.scatter_bands = k.scatter_bands if parallel else k.scatter_bands_serial
        self.scatter_state = k.scatter_state if parallel else k.scatter_state_serial
        self.cells_step = {model: STEPS[model][0 if parallel else 1] for model in BLOCKS}
        """The step kernel of each vehicle model (its ``drive.model`` -1: the field vectors
        only)."""


STEPS = {model: _cells_step_for(model) for model in BLOCKS}
PARALLEL = Kernels(True)
SERIAL = Kernels(False)
