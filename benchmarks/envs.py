"""The learning environments' speed against VMAS, side by side on this machine.

``python benchmarks/envs.py [--envs 1024] [--robots 12] [--repeats 5]`` measures, in
agent-steps per second (swarms x robots x steps / s):

- ``vector_env("even-circle", num_envs=B)`` with ``swarm.n_robots = N`` (unicycles in the even
  mode with the contact guard), zero actions, at the steady state (the steps' targets laid
  out beforehand: once per step index for all the swarms, in the first episode): the whole
  ``step`` (kernel, observations, rewards), the compiled batched kernel's step alone and the
  observations alone;
- ``parallel_env`` (the NumPy reference, one swarm) on the same scenario;
- VMAS's ``dispersion`` with B environments of N agents on torch/CPU, random actions (if
  ``vmas`` is installed: ``pip install -e ".[bench]"``).

It prints a Markdown table with the CPU and Numba's threading layer named and writes
``benchmarks/envs-results.json``. (``NUMBA_THREADING_LAYER=omp`` measures the OpenMP layer
instead of the kernels' default ``workqueue``: see docs/learning.md.)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent


def cpu_name() -> str:
    """The CPU's model name and family/model numbers from /proc/cpuinfo."""
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        return platform.processor() or "unknown"
    return (f"{info.get('model name', '?')} (family {info.get('cpu family', '?')}, model "
            f"{info.get('model', '?')}), {os.cpu_count()} cores")  # fmt: skip


def per_step(fn: Callable[[], Any], repeats: int, steps: int) -> float:
    """The best of ``repeats`` timings of ``steps`` calls, seconds per call."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, (time.perf_counter() - t) / steps)
    return best


def bench_vector(B: int, n: int, repeats: int) -> dict[str, float]:
    from swarmband.envs import vector_env

    env = vector_env("even-circle", num_envs=B, overrides={"swarm.n_robots": n})
    env.reset(seed=0)
    a = np.zeros((B, n, 2))
    # The steps' targets are laid out once per step index for all the swarms (doubling
    # ahead: the first episode pays it, every later one reuses it); timed on its own, and
    # laid out past what the timings step through, so that they measure the steady state.
    t = time.perf_counter()
    steps = env.run.lay_out(200)
    layout = (time.perf_counter() - t) / max(steps, 1)
    whole = per_step(lambda: env.step(a), repeats, 10)
    kernel = per_step(lambda: env.run.step(a), repeats, 10)
    observe = per_step(lambda: env.run.observe(env.neighbours), repeats, 10)
    return {"env_step_s": whole, "env_agent_steps_per_s": B * n / whole,
            "kernel_step_s": kernel, "kernel_agent_steps_per_s": B * n / kernel,
            "observe_s": observe, "layout_s_per_step_index": layout}  # fmt: skip


def bench_parallel(n: int, repeats: int) -> dict[str, float]:
    from swarmband.envs import parallel_env

    env = parallel_env("even-circle", overrides={"swarm.n_robots": n})
    env.reset(seed=0)
    zero = {a: np.zeros(2) for a in env.possible_agents}
    t = per_step(lambda: env.step(zero), repeats, 20)
    return {"step_s": t, "agent_steps_per_s": n / t}


def bench_vmas(B: int, n: int, repeats: int) -> dict[str, Any] | str:
    try:
        import torch
        import vmas
    except ImportError as e:
        return f"skipped: {e.name} is not installed (pip install -e '.[bench]')"
    torch.set_num_threads(max(1, os.cpu_count() or 1))
    env = vmas.make_env(scenario="dispersion", num_envs=B, device="cpu",
                        continuous_actions=True, seed=0, n_agents=n)  # fmt: skip
    env.reset()
    actions = [env.get_random_action(agent) for agent in env.agents]
    t = per_step(lambda: env.step(actions), repeats, 10)
    return {"step_s": t, "agent_steps_per_s": B * n / t, "vmas": vmas.__version__,
            "torch": torch.__version__}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--robots", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    B, n, r = args.envs, args.robots, args.repeats
    res: dict[str, Any] = {"cpu": cpu_name(), "envs": B, "robots": n}
    res["vector_env"] = bench_vector(B, n, r)
    res["parallel_env"] = bench_parallel(n, r)
    res["vmas_dispersion"] = bench_vmas(B, n, r)
    import numba

    res["numba_threading_layer"] = numba.threading_layer()
    (HERE / "envs-results.json").write_text(json.dumps(res, indent=2) + "\n")
    vm = res["vmas_dispersion"]
    peer = vm["agent_steps_per_s"] if isinstance(vm, dict) else None

    def row(name: str, rate: float) -> str:
        ratio = f"{rate / peer:.2f}x" if peer else "-"
        return f"| {name} | {rate:,.0f} | {ratio} |"

    v = res["vector_env"]
    print(f"CPU: {res['cpu']}; {B} swarms x {n} robots (even-circle, unicycles, even mode); "
          f"Numba's {res['numba_threading_layer']} threading layer\n")
    print("| what | agent-steps/s | / VMAS |")
    print("|---|---:|---:|")
    print(row("vector_env step (kernel, observations, rewards)", v["env_agent_steps_per_s"]))
    print(row("batched kernel step alone", v["kernel_agent_steps_per_s"]))
    print(row("observations and reward terms alone", B * n / v["observe_s"]))
    one = res["parallel_env"]["agent_steps_per_s"]
    print(row("parallel_env (NumPy reference, one swarm)", one))
    if peer:
        print(row(f"VMAS dispersion, {B} envs x {n} agents, torch/CPU", peer))
    else:
        print(f"| VMAS dispersion | {vm} | - |")
    print(f"\nThe targets' layout, once per step index for all {B} swarms: "
          f"{1e3 * v['layout_s_per_step_index']:.2f} ms a step index (the first episode's).")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
