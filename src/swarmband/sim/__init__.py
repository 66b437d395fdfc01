"""Layer 3: the synchronous engine, centre paths, events, communication and the convoy."""

from swarmband.sim.centers import CenterPath, fixed, track, waypoints
from swarmband.sim.comms import CommsModel, Network
from swarmband.sim.convoy import Convoy, enclosing_ellipse
from swarmband.sim.engine import (
    Engine,
    LeaderFollower,
    RunSpec,
    Swarm,
    desired_velocities,
    simulate,
)
from swarmband.sim.events import FormationPlan, Membership, ParameterChange
from swarmband.sim.gpx import GPXError, LocalFrame, gpx_path
from swarmband.sim.trajectory import FORMATION_COLUMNS, Trajectory

__all__ = [
    "FORMATION_COLUMNS",
    "CenterPath",
    "CommsModel",
    "Convoy",
    "Engine",
    "FormationPlan",
    "GPXError",
    "LeaderFollower",
    "LocalFrame",
    "Membership",
    "Network",
    "ParameterChange",
    "RunSpec",
    "Swarm",
    "Trajectory",
    "desired_velocities",
    "enclosing_ellipse",
    "fixed",
    "gpx_path",
    "simulate",
    "track",
    "waypoints",
]
