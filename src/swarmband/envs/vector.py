"""A Gymnasium ``VectorEnv`` of num_envs swarms of one scenario on the compiled batched
kernels (:class:`~swarmband.envs.batched.BatchedSteps`).

Each sub-environment is one swarm, a single agent: observations ``[num_envs, N, obs_dim]``
(every robot's, :mod:`swarmband.envs.layout`), actions ``[num_envs, N, 2]`` residual
velocities (m/s, added to the scenario's controller command), rewards ``[num_envs]`` the mean
of the robots' (each robot's in ``infos["robot_rewards"]`` ``[num_envs, N]``). Truncated at
``max_steps``; the batched kernels take only runs where no robot fails, so nothing
terminates. Gymnasium 1.x's next-step autoreset: the step after an episode's end resets that
swarm (its action ignored, reward 0) with a seed drawn from the environment's generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from swarmband.envs.batched import BatchedSteps, check_envs
from swarmband.envs.layout import NEIGHBOURS, Weights, obs_dim, observe, rewards, score
from swarmband.envs.parallel import OBS_BOUND
from swarmband.errors import InvalidInput
from swarmband.kernels._pack import CX, CY, HEADING
from swarmband.workflow import Overrides, prepare

Array = npt.NDArray[np.float64]


class FormationVectorEnv(gymnasium.vector.VectorEnv):
    """num_envs swarms of a scenario stepped together (see :func:`vector_env`)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self,
        scenario: str = "tuned-circle",
        *,
        num_envs: int = 1,
        overrides: Overrides = None,
        max_steps: int | None = None,
        neighbours: int = NEIGHBOURS,
        weights: Weights | None = None,
    ) -> None:
        B = check_envs(num_envs)
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise InvalidInput(f"max_steps = {max_steps!r} is not allowed: an integer >= 1")
        if not isinstance(neighbours, int) or not 0 <= neighbours <= 64:
            raise InvalidInput(f"neighbours = {neighbours!r} is not allowed: 0..64")
        self.scenario, self.overrides = scenario, overrides
        spec = prepare(scenario, overrides).spec
        self.run = BatchedSteps(spec, B)
        self.num_envs, self.n = B, spec.swarm.n
        self.neighbours, self.weights = neighbours, weights or Weights()
        self.max_steps = spec.steps if max_steps is None else min(max_steps, spec.steps)
        top = float(np.max(np.asarray(spec.swarm.fleet.max_speed, dtype=np.float64)))
        self.max_speed = top
        self.single_observation_space = gymnasium.spaces.Box(
            -OBS_BOUND, OBS_BOUND, (self.n, obs_dim(neighbours)), dtype=np.float32
        )
        self.single_action_space = gymnasium.spaces.Box(-top, top, (self.n, 2), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, B)
        self.action_space = batch_space(self.single_action_space, B)
        self._seeds = [np.random.default_rng(spec.seed + b) for b in range(B)]
        self._done = np.zeros(B, dtype=bool)
        self._radius = np.asarray(spec.swarm.vehicle_radius, dtype=np.float64)

    # -- the episodes -----------------------------------------------------------------

    def _start(self, b: int, seed: int) -> None:
        """Swarm b where :func:`swarmband.simulate` starts with ``seed``."""
        sw = prepare(self.scenario, self.overrides, seed).spec.swarm
        state = np.zeros((self.n, 4))
        state[:, :2] = sw.init_pos
        state[:, 2] = sw.init_heading
        self.run.start(b, state)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Every swarm from its start: swarm b where ``swarmband.simulate(scenario,
        seed=seed + b)`` starts (a list: one seed each); None: seeds drawn from each swarm's
        generator (a new start every episode)."""
        B = self.num_envs
        if isinstance(seed, list | tuple):
            if len(seed) != B:
                raise InvalidInput(f"seed: {len(seed)} seeds for num_envs = {B}")
            seeds = [int(s) for s in seed]
        elif seed is not None:
            seeds = [int(seed) + b for b in range(B)]
        else:
            seeds = [int(g.integers(2**31)) for g in self._seeds]
        if seed is not None:
            self._seeds = [np.random.default_rng(s) for s in seeds]
        for b, s in enumerate(seeds):
            self._start(b, s)
        self._done[:] = False
        return self.run.observe(self.neighbours)[0], {}

    def step(self, actions: Any) -> tuple[Any, ...]:
        """One step of every swarm with the residual velocities ``actions`` ``[num_envs, N,
        2]`` (m/s, clipped to +-max_speed): ``(obs, rewards, terminations, truncations,
        infos)``; a swarm whose episode ended the step before is reset instead."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, self.n, 2) or not np.all(np.isfinite(a)):
            raise InvalidInput(
                f"actions: must be finite m/s of shape ({self.num_envs}, {self.n}, 2), got "
                f"{a.shape}"
            )
        again = np.flatnonzero(self._done)
        act = np.clip(a, -self.max_speed, self.max_speed)
        if again.size:
            self.run.step(act)
            for b in again:
                self._start(int(b), int(self._seeds[b].integers(2**31)))
            obs, terms = self.run.observe(self.neighbours)
        else:  # (observed in the step's own pass of the kernels)
            obs, terms = self.run.step_observed(act, self.neighbours)
        robot = rewards(dict(zip(("band", "gap", "contact"), terms, strict=True)), self.weights)
        robot[again] = 0.0
        trunc = self.run.k >= self.max_steps
        trunc[again] = False
        self._done = trunc.copy()
        infos = {"robot_rewards": robot, "t": self.run.k * self.run.spec.dt,
                 "position": np.stack([self.run.cols[0].T, self.run.cols[1].T], axis=-1)}
        return obs, robot.mean(axis=1), np.zeros(self.num_envs, dtype=bool), trunc, infos

    # -- the reference's view ---------------------------------------------------------

    def reference_view(self) -> tuple[npt.NDArray[np.float32], dict[str, Array]]:
        """The observations ``[B, n, obs_dim]`` and reward terms ``[B, n]`` of the current
        step by the NumPy layout (:func:`~swarmband.envs.layout.observe`,
        :func:`~swarmband.envs.layout.score`): what :meth:`step` returns compiled."""
        state = self.run.state
        B, n = self.num_envs, self.n
        pk, _, _ = self.run.packed()
        center = np.broadcast_to(np.stack([pk[CX], pk[CY]], axis=-1)[:, None, :], (B, n, 2))
        heading = np.broadcast_to(pk[HEADING][:, None], (B, n))
        shape = np.broadcast_to(self.run.shapes()[:, None, :], (B, n, 5))
        p = state[..., :2]
        off = p[:, None, :, :] - p[:, :, None, :]  # [B, i, j, 2]: where i senses j
        d = np.hypot(off[..., 0], off[..., 1])
        seen = (d <= self.run.spec.swarm.sensing_radius) & ~np.eye(n, dtype=bool)
        obs = observe(p, state[..., 2], state[..., 3], center, heading, shape, off, seen,
                      self.neighbours)  # fmt: skip
        terms = score(p, center, heading, shape[..., :4], off, seen, self._radius,
                      np.ones((B, n), dtype=bool))  # fmt: skip
        return np.clip(obs, -OBS_BOUND, OBS_BOUND), terms


def vector_env(scenario: str, *, num_envs: int, **options: Any) -> FormationVectorEnv:
    """A Gymnasium ``VectorEnv`` of ``num_envs`` swarms of a scenario on the compiled
    batched kernels (observations ``[num_envs, N, obs_dim]``, actions ``[num_envs, N, 2]``
    residual velocities in m/s, next-step autoreset).

    Args:
        scenario: a built-in name or a TOML file.
        num_envs: how many swarms, >= 1.
        options: ``overrides`` (as :func:`swarmband.simulate`), ``max_steps``, ``neighbours``
            (K), ``weights``.

    Raises:
        InvalidInput (a ValueError): a bad scenario, override or option, or a run the batched
            kernels cannot take (robots that join or fail, lossy links, GPS noise, a convoy,
            obstacles, several surfaces, a leader-follower line, (25)'s printed reading, a
            fleet other than one holonomic, unicycle or Ackermann model): the message says
            which, and :func:`~swarmband.envs.parallel_env` runs it.
    """
    return FormationVectorEnv(scenario, num_envs=num_envs, **options)
