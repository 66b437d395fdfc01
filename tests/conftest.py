"""Settings of the test session."""

import os

from hypothesis import settings

# `pytest -n 2` runs two workers on the two cores of CI's machine: a Numba thread pool of two
# in each would oversubscribe them, and the pool's threads would wait on each other. One
# thread per worker; the parallel kernels still run (and are compared with the serial ones).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

# Hypothesis' deadline (200 ms an example) is a timing: with both cores busy beside the suite,
# a first example that builds a ROS 2 type store took 380 ms. No test may depend on the
# machine's speed; the examples' counts bound the time instead.
settings.register_profile("swarmband", deadline=None)
settings.load_profile("swarmband")


def pytest_configure(config: object) -> None:
    """Under `pytest -n N` (N >= 2), compile the kernels once, before the workers start.

    Each worker would otherwise compile every kernel variant it meets (Numba compiles on the
    first call and the two workers meet the same variants at about the same time): on a
    fresh clone that doubled the compile time. The variants are shared out over N processes
    (``swarmband.sim.warm``), and the workers load them from Numba's cache.
    """
    import sys
    import time

    getoption = getattr(config, "getoption")  # noqa: B009 (a pytest Config)
    if hasattr(config, "workerinput"):  # an xdist worker: the controller has done it
        return
    n = getoption("numprocesses", None)
    if not isinstance(n, int) or n < 2:
        return
    from swarmband.sim.warm import warm

    t0 = time.perf_counter()
    warm(jobs=n)
    print(f"swarmband: kernels compiled once for {n} workers in "
          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
