"""swarmband's performance benchmark (not a test): agent-steps per second, side by side.

Run from the repository root::

    .venv/bin/python benchmarks/bench.py            # full run, ~3 minutes (2-core 2.6 GHz Xeon)
    .venv/bin/python benchmarks/bench.py --quick    # small sizes, ~2 minutes
    .venv/bin/python benchmarks/bench.py --sizes 1e4,1e5,1e6 --dtypes float64 \
        --batches 1e4 --only swarm,batched,bandwidth,firststep --repeats 3   # the targets

It prints the CPU model (``/proc/cpuinfo``) and a table, saves every number to
``benchmarks/results.json`` under that CPU model and its family and model numbers (one entry
per CPU: a run replaces its own CPU's entry and keeps the others) and rewrites the table
section of ``docs/performance.md`` (between the ``bench:begin`` / ``bench:end`` markers) with
every CPU's entry.

The one-swarm sizes are measured side by side: at each N the NumPy + cKDTree step and the
compiled step alternate, repeat after repeat, so a disturbance hits both. ``firststep`` runs a
1e6-robot swarm's first step in a fresh process, once with an empty Numba cache (a new
``NUMBA_CACHE_DIR``: everything compiles) and once more with the cache it left (a warm start).
``profile`` splits a float64 step of the largest N by kernel, on one thread and on the pool.

Workloads (all holonomic robots, dt = 0.05 s, max speed 2 m/s):

- one swarm of N robots spread uniformly over a square whose side is chosen from N and the
  sensing radius (20 m) so that each robot has about 8 neighbours; the formation is an
  ellipse of R* = side / 4, gamma = 0.5, dR_in = dR_out = side / 20 (at least 2 m),
  dR_avoid = 4.4 m, kappa = 1, epsilon = 1e-3 around the square's centre;
- B swarms of 10 robots, each in a 30 m square around its own formation (R* = 10 m);
- one robot's controller call with 10 neighbours.

Each number is the best of several repeats (the development machines are shared: the best
is the least disturbed). Peers on the same workload: a naive per-robot Python loop (the
paper's computation as a straight port, small N), the NumPy + scipy cKDTree vectorised step
(swarmband's reference path, what ``swarmband.sim`` runs), VMAS's ``dispersion`` scenario
with 10 agents (if ``vmas`` is installed: ``pip install .[bench]``), and the machine's memory
bandwidth measured here, turned into an agent-step roof.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numba  # noqa: E402
from machine import cpu_detail, cpu_model  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from swarmband.control import robot_velocity  # noqa: E402
from swarmband.dynamics import HolonomicParams, holonomic  # noqa: E402
from swarmband.fields import formation_field, sparse_avoidance  # noqa: E402
from swarmband.formations import Formation  # noqa: E402
from swarmband.kernels import (  # noqa: E402
    BatchedSwarms,
    FastSwarm,
    pack_formations,
    pack_robot,
    robot_velocity_fast,
)
from swarmband.kernels._threads import prepare_threads  # noqa: E402

RADIUS = 20.0
DT = 0.05
VEHICLE = HolonomicParams(gain=1.0, max_speed=2.0)


# --- workloads ---------------------------------------------------------------------------------


def side_for(n: int) -> float:
    """Square side giving ~8 neighbours within RADIUS: n pi R^2 / side^2 = 8."""
    return math.sqrt(n * math.pi * RADIUS * RADIUS / 8.0)


def one_swarm(n: int, seed: int = 0) -> tuple[np.ndarray, Formation]:
    L = side_for(n)
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-L / 2, L / 2, (n, 2))
    d = max(2.0, L / 20.0)
    f = Formation(
        R_star=L / 4.0, gamma=0.5, dR_in=d, dR_out=d, dR_avoid=4.4, kappa=1.0, epsilon=1e-3
    )
    return pos, f


def best_of(fn: Callable[[], Any], repeats: int) -> float:
    """The smallest wall time of ``repeats`` calls, seconds."""
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


# --- the compiled paths ------------------------------------------------------------------------


def bench_fast(n: int, dtype: Any, repeats: int) -> dict[str, Any]:
    pos, f = one_swarm(n)
    fs = FastSwarm(pos, f, vehicle=VEHICLE, sensing_radius=RADIUS, dtype=dtype)
    fs.step(DT)
    steps = max(1, min(50, int(2e6 // n)))
    t = best_of(lambda: fs.run(steps, DT), repeats) / steps
    return {
        "n": n,
        "dtype": np.dtype(dtype).name,
        "path": fs.search,
        "s_per_step": t,
        "agent_steps_per_s": n / t,
    }


def bench_batched(B: int, dtype: Any, repeats: int) -> dict[str, Any]:
    n = 10
    rng = np.random.default_rng(1)
    f = Formation(R_star=10.0, gamma=0.6, dR_in=1.0, dR_out=2.0, dR_avoid=3.0)
    pk = pack_formations([f], sensing_radius=RADIUS)[:, [0] * B]
    pos = rng.uniform(-15.0, 15.0, (B, n, 2))
    bs = BatchedSwarms(pos, pk, vehicle=VEHICLE, dtype=dtype)
    bs.step(DT)
    steps = max(1, min(50, int(2e6 // (B * n))))
    t = best_of(lambda: bs.run(steps, DT), repeats) / steps
    return {
        "B": B,
        "n": n,
        "dtype": np.dtype(dtype).name,
        "s_per_step": t,
        "agent_steps_per_s": B * n / t,
    }


def bench_robot_call(repeats: int) -> dict[str, Any]:
    rng = np.random.default_rng(2)
    f = Formation(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4)
    pk = pack_robot(f, sensing_radius=RADIUS)
    p = np.array([20.0, 3.0])
    nb = p + rng.uniform(-10.0, 10.0, (10, 2))
    robot_velocity_fast(p, nb, pk)
    loops = 20000

    def fast() -> None:
        for _ in range(loops):
            robot_velocity_fast(p, nb, pk)

    def ref() -> None:
        for _ in range(loops // 20):
            robot_velocity(p, nb, f, sensing_radius=RADIUS)

    t_fast = best_of(fast, repeats) / loops
    t_ref = best_of(ref, repeats) / (loops // 20)
    return {"neighbours": 10, "fast_us": t_fast * 1e6, "numpy_reference_us": t_ref * 1e6}


# --- peers -------------------------------------------------------------------------------------


def numpy_step(state: np.ndarray, f: Formation, fp: Any) -> np.ndarray:
    """The reference path: the engine's large-swarm step (k-d tree pairs, NumPy fields)."""
    pos = state[:, :2]
    pairs = cKDTree(pos).query_pairs(RADIUS, output_type="ndarray")
    i = np.r_[pairs[:, 0], pairs[:, 1]]
    j = np.r_[pairs[:, 1], pairs[:, 0]]
    u = formation_field(pos, f.center, f.heading, fp)
    u = u + sparse_avoidance(pos, i, j, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    return holonomic.step(state, u, DT, VEHICLE)


def bench_numpy(n: int, repeats: int) -> dict[str, Any]:
    pos, f = one_swarm(n)
    fp = f.field_params()
    state = np.zeros((n, 4))
    state[:, :2] = pos
    numpy_step(state, f, fp)
    t = best_of(lambda: numpy_step(state, f, fp), repeats)
    return {"n": n, "s_per_step": t, "agent_steps_per_s": n / t}


def naive_step(state: list[list[float]], f: Formation) -> list[list[float]]:
    """The paper's per-robot computation, a straight port: one robot at a time, plain floats,
    every other robot checked against the sensing radius."""
    cx, cy = f.center
    c, s = math.cos(f.heading), math.sin(f.heading)
    g = f.gamma
    a_in, a_out = f.alpha_in, f.alpha_out
    ap_in, ap_out = f.alpha_perp_in, f.alpha_perp_out
    a_av, dra, kappa = f.alpha_avoid, f.dR_avoid, f.kappa
    out = []
    for xi, yi, th, _v in state:
        dx, dy = xi - cx, yi - cy
        x = c * dx + s * dy
        y = -s * dx + c * dy
        r = math.hypot(x, y / g)
        nx, ny = x, y / (g * g)
        m = math.hypot(nx, ny)
        nx, ny = (nx / m, ny / m) if m > 0 else (0.0, 0.0)
        s_in = 1.0 / (1.0 + math.exp(min(a_in * (r - f.R_in), 700.0)))
        s_out = 1.0 / (1.0 + math.exp(min(-a_out * (r - f.R_out), 700.0)))
        w = s_in - s_out
        dr = r - f.R_star
        npp = math.exp(-(ap_in if dr < 0 else ap_out) * dr * dr)
        sgn = -math.tanh(0.5 * ap_out * y)
        vx = w * nx - sgn * npp * ny
        vy = w * ny + sgn * npp * nx
        ux, uy = c * vx - s * vy, s * vx + c * vy
        for xj, yj, _t, _w in state:
            ex, ey = xi - xj, yi - yj
            d = math.hypot(ex, ey)
            if 0.0 < d <= RADIUS:
                k = kappa / (1.0 + math.exp(min(a_av * (d - dra), 700.0)))
                ux += k * ex / d
                uy += k * ey / d
        speed = math.hypot(ux, uy)
        if speed > VEHICLE.max_speed:
            ux, uy = ux * VEHICLE.max_speed / speed, uy * VEHICLE.max_speed / speed
            speed = VEHICLE.max_speed
        th2 = math.atan2(uy, ux) if speed >= 1e-6 else th
        out.append([xi + DT * ux, yi + DT * uy, th2, speed])
    return out


def bench_naive(n: int, repeats: int) -> dict[str, Any]:
    pos, f = one_swarm(n)
    state = [[float(x), float(y), 0.0, 0.0] for x, y in pos]
    t = best_of(lambda: naive_step(state, f), repeats)
    return {"n": n, "s_per_step": t, "agent_steps_per_s": n / t}


def bench_vmas(num_envs: int, repeats: int) -> dict[str, Any] | str:
    """VMAS ``dispersion`` with 10 agents, random continuous actions, CPU."""
    try:
        import torch
        import vmas
    except ImportError as e:
        return f"skipped: vmas is not installed ({e.name}); pip install .[bench]"
    torch.set_num_threads(max(1, os.cpu_count() or 1))
    env = vmas.make_env(
        scenario="dispersion",
        num_envs=num_envs,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_agents=10,
    )
    env.reset()
    actions = [env.get_random_action(a) for a in env.agents]

    def run() -> None:
        for _ in range(5):
            env.step(actions)

    run()
    t = best_of(run, repeats) / 5
    return {
        "num_envs": num_envs,
        "agents": 10,
        "s_per_step": t,
        "agent_steps_per_s": num_envs * 10 / t,
        "vmas": getattr(vmas, "__version__", "?"),
        "torch": torch.__version__,
    }


# --- the machine's memory-bandwidth roof -----------------------------------------------------


@numba.njit(parallel=True, cache=True)
def _triad(a: np.ndarray, b: np.ndarray, c: np.ndarray, s: float) -> None:
    for i in numba.prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def bench_bandwidth(repeats: int, n: int = 1 << 25) -> dict[str, Any]:
    """STREAM-like triad (2 reads + 1 write of float64) with Numba on all threads, and a plain
    NumPy copy: bytes per second actually moved (write-allocate not counted)."""
    a = np.zeros(n)
    b = np.ones(n)
    c = np.full(n, 2.0)
    _triad(a, b, c, 3.0)
    t = best_of(lambda: _triad(a, b, c, 3.0), repeats)
    t_copy = best_of(lambda: np.copyto(a, b), repeats)
    return {
        "triad_bytes_per_s": 3 * 8 * n / t,
        "numpy_copy_bytes_per_s": 2 * 8 * n / t_copy,
        "array_mib": 8 * n / 2**20,
    }


def bytes_per_agent_step(dtype: Any) -> float:
    """The memory traffic of one cell-list step per robot, from the arrays each pass reads
    and writes (band scan reads counted once; counters as int32; 2 threads)."""
    it = np.dtype(dtype).itemsize
    keys_per_robot = 1.6  # 4 bins per cell, 0.4 cells per robot (8 neighbours)
    counts = 2 * keys_per_robot * 4  # per-thread int32 counters
    hist = 4 + 3 * counts  # read keys; zero, read, write counters
    offsets = 3 * counts + keys_per_robot * 4
    bands = 4 + 2 * it + 3 * 2 * it  # read key and x, y; write 3 band copies
    step = 4 * it + 4 + 3 * 2 * it + 2 * keys_per_robot * 4 + 4 * it + 4
    resort = (4 * it + 8) * 2 / 16
    return hist + offsets + bands + step + resort


# --- peak memory ---------------------------------------------------------------------------


_MEMORY_PROBE = r"""
import json, resource, sys, tracemalloc
import numpy as np
sys.path.insert(0, sys.argv[3])
from swarmband.kernels import FastSwarm
from swarmband.dynamics import HolonomicParams
sys.path.insert(0, sys.argv[4])
import bench
n = int(sys.argv[1]); dtype = np.dtype(sys.argv[2])
def status(field):
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
warm_pos, warm_f = bench.one_swarm(40000)  # compiles (or loads) the thread-pool kernels
FastSwarm(warm_pos, warm_f, sensing_radius=bench.RADIUS, dtype=dtype).run(2, bench.DT)
del warm_pos
try:  # reset the peak resident set (Linux), so that compilation does not count
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
base_rss = status("VmRSS")
tracemalloc.start()
pos, f = bench.one_swarm(n)
fs = FastSwarm(pos, f, vehicle=HolonomicParams(), sensing_radius=bench.RADIUS, dtype=dtype)
del pos
fs.run(20, bench.DT)
cur, peak = tracemalloc.get_traced_memory()
rss = status("VmHWM")
print(json.dumps({"n": n, "dtype": dtype.name, "tracemalloc_peak_bytes": peak,
                  "tracemalloc_bytes_per_robot": peak / n,
                  "peak_rss_bytes": rss, "rss_increase_bytes_per_robot": (rss - base_rss) / n,
                  "baseline_rss_bytes": base_rss}))
"""


def bench_memory(n: int, dtype: Any) -> dict[str, Any] | str:
    """Peak memory of a run of n robots (20 steps, no trajectory kept), in a fresh process:
    tracemalloc's peak of the allocations made for the run (NumPy arrays are traced), and
    the growth of the peak resident set over the process after imports and compilation."""
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            _MEMORY_PROBE,
            str(n),
            np.dtype(dtype).name,
            str(ROOT / "src"),
            str(ROOT / "benchmarks"),
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=1200,
    )
    if out.returncode != 0:
        return f"failed: {out.stderr.strip().splitlines()[-1] if out.stderr else out.returncode}"
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


