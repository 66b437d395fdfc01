"""Layer 2: the controller of one robot and of a whole swarm, and neighbour sensing."""

from swarmband.control.controller import Flow, flow_sign, robot_velocity, swarm_velocity
from swarmband.control.sensing import sense, within

__all__ = ["Flow", "flow_sign", "robot_velocity", "sense", "swarm_velocity", "within"]
