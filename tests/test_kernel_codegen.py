"""The step kernels' loops over consecutive robots load and store vectors, never gather.

A body that a step kernel calls receives its block (task) index as an argument, so an index
``blk * BLOCK + t`` is not known to be >= 0 there; Numba then keeps its negative-index select
on every access and LLVM vectorises the loop with gathers and scatters, several times slower
per element (docs/performance.md, "One body for both kernels of a step"). The bodies are
compiled afresh here (a cached kernel's machine code cannot be inspected) and their x86 code
is searched for gather and scatter instructions; on a CPU without them (no AVX2) there is
nothing to check.
"""

from __future__ import annotations

import re
from typing import Any

import numba
import numpy as np
import pytest
from llvmlite import binding as llvm

from swarmband.dynamics import HolonomicParams, UnicycleParams
from swarmband.formations import Formation
from swarmband.kernels import BatchedSwarms, FastSwarm, _batched, _cells, pack_formations
from swarmband.kernels._jit import FASTMATH
from swarmband.kernels._pack import MODEL_HOLONOMIC, MODEL_UNICYCLE

pytestmark = pytest.mark.skipif(
    "+avx2" not in llvm.get_host_cpu_features().flatten(),
    reason="the host CPU has no vector gathers (AVX2) to look for",
)

GATHER = re.compile(r"^\s+(v(?:p?gather|p?scatter)\w*)\s", re.MULTILINE)
F = Formation(R_star=6.0, gamma=0.6, dR_in=1.5, dR_out=1.5, dR_avoid=2.0)


def _gathers(kernel: Any, body: Any, dtype: type) -> list[str]:
    """The gather and scatter instructions of ``body`` (called by ``kernel`` with the block
    index first, then the kernel's own arguments, the state first) compiled again, without
    the disk cache, for each signature ``kernel`` ran with on ``dtype`` states."""
    sigs = [
        (numba.types.int64, *sig)
        for sig in kernel.signatures
        if str(sig[0].types[0].dtype) == np.dtype(dtype).name  # (the state's x)
    ]
    assert sigs, f"no step ran {kernel.py_func.__name__} on {np.dtype(dtype).name}"
    fresh = numba.njit(error_model="numpy", fastmath=FASTMATH)(body.py_func)
    found = []
    for sig in sigs:
        fresh.compile(sig)
        found += GATHER.findall(fresh.inspect_asm(sig))
    return found


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("model", [MODEL_HOLONOMIC, MODEL_UNICYCLE])
def test_the_cell_block_loads_its_robots_as_vectors(dtype: type, model: int) -> None:
    rng = np.random.default_rng(0)
    s = np.zeros((600, 4))
    s[:, :2] = rng.uniform(-40.0, 40.0, (600, 2))
    vehicle = UnicycleParams() if model == MODEL_UNICYCLE else HolonomicParams()
    fs = FastSwarm(s, F, vehicle=vehicle, sensing_radius=4.0, dtype=dtype, search="cells",
                   parallel=False)
    fs.step(0.05)
    # (the block's code includes the phases it calls: each its own compiled function)
    assert _gathers(_cells.STEPS[model][1], _cells.BLOCKS[model], dtype) == []


def test_the_batched_task_loads_its_swarms_as_vectors() -> None:
    rng = np.random.default_rng(1)
    pk = pack_formations([F] * 3, sensing_radius=4.0)
    s = np.zeros((3, 6, 4))
    s[..., :2] = rng.uniform(-8.0, 8.0, (3, 6, 2))
    BatchedSwarms(s, pk, vehicle=UnicycleParams(), parallel=False).step(0.05)
    assert _gathers(_batched.batched_step_serial, _batched._batched_task, np.float64) == []