# --- the machine ---------------------------------------------------------------------------


# --- side by side: the reference step and the compiled one -----------------------------------


def bench_side_by_side(n: int, repeats: int) -> dict[str, Any]:
    """The NumPy + cKDTree step and the compiled float64 step on the same swarm, measured in
    alternation (best of ``repeats`` each)."""
    pos, f = one_swarm(n)
    fp = f.field_params()
    state = np.zeros((n, 4))
    state[:, :2] = pos
    fs = FastSwarm(pos, f, vehicle=VEHICLE, sensing_radius=RADIUS, dtype=np.float64)
    fs.step(DT)
    numpy_step(state, f, fp)
    steps = max(1, min(50, int(2e6 // n)))
    t_np = t_fast = math.inf
    for _ in range(repeats):
        t_np = min(t_np, best_of(lambda: numpy_step(state, f, fp), 1))
        t_fast = min(t_fast, best_of(lambda: fs.run(steps, DT), 1) / steps)
    return {
        "n": n,
        "numpy_s_per_step": t_np,
        "compiled_s_per_step": t_fast,
        "numpy_agent_steps_per_s": n / t_np,
        "compiled_agent_steps_per_s": n / t_fast,
        "ratio": t_np / t_fast,
        "threads": numba.get_num_threads() if fs.cells is not None and fs.cells.parallel else 1,
    }


class _TimedKernels:
    """A stand-in for a cell list's kernels (``CellList.kernels``) that adds each call's wall
    time to ``spent[(phase, kernel)]``, the phase being the cell-list method that called it
    (``bands``, ``resort``, ``regrid``) or ``step`` for the fused step itself."""

    def __init__(self, kernels: Any, spent: dict[tuple[str, str], float], phase: list[str]):
        self._kernels = kernels
        self._spent = spent
        self._phase = phase

    def __getattr__(self, name: str) -> Any:
        fn = getattr(self._kernels, name)
        if not callable(fn):
            return fn

        def timed(*args: Any) -> Any:
            t = time.perf_counter()
            out = fn(*args)
            key = (self._phase[-1], name)
            self._spent[key] = self._spent.get(key, 0.0) + time.perf_counter() - t
            return out

        return timed


def _in_phase(obj: Any, method: str, phase: list[str], name: str) -> None:
    """Wrap ``obj.method`` so that the kernels it calls are booked under ``name``."""
    fn = getattr(obj, method)

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        phase.append(name)
        try:
            return fn(*args, **kwargs)
        finally:
            phase.pop()

    setattr(obj, method, wrapped)


def bench_profile(n: int, parallel: bool, repeats: int) -> dict[str, Any]:
    """Where a float64 cell-list step of n robots spends its time, ns per robot: each kernel
    call timed from Python (best of ``repeats`` rounds of steps, per item), the fused step
    split by a field-only call (formation terms and band scan, no integration), and the
    rest of a step (Python, the swap of buffers) as what the kernels leave of the total."""
    pos, f = one_swarm(n)
    fs = FastSwarm(pos, f, vehicle=VEHICLE, sensing_radius=RADIUS, parallel=parallel)
    fs.run(3, DT)
    cl = fs.cells
    assert cl is not None, "the profile is of the cell-list path"
    phase = ["step"]
    spent: dict[tuple[str, str], float] = {}
    cl.kernels = _TimedKernels(cl.kernels, spent, phase)  # type: ignore[assignment]
    for method, name in (("build_bands", "bands"), ("resort", "resort"), ("regrid", "regrid"),
                         ("rekey", "regrid")):
        _in_phase(cl, method, phase, name)
    steps = 32  # two re-sorts (every 16 steps)
    best: dict[str, float] = {}
    for _ in range(repeats):
        spent.clear()
        t = time.perf_counter()
        fs.run(steps, DT)
        total = time.perf_counter() - t
        step_kernels = dict(spent)
        spent.clear()
        for _ in range(4):
            fs.velocities()
        field = spent.get(("step", "cells_step"), math.nan) / 4
        row = {f"{ph}/{k}": v / steps for (ph, k), v in step_kernels.items()}
        fused = row.get("step/cells_step", math.nan)
        row["step/formation and band scan"] = field
        row["step/integration, keys, box"] = fused - field
        row["total"] = total / steps
        row["python and the rest"] = total / steps - sum(step_kernels.values()) / steps
        for k, v in row.items():
            best[k] = min(best.get(k, math.inf), v)
    return {
        "n": n,
        "threads": numba.get_num_threads() if cl.parallel else 1,
        "ns_per_robot": {k: v / n * 1e9 for k, v in best.items()},
    }


_FIRST_STEP_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[2])
sys.path.insert(0, sys.argv[3])
import numpy as np
import bench
from swarmband.kernels import FastSwarm
t1 = time.perf_counter()
n = int(sys.argv[1])
pos, f = bench.one_swarm(n)
fs = FastSwarm(pos, f, vehicle=bench.VEHICLE, sensing_radius=bench.RADIUS)
t2 = time.perf_counter()
fs.step(bench.DT)
t3 = time.perf_counter()
fs.step(bench.DT)
t4 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "build_s": t2 - t1, "first_step_s": t3 - t2,
                  "second_step_s": t4 - t3, "to_first_step_s": t3 - t0}))
