"""The Dask client a sweep runs on: a local cluster of this machine's cores, or a scheduler's.

The local cluster listens on the loopback interface only and has no dashboard, so nothing of
it is reachable from the network (the scheduler's HTTP server, which Dask always starts,
serves only its health check, on a free loopback port). Its workers are processes with one
thread each (a run is Python and NumPy under the GIL), and one Numba thread per core. It
is shut down, and its processes ended, whichever way the block is left.
"""

from __future__ import annotations

import importlib
import logging
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from swarmband.sweep.spec import SweepError

#: Seconds to wait for an existing scheduler to answer.
CONNECT_TIMEOUT = 30.0
#: Dask settings of the local cluster: its scheduler's HTTP server has only the health check.
_LOCAL_CONFIG = {"distributed.scheduler.http.routes": ["distributed.http.health"]}


def local_cores() -> int:
    """The CPUs this process may use: its affinity, and a container's CPU quota (cgroup v1
    or v2), which the affinity does not show (``loky.cpu_count``)."""
    import loky

    return max(1, int(loky.cpu_count()))


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Start child processes with SIGINT ignored: Ctrl-C at a terminal signals the whole
    process group, and the sweep (not each worker) decides what an interruption does. The
    workers inherit the ignored disposition; this process gets its own handler back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def distributed() -> Any:
    """The ``distributed`` module, imported on first use. Typed as Any: its API is only
    partly annotated, and this package uses a handful of its calls."""
    try:
        return importlib.import_module("distributed")
    except ImportError:
        raise SweepError(
            "swarmband sweep needs Dask distributed: pip install 'swarmband[sweep]'"
        ) from None


@contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client for the block: on ``scheduler`` (an address such as
    ``tcp://host:8786``) when given, else on a new local cluster of ``workers`` processes
    (this machine's cores by default), closed at the end of the block.

    Raises:
        SweepError: Dask distributed is not installed, ``workers`` is below 1, or the
            scheduler cannot be reached.
    """
    dd = distributed()
    if scheduler is not None:
        try:
            client = dd.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as e:
            raise SweepError(
                f"--scheduler {scheduler}: cannot connect ({' '.join(str(e).split())})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = local_cores() if workers is None else workers
    if n < 1:
        raise SweepError(f"--workers {n}: must be at least 1")
    numba_threads = str(max(1, local_cores() // n))
    dask: Any = importlib.import_module("dask")
    with _sigint_ignored(), dask.config.set(_LOCAL_CONFIG):
        cluster = dd.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            worker_dashboard_address=None,
            # LocalCluster's dashboard_address=None still leaves the scheduler's HTTP server
            # on port 8787: on a free loopback port instead, and without the dashboard.
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            # (CRITICAL: at ERROR, a worker whose scheduler closes under it on Ctrl-C logs a
            # heartbeat traceback on a loaded machine; a failed run is recorded by the sweep)
            silence_logs=logging.CRITICAL,
            env={"NUMBA_NUM_THREADS": numba_threads},
        )
    try:
        client = dd.Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
