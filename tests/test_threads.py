"""How many threads the kernels and the sweep's workers take: never more than the CPUs the
process may use, a container's CPU quota included (which the affinity does not show)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

#: In a fresh interpreter: loky reports ``cpus``; the kernels' pool is set up; the calling
#: thread's count is printed. ``before``: a count the user set first (0: none).
_PROBE = r"""
import sys
import loky
loky.cpu_count = lambda only_physical_cores=False: int(sys.argv[1])
import numba
before = int(sys.argv[2])
if before:
    numba.set_num_threads(before)
from swarmband.kernels._threads import prepare_threads
prepare_threads()
print(numba.get_num_threads(), numba.config.THREADING_LAYER)
"""


def _probe(cpus: int, before: int = 0, **env: str) -> tuple[int, str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, str(cpus), str(before)],
        env={**clean, **env}, capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    threads, layer = out.stdout.split()
    return int(threads), layer


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


needs_two = pytest.mark.skipif(_cpus() < 2, reason="Numba's pool has one thread on one CPU")


@needs_two
def test_the_kernels_take_no_more_threads_than_the_cpu_quota() -> None:
    """A container's quota of one CPU on a machine whose affinity shows more: one thread."""
    assert _probe(cpus=1) == (1, "workqueue")


@needs_two
def test_the_users_thread_choices_are_kept() -> None:
    assert _probe(cpus=1, NUMBA_NUM_THREADS="2")[0] == 2  # the environment's count
    assert _probe(cpus=2, before=1)[0] == 1  # a smaller count set for the thread: not raised
    assert _probe(cpus=1, NUMBA_THREADING_LAYER="default") == (1, "default")  # its layer
    assert _probe(cpus=_cpus())[0] == _cpus()  # no quota: Numba's own count


def test_the_sweeps_local_cluster_counts_the_cpu_quota(monkeypatch: pytest.MonkeyPatch) -> None:
    import loky

    from swarmband.sweep.cluster import local_cores

    monkeypatch.setattr(loky, "cpu_count", lambda only_physical_cores=False: 3)
    assert local_cores() == 3
    monkeypatch.setattr(loky, "cpu_count", lambda only_physical_cores=False: 0)
    assert local_cores() == 1
