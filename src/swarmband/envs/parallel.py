"""A PettingZoo ``ParallelEnv`` over any scenario: each robot an agent whose action is a
residual velocity added to the scenario's own controller.

One step of the environment is one step of the engine (:class:`~swarmband.sim.Engine`) on the
NumPy reference backend, phase by phase: the controller's field vectors (the command phase),
plus each agent's action over the vehicle gain (a velocity in m/s, as the centre's feedforward
is added, Section VI-C), then the vehicle models (the vehicle phase). Zero actions are the
scenario's own run: the positions equal :func:`swarmband.simulate`'s step for step.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
import numpy.typing as npt
from pettingzoo import ParallelEnv

from swarmband.envs.layout import (
    NEIGHBOURS,
    Weights,
    obs_dim,
    observations,
    reward_terms,
    rewards,
)
from swarmband.errors import InvalidInput
from swarmband.sim import Engine, RunSpec
from swarmband.sim.backends import NumpyStep, Snapshot
from swarmband.workflow import Overrides, prepare

Array = npt.NDArray[np.float64]

#: How far the observations' entries may go (m, m/s): a bound for the spaces, not a limit.
OBS_BOUND = 1e9


class EngineSteps:
    """The engine driven one step at a time, with a residual between its command and vehicle
    phases (the loop of :meth:`~swarmband.sim.Engine.run`, unrolled)."""

    def __init__(self, spec: RunSpec) -> None:
        self.spec = spec
        self.engine = Engine(spec, backend="numpy")
        backend = self.engine.backend()
        assert isinstance(backend, NumpyStep)
        self.backend = backend
        self.gain = np.reshape(np.broadcast_to(spec.swarm.gain, (spec.swarm.n,)), (-1, 1))
        self.k = 0
        self.snap: Snapshot = self._at(0)

    def _at(self, k: int) -> Snapshot:
        snap = self.engine.snapshot(k)
        self.engine.record(snap)  # its logs and Section V-A's test, as the run does
        return snap

    @property
    def state(self) -> Array:
        return self.engine.state

    def step(self, residual: Array) -> None:
        """One step, ``residual`` ``[n, 2]`` m/s added to each active robot's command."""
        snap, eng = self.snap, self.engine
        u = self.backend.commands(snap, eng.state)
        u = u + np.where(snap.active[:, None], residual / self.gain, 0.0)
        eng.state = self.backend.move(eng.state, u, snap)
        self.k += 1
        self.snap = self._at(self.k)


