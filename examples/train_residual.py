"""Train a residual policy on a small swarm with Stable-Baselines3's PPO, and draw its
learning curve (docs/learning.md).

    .venv/bin/pip install -e ".[rl]" "stable-baselines3>=2.3"
    .venv/bin/python examples/train_residual.py --steps 100000 --out docs/figures/learning-curve.png

The swarm: tuned-circle with 4 holonomic robots, 10 s episodes (200 steps) from random
starts; the agent is the whole swarm (``swarmband/Formation-v0``), its action the residual
velocities added to the paper's controller. The curve is the mean episode return over the
training; the baseline is the controller alone (zero actions) on the same seeds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium
import numpy as np

import swarmband.envs  # noqa: F401 (registers swarmband/Formation-v0)

OVERRIDES = {"swarm.n_robots": 4, "sim.duration": 10.0, "formation.dR_avoid": 6.0}


def make() -> gymnasium.Env:
    env = gymnasium.make("swarmband/Formation-v0", scenario="tuned-circle", overrides=OVERRIDES)
    return gymnasium.wrappers.FlattenObservation(env)


def episode_return(env: gymnasium.Env, act, seed: int) -> float:
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(act(obs))
        total += float(r)
        done = term or trunc
    return total


def main() -> None:
    from matplotlib.figure import Figure
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--out", type=Path, default=Path("learning-curve.png"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    env = Monitor(make())
    # A small exploration noise (std e^-1.5 = 0.22 m/s): the policy starts as the controller
    # (SB3 initialises the action's mean near 0) and explores around it.
    model = PPO("MlpPolicy", env, n_steps=1000, batch_size=200, learning_rate=3e-4,
                policy_kwargs={"log_std_init": -1.5}, seed=args.seed, verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    took = time.perf_counter() - t0
    returns = np.asarray(env.get_episode_rewards())

    test = make()
    seeds = range(1000, 1020)  # starts the training never saw
    zero = [episode_return(test, lambda o: np.zeros(test.action_space.shape), s) for s in seeds]
    policy = [episode_return(test, lambda o: model.predict(o, deterministic=True)[0], s)
              for s in seeds]
    print(f"trained {args.steps} steps in {took:.0f} s ({len(returns)} episodes)")
    print(f"first 10 episodes: {returns[:10].mean():.1f}; last 10: {returns[-10:].mean():.1f}")
    print(f"held-out seeds 1000-1019: controller alone {np.mean(zero):.1f} "
          f"+- {np.std(zero):.1f}; with the trained residual {np.mean(policy):.1f} "
          f"+- {np.std(policy):.1f}")

    fig = Figure(figsize=(6.0, 3.6))
    ax = fig.add_subplot()
    ep = np.arange(1, returns.size + 1)
    w = max(1, returns.size // 20)
    smooth = np.convolve(returns, np.ones(w) / w, mode="valid")
    ax.plot(ep, returns, color="0.75", lw=0.8, label="episode return")
    ax.plot(ep[w - 1:], smooth, color="tab:blue", label=f"mean of {w}")
    ax.axhline(np.mean(zero), color="tab:red", ls="--", label="controller alone (held out)")
    ax.axhline(np.mean(policy), color="tab:green", ls=":", label="trained residual (held out)")
    ax.set_xlabel("episode (200 steps each)")
    ax.set_ylabel("return")
    ax.set_title("PPO residual on tuned-circle, 4 robots", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
