"""Layer 1: compiled (Numba) kernels for large swarms, many swarms, and one robot's call.

Pure compute over packed arrays: nothing of swarmband above ``fields`` is imported. A
formation, a vehicle's parameters and a fleet are read through small protocols
(:class:`FormationLike`, :class:`VehicleLike`, :class:`FleetLike`), which
``swarmband.formations.Formation``, the ``swarmband.dynamics`` params classes and
``Fleet`` satisfy.

The same mathematics as ``swarmband.fields`` + ``swarmband.control`` + ``swarmband.dynamics``
(float64: equal to 1e-9 relative; float32: see docs/performance.md), fused into one compiled
pass per step:

- :class:`FastSwarm`: one swarm, all pairs up to :data:`DENSE_LIMIT` robots and a uniform-grid
  cell list above (robots kept sorted by cell), holonomic or unicycle robots;
- :class:`BatchedSwarms` / :func:`step_batched`: B independent swarms of n robots, each with
  its own formation, parallel over swarms;
- :func:`robot_velocity_fast`: one robot's controller call (about a microsecond);
- :func:`repulsion`: the repulsion term alone (the robots among themselves), and
  :func:`table_repulsion`: the same where each robot has its own picture of the others (what
  it last heard over lossy, latent links);
- :func:`spacing_correction`: the even-spacing controller's window offsets over the
  sensing pairs (:mod:`swarmband.fields.even`);
- :class:`EngineWorkspace`: the swarm the engine's compiled backend keeps from step to step;
  :func:`integrate`: the vehicle models alone; :func:`field`: ``control.swarm_velocity``.

Formations are passed as packed float arrays (:func:`pack_formation`, :func:`pack_formations`,
:func:`pack_field_params`).
"""

from swarmband.fields.neighbours import DENSE_LIMIT
from swarmband.kernels._dense import table_repulsion, table_repulsion_serial
from swarmband.kernels._pack import (
    N_PARAMS,
    FormationLike,
    VehicleLike,
    pack_field_params,
    pack_formation,
    pack_formations,
    pack_vehicle,
)
from swarmband.kernels._threads import PARALLEL_MIN
from swarmband.kernels.batch import BatchedSwarms, step_batched
from swarmband.kernels.robot import pack_robot, robot_kernel, robot_kernel_ids, robot_velocity_fast
from swarmband.kernels.spacing import spacing_correction
from swarmband.kernels.swarm import (
    EngineWorkspace,
    FastSwarm,
    FleetLike,
    choose_search,
    fast_path_supported,
    field,
    integrate,
    repulsion,
)

__all__ = [
    "DENSE_LIMIT",
    "N_PARAMS",
    "PARALLEL_MIN",
    "BatchedSwarms",
    "EngineWorkspace",
    "FastSwarm",
    "FleetLike",
    "FormationLike",
    "VehicleLike",
    "choose_search",
    "fast_path_supported",
    "field",
    "integrate",
    "pack_field_params",
    "pack_formation",
    "pack_formations",
    "pack_robot",
    "pack_vehicle",
    "repulsion",
    "robot_kernel",
    "robot_kernel_ids",
    "robot_velocity_fast",
    "spacing_correction",
    "step_batched",
    "table_repulsion",
    "table_repulsion_serial",
]
