"""Layer 3: the synchronous engine and its step backends, centre paths, events, communication
and the convoy."""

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
