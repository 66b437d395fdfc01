"""The Dask client a sweep runs on: a local cluster of this machine's cores, or a scheduler's.

The local cluster listens on the loopback interface only and has no dashboard, so nothing of
it is reachable from the network (the scheduler's HTTP server, which Dask always starts,
serves only its health check, on a free loopback port). Its workers are processes with one
thread each (a run is Python and NumPy under the GIL), and one Numba thread per core. It
is shut down, and its processes ended, whichever way the block is left.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import importlib
import logging
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypedDict

from swarmband.sweep.spec import SweepError


class ClusterOptions(TypedDict, total=False):
    """The options sweeps and studies share: where the runs go, ``workers`` (the processes
    of a local cluster, this machine's cores by default) or ``scheduler`` (the address of an
    existing Dask scheduler; not both), ``figures`` (draw ``DIR/figures/``, default True),
    and ``stop``, polled while runs are out (True cancels what is left)."""

    workers: int | None
    scheduler: str | None
    figures: bool
    stop: Callable[[], bool] | None


#: Seconds to wait for an existing scheduler to answer.
CONNECT_TIMEOUT = 30.0
#: Seconds the handshake's probe may take beyond it (Dask's own timeout speaks first).
_PROBE_MARGIN = 5.0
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


def _probe(dd: Any, address: str, timeout: float) -> None:
    """Open and close one Dask connection to ``address``, its handshake included, within
    ``timeout`` (and a margin).

    Dask's ``Client(address, timeout=...)`` bounds the TCP connection, not the handshake
    that follows: a listener that never answers holds it forever, and one that answers in
    another protocol (an HTTP or SSH server) is read as a message of exabytes. The probe
    runs on an event loop of its own, in a thread, so that it works where the caller's
    thread already runs one (Jupyter).

    Raises:
        SweepError: no connection, no answer in time, or an answer that is not Dask's.
    """

    async def handshake() -> None:
        comm = await asyncio.wait_for(
            dd.comm.connect(address, timeout=timeout), timeout + _PROBE_MARGIN
        )
        await comm.close()

    where = f"--scheduler {address}"
    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="swarmband-probe") as ex:
        try:
            ex.submit(asyncio.run, handshake()).result()
        except TimeoutError:  # (an OSError: first) connected, and no answer came
            raise SweepError(
                f"{where}: no Dask scheduler answered within {timeout + _PROBE_MARGIN:g} s "
                "(is it one?)"
            ) from None
        except (OSError, ValueError) as e:  # refused, unreachable, a malformed address
            raise SweepError(f"{where}: cannot connect ({' '.join(str(e).split())})") from None
        except Exception as e:  # whatever the bytes of another protocol were read as
            raise SweepError(
                f"{where}: not a Dask scheduler: it answered in another protocol "
                f"({type(e).__name__} reading its reply)"
            ) from None


@contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client for the block: on ``scheduler`` (an address such as
    ``tcp://host:8786``) when given, else on a new local cluster of ``workers`` processes
    (this machine's cores by default), closed at the end of the block.

    Raises:
        SweepError: Dask distributed is not installed, ``workers`` is below 1, or the
            scheduler cannot be reached or is not a Dask scheduler (within
            :data:`CONNECT_TIMEOUT` seconds and a margin).
    """
    dd = distributed()
    if scheduler is not None:
        _probe(dd, scheduler, CONNECT_TIMEOUT)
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
