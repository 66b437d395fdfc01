"""One swarm as a single Gymnasium agent: ``gymnasium.make("swarmband/Formation-v0",
scenario=...)`` (registered by ``import swarmband.envs``)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt

from swarmband.envs.layout import obs_dim
from swarmband.envs.parallel import OBS_BOUND, FormationParallelEnv

ENV_ID = "swarmband/Formation-v0"


class FormationEnv(gymnasium.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """The whole swarm as one agent: observations ``[N, obs_dim]`` (every robot's, as in
    :func:`~swarmband.envs.parallel_env`), actions ``[N, 2]`` residual velocities (m/s), the
    reward the mean of the robots' rewards over those still running; terminated when every
    robot has failed, truncated at ``max_steps`` (default: the scenario's duration). Rows of
    robots that failed hold their last observation."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (Gymnasium's)

    def __init__(self, scenario: str = "tuned-circle", **options: Any) -> None:
        """``options``: the keywords of :func:`~swarmband.envs.parallel_env`."""
        self.swarm = FormationParallelEnv(scenario, **options)
        render_mode = self.swarm.render_mode
        neighbours = self.swarm.neighbours
        self.render_mode = render_mode
        n = len(self.swarm.possible_agents)
        top = self.swarm.max_speed
        self.observation_space = gymnasium.spaces.Box(
            -OBS_BOUND, OBS_BOUND, (n, obs_dim(neighbours)), dtype=np.float32
        )
        self.action_space = gymnasium.spaces.Box(-top, top, (n, 2), dtype=np.float32)
        self._last = np.zeros((n, obs_dim(neighbours)), dtype=np.float32)

    def _stack(self, obs: dict[str, Any]) -> npt.NDArray[np.float32]:
        for agent, o in obs.items():
            self._last[self.swarm.possible_agents.index(agent)] = o
        return self._last.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start where :func:`swarmband.simulate` starts with ``seed``: ``(obs [N, obs_dim],
        {"agents": each robot's info})``."""
        super().reset(seed=seed)
        obs, infos = self.swarm.reset(seed=seed, options=options)
        self._last[:] = 0.0
        return self._stack(obs), {"agents": infos}

    def step(
        self, action: Any
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One step with the residual velocities ``action`` ``[N, 2]`` (m/s): ``(obs, reward,
        terminated, truncated, {"agents": each running robot's info})``."""
        a = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        live = list(self.swarm.agents)
        acts = {agent: a[self.swarm.possible_agents.index(agent)] for agent in live}
        obs, rew, term, trunc, infos = self.swarm.step(acts)
        reward = float(np.mean([rew[x] for x in live])) if live else 0.0
        terminated = bool(live) and all(term[x] for x in live)
        truncated = any(trunc[x] for x in live) and not terminated
        return self._stack(obs), reward, terminated, truncated, {"agents": infos}

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The swarm's picture (``render_mode = "rgb_array"``), else None."""
        return self.swarm.render()

    def close(self) -> None:
        """Let the run go."""
        self.swarm.close()


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (once): ``gymnasium.make`` gives one swarm,
    ``gymnasium.make_vec(ENV_ID, num_envs=B, vectorization_mode="vector_entry_point",
    scenario=...)`` the compiled :class:`~swarmband.envs.vector.FormationVectorEnv`."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID, entry_point="swarmband.envs.single:FormationEnv",
            vector_entry_point="swarmband.envs.vector:FormationVectorEnv",
        )  # fmt: skip
