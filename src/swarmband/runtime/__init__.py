"""The robot-as-process runtime: each robot's controller as its own process on Eclipse Zenoh.

``messages`` (the wire format and key expressions), ``auth`` (the swarm key and message tags),
``inbox`` (what an agent accepts), ``adapter`` (the vehicle interface), ``agent`` (one robot),
``center`` (the formation centre publisher), ``recorder`` and ``launch`` (``swarmband swarm``).
See docs/runtime.md.
"""
