"""Settings of the test session."""

import os

import pytest

# `pytest -n 2` runs two workers on the two cores of CI's machine: a Numba thread pool of two
# in each would oversubscribe them, and the pool's threads would wait on each other. One
# thread per worker; the parallel kernels still run (and are compared with the serial ones).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

# The tests that run the compiled kernels share one worker: each worker that ran some would
# compile the same kernels again (Numba compiles once per process, minutes of CPU, then
# caches). `--dist loadgroup` (pyproject.toml) sends a group to one worker.
NUMBA_MODULES = {
    "test_kernels.py",
    "test_engine_kernel.py",
    "test_backends.py",
    "test_coincident.py",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in NUMBA_MODULES or "compiled" in item.name:
            item.add_marker(pytest.mark.xdist_group("numba"))
