"""Layer 3: the synchronous engine and its step backends, centre paths, events, communication
and the convoy.

Its names load on first use (PEP 562), so that a module of one part (the comms model, the
convoy) is imported without the step backends and the GPX reader (SciPy, pyproj).
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from swarmband.sim.backends import (
        CompiledStep,
        Heard,
        NumpyStep,
        ResidentStep,
        Snapshot,
        StepBackend,
        desired_velocities,
    )
    from swarmband.sim.centers import CenterPath, fixed, track, waypoints
    from swarmband.sim.comms import CommsModel, Network
    from swarmband.sim.convoy import Convoy, enclosing_ellipse
    from swarmband.sim.engine import Engine, LeaderFollower, RunSpec, Swarm, simulate
    from swarmband.sim.events import FormationPlan, Membership, ParameterChange
    from swarmband.sim.gpx import GPXError, LocalFrame, gpx_path
    from swarmband.sim.obstacles import Obstacles
    from swarmband.sim.spacing import EvenSpacing
    from swarmband.sim.targets import Targets
    from swarmband.sim.trajectory import FORMATION_COLUMNS, Trajectory

_HOMES = {
    "CompiledStep": "swarmband.sim.backends",
    "Heard": "swarmband.sim.backends",
    "NumpyStep": "swarmband.sim.backends",
    "ResidentStep": "swarmband.sim.backends",
    "Snapshot": "swarmband.sim.backends",
    "StepBackend": "swarmband.sim.backends",
    "desired_velocities": "swarmband.sim.backends",
    "CenterPath": "swarmband.sim.centers",
    "fixed": "swarmband.sim.centers",
    "track": "swarmband.sim.centers",
    "waypoints": "swarmband.sim.centers",
    "CommsModel": "swarmband.sim.comms",
    "Network": "swarmband.sim.comms",
    "Convoy": "swarmband.sim.convoy",
    "enclosing_ellipse": "swarmband.sim.convoy",
    "Engine": "swarmband.sim.engine",
    "LeaderFollower": "swarmband.sim.engine",
    "RunSpec": "swarmband.sim.engine",
    "Swarm": "swarmband.sim.engine",
    "simulate": "swarmband.sim.engine",
    "FormationPlan": "swarmband.sim.events",
    "Membership": "swarmband.sim.events",
    "ParameterChange": "swarmband.sim.events",
    "GPXError": "swarmband.sim.gpx",
    "LocalFrame": "swarmband.sim.gpx",
    "gpx_path": "swarmband.sim.gpx",
    "Obstacles": "swarmband.sim.obstacles",
    "EvenSpacing": "swarmband.sim.spacing",
    "Targets": "swarmband.sim.targets",
    "FORMATION_COLUMNS": "swarmband.sim.trajectory",
    "Trajectory": "swarmband.sim.trajectory",
}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_HOMES[name]), name)


__all__ = [
    "FORMATION_COLUMNS",
    "CenterPath",
    "CommsModel",
    "CompiledStep",
    "Convoy",
    "Engine",
    "EvenSpacing",
    "FormationPlan",
    "GPXError",
    "Heard",
    "LeaderFollower",
    "LocalFrame",
    "Membership",
    "Network",
    "NumpyStep",
    "Obstacles",
    "ParameterChange",
    "ResidentStep",
    "RunSpec",
    "Snapshot",
    "StepBackend",
    "Swarm",
    "Targets",
    "Trajectory",
    "desired_velocities",
    "enclosing_ellipse",
    "fixed",
    "gpx_path",
    "simulate",
    "track",
    "waypoints",
]
