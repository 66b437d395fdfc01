"""Learning environments over swarmband's scenarios (the ``rl`` extra: PettingZoo and
Gymnasium).

- :func:`parallel_env`: a PettingZoo ``ParallelEnv``, each robot an agent whose action is a
  residual velocity added to the scenario's own controller (zero actions: the scenario's run);
- ``gymnasium.make("swarmband/Formation-v0", scenario=...)``: one swarm as a single agent
  (:class:`~swarmband.envs.single.FormationEnv`);
- :func:`vector_env`: a Gymnasium ``VectorEnv`` of many swarms stepped together on the compiled
  batched kernels (the even mode and its contact guard included);
- :mod:`swarmband.envs.layout`: the observation and the reward terms, documented.

docs/learning.md shows the layout and a training loop.
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
except ImportError as err:  # pragma: no cover - the extra is missing
    raise ImportError(
        f"swarmband.envs needs the rl extra ({err.name} is missing): "
        'pip install -e ".[rl]"'
    ) from None

from swarmband.envs.layout import NEIGHBOURS, Weights, obs_dim
from swarmband.envs.parallel import FormationParallelEnv, parallel_env
from swarmband.envs.single import ENV_ID, FormationEnv, register
from swarmband.envs.vector import FormationVectorEnv, vector_env

register()

__all__ = [
    "ENV_ID",
    "NEIGHBOURS",
    "FormationEnv",
    "FormationParallelEnv",
    "FormationVectorEnv",
    "Weights",
    "obs_dim",
    "parallel_env",
    "vector_env",
]