"""


def bench_first_step(n: int) -> dict[str, Any] | str:
    """A fresh process's first step of n robots: from an empty Numba cache (``cold``: the
    kernels compile; build = FastSwarm's construction, which compiles the sort kernels), and
    again with the cache that run left (``warm``: they load)."""
    import tempfile

    out: dict[str, Any] = {"n": n}
    with tempfile.TemporaryDirectory(prefix="swarmband-numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for name in ("cold", "warm"):
            t = time.perf_counter()
            r = subprocess.run(
                [
                    sys.executable,
                    "-c",
                    _FIRST_STEP_PROBE,
                    str(n),
                    str(ROOT / "src"),
                    str(ROOT / "benchmarks"),
                ],
                capture_output=True,
                text=True,
                check=False,
                timeout=1800,
                env=env,
            )
            wall = time.perf_counter() - t
            if r.returncode != 0:
                last = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode
                return f"failed ({name}): {last}"
            d = json.loads(r.stdout.strip().splitlines()[-1])
            d["process_wall_s"] = wall
            out[name] = d
    return out


# --- report ------------------------------------------------------------------------------------


def fmt(x: float) -> str:
    return f"{x:.3g}"


def side_by_side_rows(res: dict[str, Any]) -> list[dict[str, Any]]:
    """The side-by-side rows of an entry; for entries from before they were measured, the
    float64 one-swarm and NumPy rows of the same run paired by N."""
    if res.get("side_by_side"):
        return list(res["side_by_side"])
    npy = {r["n"]: r for r in res.get("numpy_ckdtree", [])}
    rows = []
    for r in res.get("one_swarm", []):
        if r["dtype"] == "float64" and r["n"] in npy:
            t_np = npy[r["n"]]["s_per_step"]
            rows.append(
                {
                    "n": r["n"],
                    "numpy_agent_steps_per_s": r["n"] / t_np,
                    "compiled_agent_steps_per_s": r["agent_steps_per_s"],
                    "ratio": t_np / r["s_per_step"],
                }
            )
    return rows


def _load() -> float | None:
    """The 1-minute load average (None where the OS has none): other work on the machine
    moves the thread-parallel figures by tens of percent."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def table(res: dict[str, Any]) -> str:
    """The report of one CPU model's entry (any section a partial run left out is skipped)."""
    lines: list[str] = []
    add = lines.append
    m = res["machine"]
    model = m.get("cpu_model", m.get("cpu", "?"))
    if m.get("cpu_detail"):
        model += f" ({m['cpu_detail']})"
    add(
        f"Measured {res['date']} on {model}, {m['cpus']} CPU cores, Numba {m['numba']} "
        f"({m['threading_layer']} threads: {m['threads']}), NumPy {m['numpy']}"
        f"{', quick run' if res.get('quick') else ''}. Best of {res['repeats']} repeats."
        + (f" Command: `{res['command']}`." if res.get("command") else "")
        + (
            f" Load average (1 min) {m['load_start']} at the start, {m['load_end']} at the end."
            if m.get("load_start") is not None and m.get("load_end") is not None
            else ""
        )
    )
    if m.get("note"):
        add("")
        add(m["note"])
    sbs = side_by_side_rows(res)
    if sbs:
        add("")
        add("#### Compiled float64 step against the NumPy + cKDTree step (same swarm)")
        add("")
        add("| N | NumPy+cKDTree agent-steps/s | compiled agent-steps/s | compiled / NumPy |")
        add("|---|---|---|---|")
        for r in sbs:
            add(
                f"| {r['n']:.0e} | {fmt(r['numpy_agent_steps_per_s'])} | "
                f"{fmt(r['compiled_agent_steps_per_s'])} | {fmt(r['ratio'])} |"
            )
        if res.get("side_by_side"):
            add("")
            add("(measured in alternation, repeat after repeat.)")
    if res.get("one_swarm"):
        add("")
        add("#### One swarm (holonomic, ~8 neighbours each)")
        add("")
        add(
            "| N | path | float64 agent-steps/s | float32 agent-steps/s | NumPy+cKDTree | "
            "float64 / NumPy | naive Python loop | float64 / naive |"
        )
        add("|---|---|---|---|---|---|---|---|")
        naive = res.get("naive_python") or []
        naive_rate = naive[-1]["agent_steps_per_s"] if naive else float("nan")
        numpy_by_n = {r["n"]: r for r in res.get("numpy_ckdtree", [])}
        f32_by_n = {r["n"]: r for r in res["one_swarm"] if r["dtype"] == "float32"}
        for r in res["one_swarm"]:
            if r["dtype"] != "float64":
                continue
            n = r["n"]
            npy = numpy_by_n.get(n)
            f32 = f32_by_n.get(n)
            add(
                f"| {n:.0e} | {r['path']} | {fmt(r['agent_steps_per_s'])} | "
                f"{fmt(f32['agent_steps_per_s']) if f32 else '-'} | "
                f"{fmt(npy['agent_steps_per_s']) if npy else '-'} | "
                f"{fmt(r['agent_steps_per_s'] / npy['agent_steps_per_s']) if npy else '-'} | "
                f"{fmt(naive_rate) if naive else '-'} | "
                f"{fmt(r['agent_steps_per_s'] / naive_rate) if naive else '-'} |"
            )
        if naive:
            add("")
            add(
                f"Naive per-robot Python loop: measured at N = "
                f"{', '.join(str(r['n']) for r in naive)} (O(N^2) all-pairs check, reported per "
                "agent-step at the largest)."
            )
    if res.get("batched"):
        add("")
        add("#### Batched swarms of 10 robots")
        add("")
        vm = res.get("vmas_dispersion")
        vm_rate = None
        if isinstance(vm, list) and vm:
            vm_rate = max(v["agent_steps_per_s"] for v in vm)
        add("| B | float64 agent-steps/s | float32 agent-steps/s | float64 / VMAS best |")
        add("|---|---|---|---|")
        b32 = {r["B"]: r for r in res["batched"] if r["dtype"] == "float32"}
        for r in res["batched"]:
            if r["dtype"] != "float64":
                continue
            f32 = b32.get(r["B"])
            ratio = fmt(r["agent_steps_per_s"] / vm_rate) if vm_rate else "-"
            add(
                f"| {r['B']:.0e} | {fmt(r['agent_steps_per_s'])} | "
                f"{fmt(f32['agent_steps_per_s']) if f32 else '-'} | {ratio} |"
            )
        if isinstance(vm, list) and vm:
            add("")
            for v in vm:
                add(
                    f"VMAS dispersion, 10 agents, {v['num_envs']} envs: "
                    f"{fmt(v['agent_steps_per_s'])} agent-steps/s (vmas {v['vmas']}, "
                    f"torch {v['torch']})."
                )
        elif isinstance(vm, str):
            add("")
            add(f"VMAS dispersion: {vm}")
    fst = res.get("first_step")
    if fst:
        add("")
        add(
            f"#### First step of {fst['n']:.0e} robots in a fresh process"
            if isinstance(fst, dict)
            else "#### First step in a fresh process"
        )
        add("")
        if isinstance(fst, str):
            add(fst)
        else:
            for name, what in (
                ("cold", "empty Numba cache (everything compiles)"),
                ("warm", "the cache that run left"),
            ):
                d = fst[name]
                add(
                    f"- {what}: {d['to_first_step_s']:.1f} s from the interpreter's start to the "
                    f"end of the first step (imports {d['import_s']:.1f} s, building the swarm "
                    f"{d['build_s']:.1f} s, first step {d['first_step_s']:.1f} s; second step "
                    f"{d['second_step_s']:.2f} s)."
                )
    prof = res.get("profile")
    if prof:
        add("")
        add(f"#### Where a float64 step of {prof[0]['n']:.0e} robots goes (ns per robot)")
        add("")
        add("Each kernel call timed from Python, best of the repeats per item; the fused step "
            "split by a field-only call (its second line is the difference of two timings: "
            "near zero, or below it, is within their noise).")
        add("")
        add("| part | " + " | ".join(f"{r['threads']} thread(s)" for r in prof) + " |")
        add("|---|" + "---|" * len(prof))
        labels = {
            "bands/histogram": "bands: histogram",
            "bands/offsets": "bands: offsets",
            "bands/scatter_bands": "bands: scatter",
            "step/formation and band scan": "fused step: formation terms and band scan",
            "step/integration, keys, box": "fused step: integration, new keys, bounding box",
            "resort/histogram": "re-sort (every 16 steps): histogram",
            "resort/offsets": "re-sort: offsets",
            "resort/scatter_state": "re-sort: scatter",
            "python and the rest": "Python, buffers, the rest",
            "total": "**total**",
        }
        keys = [k for k in labels if any(k in r["ns_per_robot"] for r in prof)]
        keys += sorted({k for r in prof for k in r["ns_per_robot"]} - set(labels)
                       - {"step/cells_step"})
        for k in keys:
            cells = [r["ns_per_robot"].get(k) for r in prof]
            add(f"| {labels.get(k, k)} | "
                + " | ".join("-" if v is None else f"{v:.1f}" for v in cells) + " |")
    rc = res.get("robot_call")
    if rc:
        add("")
        add("#### One robot's controller call, 10 neighbours")
        add("")
        add(
            f"`robot_velocity_fast`: {rc['fast_us']:.2f} us per call from Python; "
            f"`control.robot_velocity` (NumPy): {rc['numpy_reference_us']:.1f} us "
            f"({rc['numpy_reference_us'] / rc['fast_us']:.0f}x)."
        )
    bw = res.get("bandwidth")
    if bw:
        add("")
        add("#### Memory-bandwidth roof")
        add("")
        add(
            f"Triad (Numba, all threads): {bw['triad_bytes_per_s'] / 1e9:.1f} GB/s; NumPy copy "
            f"(one thread): {bw['numpy_copy_bytes_per_s'] / 1e9:.1f} GB/s."
        )
        rows = [
            *res.get("one_swarm", []),
            *(
                {
                    "dtype": "float64",
                    "n": r["n"],
                    "agent_steps_per_s": r["compiled_agent_steps_per_s"],
                }
                for r in res.get("side_by_side", [])
            ),
        ]
        for name, roof in res.get("roof", {}).items():
            big = [r for r in rows if r["dtype"] == name and r["n"] >= 1e5]
            got = max((r["agent_steps_per_s"] for r in big), default=float("nan"))
            copy_roof = roof.get("copy_agent_steps_per_s")
            extra = (
                f", {fmt(copy_roof)} from the NumPy copy ({got / copy_roof:.0%})"
                if copy_roof and big
                else (f", {fmt(copy_roof)} from the NumPy copy" if copy_roof else "")
            )
            add(
                f"- {name}: ~{roof['bytes_per_agent_step']:.0f} bytes per agent-step -> roof "
                f"{fmt(roof['agent_steps_per_s'])} agent-steps/s from the triad"
                + (
                    f" (reached {fmt(got)}, {got / roof['agent_steps_per_s']:.0%} of it)"
                    if big
                    else ""
                )
                + f"{extra}."
            )
    mems = res.get("memory")
    if mems:
        add("")
        add("#### Peak memory, no trajectory kept")
        add("")
        for mem in mems:
            if isinstance(mem, str):
                add(f"- {mem}")
                continue
            add(
                f"- N = {mem['n']:.0e}, {mem['dtype']}: tracemalloc peak "
                f"{mem['tracemalloc_bytes_per_robot']:.0f} bytes/robot; peak resident set "
                f"{mem['rss_increase_bytes_per_robot']:.0f} bytes/robot above the process "
                f"before the run (peak {mem['peak_rss_bytes'] / 2**20:.0f} MiB in all, of which "
                f"{mem['baseline_rss_bytes'] / 2**20:.0f} MiB were there before it: "
                "interpreter, NumPy, SciPy, Numba, LLVM and the compiled kernels)."
            )
    return "\n".join(lines)


