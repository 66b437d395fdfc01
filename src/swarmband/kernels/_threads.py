"""Numba's thread pool for the kernels: when a step uses it, and how it is set up."""

from __future__ import annotations

import os
from typing import Any

import numba

PARALLEL_MIN = 16_384
"""From this many robots (agents, for batched swarms) a step runs on Numba's thread pool;
below it on the calling thread: a pool launch costs 20-150 us on the development VMs, 5 of
them per cell-list step, which is more than the work a second core saves for small swarms."""


def prepare_threads() -> None:
    """Set up Numba's thread pool for the kernels, keeping what the user chose.

    Called before the first parallel kernel runs, in the thread that will call it:

    - the ``workqueue`` threading layer, unless the user chose one (``NUMBA_THREADING_LAYER``
      or ``numba.config.THREADING_LAYER``), and only before Numba's pool has started. On the
      2-core development VMs the OpenMP layer that Numba picks by default when it is
      installed parks its workers so deeply that every parallel launch costs 4-8 ms
      (measured: median 8 ms for an empty ``prange`` loop, against 22 us with
      ``workqueue``), which dwarfs a step of 10^5 robots;
    - at most as many threads as the CPUs this process may use: Numba sizes its pool by
      the CPUs it may run on, which ignores a container's CPU quota (``docker --cpus``, a
      Kubernetes limit, a batch job's cgroup), and more threads than the quota slowed a
      step of 2e5 robots by about a third (measured: 16 threads in a 1-CPU quota 7.7e6
      agent-steps/s, 1 thread 1.2e7). ``loky.cpu_count()`` reads the quota (cgroup v1 and
      v2) and the affinity; ``numba.set_num_threads`` applies it to the calling thread.
      Kept: ``NUMBA_NUM_THREADS``, and a smaller count the user set for the thread.
    """
    from numba.np.ufunc import parallel

    config: Any = numba.config
    if not parallel._is_initialized and not os.environ.get("NUMBA_THREADING_LAYER"):
        if str(config.THREADING_LAYER).lower() == "default":
            config.THREADING_LAYER = "workqueue"
    if os.environ.get("NUMBA_NUM_THREADS"):
        return
    import loky

    fit = max(1, int(loky.cpu_count()))
    if numba.get_num_threads() > fit:
        numba.set_num_threads(fit)
