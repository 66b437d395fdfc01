"""One builder per scenario section: each takes its section (and what it needs of the others)
by keyword and returns its piece of the engine's RunSpec; :func:`swarmband.scenarios.build`
composes them.

- :mod:`.swarm`: ``[swarm]`` -> the fleet and the robots (:class:`~swarmband.sim.Swarm`).
- :mod:`.formation`: ``[formation]`` -> the :class:`~swarmband.sim.FormationPlan`, with the
  even-spacing controller.
- :mod:`.center`: ``[center]`` -> the centre's path (waypoints, a track, a GPX recording).
- :mod:`.events`: ``[[events]]`` -> who takes part when, and the parameter changes.
- :mod:`.convoy`: ``[convoy]`` -> the convoy (a road or a recorded drive) and its margin.
- :mod:`.obstacles`: ``[[obstacles]]`` -> the round obstacles.
- :mod:`.surfaces`: ``[[surfaces]]`` -> several surfaces summed, (5).
- :mod:`.comms`: ``[comms]`` -> the broadcast network.
- :mod:`.leader_follower`: ``[leader_follower]`` -> Section VI-B's line of robots.
"""