def report(entries: dict[str, dict[str, Any]]) -> str:
    """Every CPU model's entry, the newest first."""
    parts = []
    for model, res in sorted(entries.items(), key=lambda kv: kv[1]["date"], reverse=True):
        parts.append(f"### {model}, {res['date'][:10]}\n\n{table(res)}")
    return "\n\n".join(parts)


def entry_key(machine: dict[str, Any]) -> str:
    """An entry's key in results.json: the CPU's model name and, where recorded, its family
    and model numbers ("AMD EPYC (family 26 model 2)"): VMs report one model name, "AMD EPYC",
    for whole generations, and a run on one would replace another's entry."""
    model = str(machine.get("cpu_model", machine.get("cpu", "?")))
    numbers = str(machine.get("cpu_detail") or "").split(",")[0].strip()
    return f"{model} ({numbers})" if numbers.startswith("family") else model


def load_entries(path: Path) -> dict[str, dict[str, Any]]:
    """results.json as ``{entry_key: entry}``; a file of the old one-entry layout (before
    the model was recorded: it came from the AMD EPYC machine) becomes that model's entry."""
    if not path.exists():
        return {}
    data: dict[str, Any] = json.loads(path.read_text())
    if "date" in data and "machine" in data:
        data["machine"].setdefault("cpu_model", OLD_MODEL)
        data["machine"].setdefault(
            "note", "(That run recorded no CPU model; it ran on the AMD EPYC development VM.)"
        )
        return {OLD_MODEL: data}
    return {entry_key(entry["machine"]): entry for entry in data.values()}


