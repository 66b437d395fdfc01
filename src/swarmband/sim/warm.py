"""Compile every kernel variant the library uses ahead of time, in parallel processes.

Numba compiles a kernel on its first call for each type signature and keeps the machine
code in its disk cache (``cache=True``; ``NUMBA_CACHE_DIR`` where set). A fresh install
therefore pays the compile time on first use, and two processes that start at once (two
test workers, two runs) each pay it in full. :func:`warm` calls each variant once on a tiny
swarm, the variants shared out over ``jobs`` processes, so that later processes load them
from the cache::

    python -m swarmband.sim.warm --jobs 2

The tasks are the library's own calls (the same argument types as a run), so the cache
entries they leave are the ones a run looks up.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

from swarmband.dynamics import UnicycleParams
from swarmband.formations import Formation

_FORMATION = Formation(R_star=6.0, gamma=0.6, dR_in=1.5, dR_out=1.5, dR_avoid=2.0)


def _state(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    s = np.zeros((n, 4))
    s[:, :2] = rng.uniform(-8.0, 8.0, (n, 2))
    return s


def _swarm(dtype: type, search: str, parallel: bool | None = None) -> None:
    from swarmband.kernels import FastSwarm

    n = 8 if search == "dense" else 200
    for vehicle in (None, UnicycleParams()):
        fs = FastSwarm(_state(n), _FORMATION, vehicle=vehicle, sensing_radius=4.0, dtype=dtype,
                       search=search, parallel=parallel)  # type: ignore[arg-type]
        fs.step(0.05)
        fs.velocities()


def _batched(dtype: type, parallel: bool) -> None:
    from swarmband.kernels import BatchedSwarms, pack_formations

    pk = pack_formations([_FORMATION, _FORMATION], sensing_radius=4.0)
    s = np.stack([_state(6), _state(6)])
    bs = BatchedSwarms(s, pk, dtype=dtype, parallel=parallel)
    bs.step(0.05)
    bs.velocities()


def _robot() -> None:
    from swarmband.kernels import pack_robot, robot_velocity_fast

    nb = _state(5)[:, :2]
    pk = pack_robot(_FORMATION, sensing_radius=4.0)
    robot_velocity_fast((0.5, 0.5), nb, pk)
    robot_velocity_fast((0.5, 0.5), nb, pk, robot_id=0, neighbour_ids=np.arange(1, 6))


def _engine() -> None:
    from swarmband.kernels import EngineWorkspace, integrate, repulsion

    s = _state(20)
    fs = EngineWorkspace().swarm_for(
        s, _FORMATION, center=(0.0, 0.0), heading=0.0, ids=np.arange(20), vehicle=None,
        sensing_radius=math.inf, perp=1.0, flow=1.0,
    )  # fmt: skip
    fs.velocities()
    integrate(s, np.ones((20, 2)), 0.05)
    repulsion(s[:, :2], alpha_avoid=1.0, dR_avoid=2.0, kappa=1.0, sensing_radius=4.0)


def _table(parallel: bool) -> None:
    from swarmband.kernels import table_repulsion, table_repulsion_serial

    n = 6
    p = _state(n)[:, :2]
    q = np.ascontiguousarray(np.broadcast_to(p, (n, n, 2)))
    mask = ~np.eye(n, dtype=bool)
    one = np.ones(n)
    out = np.empty(n), np.empty(n)
    run = table_repulsion if parallel else table_repulsion_serial
    run(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
        np.ascontiguousarray(q[..., 0]), np.ascontiguousarray(q[..., 1]), mask, one, one, one,
        *out)


def _dense_and_engine() -> None:
    _swarm(np.float64, "dense")
    _engine()  # (its repulsion and field calls use the float64 all-pairs kernel just compiled)


def _spacing() -> None:
    """The even-spacing controller's correction (with and without an arc's walls)."""
    from swarmband.fields.even import ArcPairs, Walls
    from swarmband.kernels import spacing_correction

    pairs = ArcPairs(i=np.array([0, 1]), d=np.array([1.0, -1.0]), tie=np.array([True, False]))
    spacing_correction(2, pairs, 2, 5.0)
    spacing_correction(2, pairs, 2, 5.0, Walls(ahead=np.ones(2), behind=np.ones(2)))


def _both(run: Callable[[bool], None]) -> None:
    """The calling-thread and the thread-pool kernel of a step: they call one compiled body
    (the cell step's block, the batched step's task), which the first of them compiles."""
    run(False)
    run(True)


#: Every variant, with its compile time in seconds measured from an empty cache, the tasks
#: in this order in one process (Intel Xeon, family 6 model 167, 2.6 GHz, 2026-12-18): the
#: shares are dealt by it. A step's two kernels are one task, so that one process compiles
#: the body they share.
TASKS: dict[str, tuple[float, Callable[[], None]]] = {
    "cells-f64": (17.6, lambda: _both(lambda p: _swarm(np.float64, "cells", parallel=p))),
    "cells-f32": (16.8, lambda: _swarm(np.float32, "cells", parallel=False)),
    "dense-f64": (14.7, _dense_and_engine),
    "batched-f64": (11.4, lambda: _both(lambda p: _batched(np.float64, p))),
    "batched-f32": (9.5, lambda: _batched(np.float32, False)),
    "dense-f32": (6.8, lambda: _swarm(np.float32, "dense")),
    "robot": (3.0, _robot),
    "spacing": (1.9, _spacing),
    "table-parallel": (1.3, lambda: _table(True)),
    "table": (0.4, lambda: _table(False)),
}


def shares(jobs: int) -> list[list[str]]:
    """The tasks dealt over ``jobs`` processes, longest first to the least loaded one."""
    load = [0.0] * jobs
    out: list[list[str]] = [[] for _ in range(jobs)]
    for name, (cost, _) in sorted(TASKS.items(), key=lambda kv: -kv[1][0]):
        k = load.index(min(load))
        out[k].append(name)
        load[k] += cost
    return [s for s in out if s]


def run_tasks(names: list[str], verbose: bool = False) -> None:
    """Run the named tasks in this process."""
    for name in names:
        t0 = time.perf_counter()
        TASKS[name][1]()
        if verbose:
            print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)


def warm(jobs: int = 2, verbose: bool = False, timeout: float = 1800.0) -> None:
    """Compile every variant of :data:`TASKS`, shared out over ``jobs`` processes.

    Raises:
        RuntimeError: a process failed (its output is in the message).
    """
    names = list(TASKS)
    jobs = max(1, min(int(jobs), len(names)))
    if jobs == 1:
        run_tasks(names, verbose)
        return
    cmd = [sys.executable, "-m", "swarmband.sim.warm", "--only"]
    env = {**os.environ, "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS", "1")}
    procs = [
        subprocess.Popen([*cmd, ",".join(s), *(["--verbose"] if verbose else [])], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for s in shares(jobs)
    ]
    failed = []
    for p in procs:
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            out, _ = p.communicate()
        if verbose and out:
            print(out, end="", file=sys.stderr)
        if p.returncode != 0:
            failed.append(out.strip().splitlines()[-1] if out.strip() else f"status {p.returncode}")
    if failed:
        raise RuntimeError("compiling the kernels failed: " + "; ".join(failed))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m swarmband.sim.warm", description=__doc__)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--only", default="", help="comma-separated task names (one process)")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.only:
        names = [n for n in a.only.split(",") if n]
        unknown = sorted(set(names) - set(TASKS))
        if unknown:
            ap.error(f"unknown task(s) {', '.join(unknown)}; known: {', '.join(TASKS)}")
        run_tasks(names, a.verbose)
    else:
        warm(a.jobs, a.verbose)
        print(f"kernels compiled (or loaded from the cache) in "
              f"{math.ceil(time.perf_counter() - t0)} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
