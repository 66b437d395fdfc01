"""Settings of the test session."""

import os

# `pytest -n 2` runs two workers on the two cores of CI's machine: a Numba thread pool of two
# in each would oversubscribe them, and the pool's threads would wait on each other. One
# thread per worker; the parallel kernels still run (and are compared with the serial ones).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