class FormationParallelEnv(ParallelEnv):  # type: ignore[misc]
    """The swarm of a scenario as a PettingZoo parallel environment (see
    :func:`parallel_env`)."""

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"], "name": "swarmband_formation_v0"
    }

    def __init__(
        self,
        scenario: str,
        *,
        overrides: Overrides = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        neighbours: int = NEIGHBOURS,
        weights: Weights | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InvalidInput(f"render_mode = {render_mode!r} is not allowed: None or 'rgb_array'")
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise InvalidInput(f"max_steps = {max_steps!r} is not allowed: an integer >= 1")
        if not isinstance(neighbours, int) or not 0 <= neighbours <= 64:
            raise InvalidInput(f"neighbours = {neighbours!r} is not allowed: 0..64")
        self.scenario, self.overrides = scenario, overrides
        self.render_mode = render_mode
        self.neighbours = neighbours
        self.weights = weights or Weights()
        spec = prepare(scenario, overrides).spec
        # reset(seed=None) draws each episode's seed from this (a new start every episode)
        self._seeds = np.random.default_rng(spec.seed)
        n = spec.swarm.n
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        self.max_steps = spec.steps if max_steps is None else min(max_steps, spec.steps)
        top = float(np.max(np.asarray(spec.swarm.fleet.max_speed, dtype=np.float64)))
        self._obs_space = gymnasium.spaces.Box(-OBS_BOUND, OBS_BOUND, (obs_dim(neighbours),),
                                               dtype=np.float32)  # fmt: skip
        self._act_space = gymnasium.spaces.Box(-top, top, (2,), dtype=np.float32)
        self.max_speed = top
        self._run: EngineSteps | None = None
        self._failed = np.zeros(n, dtype=bool)

    # -- the spaces -------------------------------------------------------------------

    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        """Every agent's: ``obs_dim(neighbours)`` float32 (:mod:`swarmband.envs.layout`)."""
        return self._obs_space

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        """Every agent's: a residual velocity ``[2]`` within +-max_speed m/s."""
        return self._act_space

    # -- the episode ------------------------------------------------------------------

    @property
    def run(self) -> EngineSteps:
        if self._run is None:
            raise InvalidInput("call reset() before step()")
        return self._run

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start where :func:`swarmband.simulate` starts with this seed; None: a seed drawn
        from the environment's generator (seeded by the last seed given, at first by the
        scenario's ``sim.seed``), a new start each episode."""
        if seed is not None:
            self._seeds = np.random.default_rng(int(seed))
            episode = int(seed)
        else:
            episode = int(self._seeds.integers(2**31))
        spec = prepare(self.scenario, self.overrides, episode).spec
        self._run = EngineSteps(spec)
        self._failed = np.zeros(spec.swarm.n, dtype=bool)
        self.agents = list(self.possible_agents)
        obs = self._observations()
        return obs, self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, Any], ...]:
        """One step with each agent's residual velocity (m/s; an agent left out: zero):
        ``(observations, rewards, terminations, truncations, infos)``, by agent."""
        run = self.run
        n = run.spec.swarm.n
        residual = np.zeros((n, 2))
        for agent, a in actions.items():
            i = self._index(agent)
            v = np.asarray(a, dtype=np.float64).reshape(-1)
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise InvalidInput(f"actions[{agent!r}] = {a!r} is not allowed: 2 finite m/s")
            residual[i] = np.clip(v, -self.max_speed, self.max_speed)
        was_active = run.snap.active.copy()
        run.step(residual)
        spec, snap = run.spec, run.snap
        terms = reward_terms(run.state, snap, sensing_radius=spec.swarm.sensing_radius,
                             vehicle_radius=np.asarray(spec.swarm.vehicle_radius))  # fmt: skip
        rew = rewards(terms, self.weights)
        self._failed |= was_active & ~snap.active
        done_time = run.k >= self.max_steps
        obs = self._observations()
        infos = self._infos(terms)
        out_r = {a: float(rew[self._index(a)]) for a in self.agents}
        term = {a: bool(self._failed[self._index(a)]) for a in self.agents}
        trunc = {a: bool(done_time) for a in self.agents}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, out_r, term, trunc, infos

    def _index(self, agent: str) -> int:
        try:
            return self.possible_agents.index(agent)
        except ValueError:
            raise InvalidInput(
                f"agent {agent!r} is not allowed: one of robot_0..robot_"
                f"{len(self.possible_agents) - 1}"
            ) from None

    def _observations(self) -> dict[str, Any]:
        run = self.run
        obs = observations(run.state, run.snap, neighbours=self.neighbours,
                           sensing_radius=run.spec.swarm.sensing_radius)  # fmt: skip
        obs = np.clip(obs, -OBS_BOUND, OBS_BOUND)
        return {a: obs[self._index(a)] for a in self.agents}

    def _infos(self, terms: dict[str, Array] | None = None) -> dict[str, Any]:
        run = self.run
        out: dict[str, Any] = {}
        for a in self.agents:
            i = self._index(a)
            info: dict[str, Any] = {
                "position": run.state[i, :2].copy(), "active": bool(run.snap.active[i]),
                "t": run.k * run.spec.dt,
            }  # fmt: skip
            if terms is not None:
                info["reward_terms"] = {k: float(v[i]) for k, v in terms.items()}
            out[a] = info
        return out

    # -- drawing ----------------------------------------------------------------------

    def render(self) -> npt.NDArray[np.uint8] | None:
        """An ``[H, W, 3]`` picture of the swarm and the R* ellipse (``rgb_array``)."""
        if self.render_mode is None:
            return None
        from swarmband.envs.draw import frame

        run = self.run
        return frame(run.state, run.snap, run.spec.swarm.vehicle_radius)

    def close(self) -> None:
        """Let the run go."""
        self._run = None


def parallel_env(scenario: str, **options: Any) -> FormationParallelEnv:
    """A PettingZoo ``ParallelEnv`` over a scenario (a built-in name or a TOML file).

    Agents ``robot_0`` ... ``robot_<N-1>``; each observes what it knows itself
    (:mod:`swarmband.envs.layout`: its pose in its formation's frame, the formation, its
    ``neighbours`` nearest sensed neighbours with a mask) and acts with a residual velocity,
    a Box of +-max_speed m/s, added to the scenario's controller command before the vehicle
    model (zero actions: the scenario's own run). Rewards are the weighted terms of
    :class:`~swarmband.envs.layout.Weights`. A robot that fails is terminated; every agent is
    truncated after ``max_steps`` steps (default and at most: the scenario's duration).
    ``infos[agent]["position"]`` is its world position after the step.

    Args:
        scenario: a built-in name or a TOML file.
        options: the keywords of :class:`FormationParallelEnv`: ``overrides`` (as
            :func:`swarmband.simulate`), ``max_steps``, ``render_mode`` (None or
            ``"rgb_array"``), ``neighbours`` (K, default 6), ``weights``.

    Raises:
        InvalidInput (a ValueError): a bad scenario or override (as
            :func:`swarmband.simulate`), render mode, ``max_steps`` or ``neighbours``.
    """
    return FormationParallelEnv(scenario, **options)