OLD_MODEL = "AMD EPYC"


def write_doc(text: str, path: Path) -> None:
    begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
    doc = path.read_text() if path.exists() else f"# Performance\n\n{begin}\n{end}\n"
    if begin not in doc or end not in doc:
        doc = doc.rstrip() + f"\n\n## Measured\n\n{begin}\n{end}\n"
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{tail}")


PARTS = ("swarm", "numpy", "naive", "batched", "vmas", "robot", "bandwidth", "memory", "firststep",
         "profile")


def _numbers(text: str) -> list[int]:
    return [int(float(v)) for v in text.split(",") if v.strip()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    ap.add_argument("--repeats", type=int, default=None, help="repeats per measurement")
    ap.add_argument(
        "--sizes",
        type=_numbers,
        default=None,
        help="one-swarm sizes, e.g. 1e4,1e5,1e6 (default 1e2 ... 1e6)",
    )
    ap.add_argument(
        "--batches",
        type=_numbers,
        default=None,
        help="numbers of 10-robot swarms, e.g. 1e4 (default 1e2 ... 1e5)",
    )
    ap.add_argument("--dtypes", default="float64,float32", help="float64,float32")
    ap.add_argument(
        "--only",
        default=",".join(PARTS),
        help=f"comma-separated parts to run, of {','.join(PARTS)} (default all)",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results.json")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "performance.md")
    ap.add_argument("--no-doc", action="store_true", help="do not touch docs/performance.md")
    args = ap.parse_args(argv)
    quick = args.quick
    repeats = args.repeats or (3 if quick else 7)
    parts = {p.strip() for p in args.only.split(",") if p.strip()}
    unknown = parts - set(PARTS)
    if unknown:
        ap.error(f"unknown parts {sorted(unknown)}; choose from {', '.join(PARTS)}")
    dtypes = [np.dtype(d.strip()) for d in args.dtypes.split(",") if d.strip()]
    prepare_threads()
    sizes = args.sizes or ([100, 1000, 10_000, 100_000] + ([] if quick else [1_000_000]))
    batches = args.batches or ([100, 1000, 10_000] + ([] if quick else [100_000]))
    model = cpu_model()
    res: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "quick": quick,
        "repeats": repeats,
        "command": "python benchmarks/bench.py"
        + (
            " " + " ".join(argv if argv is not None else sys.argv[1:])
            if (argv if argv is not None else sys.argv[1:])
            else ""
        ),
    }

    def say(msg: str) -> None:
        print(msg, flush=True)

    detail = cpu_detail()
    say(f"CPU: {model} ({detail}; {os.cpu_count()} cores)")
    res["machine"] = {
        "cpus": os.cpu_count(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_model": model,
        "cpu_detail": detail,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "threading_layer": "?",
        "threads": numba.get_num_threads(),
        "python": platform.python_version(),
        "load_start": _load(),
    }
    if "swarm" in parts and "numpy" in parts:
        say("one swarm, float64, side by side with NumPy + cKDTree ...")
        res["side_by_side"] = []
        for n in sizes:
            r = bench_side_by_side(n, max(1, repeats // (3 if n >= 1e6 else 1)))
            res["side_by_side"].append(r)
            say(
                f"  N={n:>8} NumPy {fmt(r['numpy_agent_steps_per_s'])} /s, compiled "
                f"{fmt(r['compiled_agent_steps_per_s'])} /s: {r['ratio']:.1f}x"
            )
    if "swarm" in parts:
        say("one swarm ...")
        res["one_swarm"] = []
        # (measured alone, every dtype: the side-by-side figures alternate with the NumPy
        # step, whose memory traffic slows the compiled one, and take fewer repeats at 1e6)
        for dtype in dtypes:
            for n in sizes:
                r = bench_fast(n, dtype, repeats)
                res["one_swarm"].append(r)
                say(f"  N={n:>8} {r['dtype']} {r['path']:5s} {fmt(r['agent_steps_per_s'])} /s")
    if "numpy" in parts:
        res["numpy_ckdtree"] = [
            {
                "n": r["n"],
                "s_per_step": r["numpy_s_per_step"],
                "agent_steps_per_s": r["numpy_agent_steps_per_s"],
            }
            for r in res.get("side_by_side", [])
        ]
        if not res["numpy_ckdtree"]:
            say("NumPy + cKDTree reference ...")
            for n in sizes:
                r = bench_numpy(n, max(1, repeats // (3 if n >= 1e6 else 1)))
                res["numpy_ckdtree"].append(r)
                say(f"  N={n:>8} {fmt(r['agent_steps_per_s'])} /s")
    res["machine"]["threading_layer"] = _layer()
    if "naive" in parts:
        say("naive Python loop ...")
        res["naive_python"] = [
            bench_naive(n, 1 if n > 100 else repeats) for n in ([100] if quick else [100, 300])
        ]
        say(f"  {fmt(res['naive_python'][-1]['agent_steps_per_s'])} /s")
    if "batched" in parts:
        say("batched ...")
        res["batched"] = []
        for dtype in dtypes:
            for B in batches:
                r = bench_batched(B, dtype, repeats)
                res["batched"].append(r)
                say(f"  B={B:>7} x 10 {r['dtype']} {fmt(r['agent_steps_per_s'])} /s")
    if "vmas" in parts:
        say("VMAS dispersion ...")
        vm: list[dict[str, Any]] | str = []
        for envs in [100, 1000] if quick else [100, 1000, 10_000]:
            r2 = bench_vmas(envs, max(1, repeats // 2))
            if isinstance(r2, str):
                vm = r2
                break
            assert isinstance(vm, list)
            vm.append(r2)
            say(f"  envs={envs} {fmt(r2['agent_steps_per_s'])} /s")
        if isinstance(vm, str):
            say(f"  {vm}")
        res["vmas_dispersion"] = vm
    if "robot" in parts:
        say("robot call ...")
        res["robot_call"] = bench_robot_call(repeats)
        say(f"  {res['robot_call']['fast_us']:.2f} us")
    if "bandwidth" in parts:
        say("memory bandwidth ...")
        res["bandwidth"] = bench_bandwidth(repeats, n=(1 << 23) if quick else (1 << 25))
        bw = res["bandwidth"]["triad_bytes_per_s"]
        cp = res["bandwidth"]["numpy_copy_bytes_per_s"]
        res["roof"] = {
            d.name: {
                "bytes_per_agent_step": bytes_per_agent_step(d),
                "agent_steps_per_s": bw / bytes_per_agent_step(d),
                "copy_agent_steps_per_s": cp / bytes_per_agent_step(d),
            }
            for d in dtypes
        }
        say(f"  triad {bw / 1e9:.1f} GB/s, NumPy copy {cp / 1e9:.1f} GB/s")
        for name, roof in res["roof"].items():
            say(
                f"  {name}: ~{roof['bytes_per_agent_step']:.0f} bytes/agent-step -> roof "
                f"{fmt(roof['agent_steps_per_s'])} (triad), "
                f"{fmt(roof['copy_agent_steps_per_s'])} (copy) agent-steps/s"
            )
    if "memory" in parts:
        say("peak memory ...")
        n_mem = 100_000 if quick else 1_000_000
        res["memory"] = [bench_memory(n_mem, d) for d in dtypes]
    if "profile" in parts:
        n_prof = max(sizes)
        say(f"profile of a float64 step of {n_prof} robots, by kernel ...")
        res["profile"] = [bench_profile(n_prof, par, repeats) for par in (False, True)]
        for r in res["profile"]:
            say(f"  {r['threads']} thread(s): {r['ns_per_robot']['total']:.1f} ns per robot")
    if "firststep" in parts:
        n_first = 100_000 if quick else 1_000_000
        say(f"first step of {n_first} robots, fresh process, empty then warm Numba cache ...")
        res["first_step"] = bench_first_step(n_first)
        fst = res["first_step"]
        if isinstance(fst, str):
            say(f"  {fst}")
        else:
            say(
                f"  cold {fst['cold']['to_first_step_s']:.1f} s, "
                f"warm {fst['warm']['to_first_step_s']:.1f} s"
            )
    res["machine"]["load_end"] = _load()
    entries = load_entries(args.out)
    entries[entry_key(res["machine"])] = res
    text = report(entries)
    print()
    print(table(res))
    args.out.write_text(json.dumps(entries, indent=2) + "\n")
    if not args.no_doc:
        write_doc(text, args.doc)
    return 0


def _layer() -> str:
    try:
        return str(numba.threading_layer())
    except ValueError:  # no parallel kernel has run yet
        return "none started"


if __name__ == "__main__":
    raise SystemExit(main())
