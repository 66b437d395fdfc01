"""Layer 9: ROS 2 robots driven over DDS (``swarmband ros2``, ``swarmband ros2-sim``) and
runs as rosbag2 (``swarmband export RUN --rosbag2``); docs/ros2.md.

The runtime's agents (:mod:`swarmband.runtime`) drive :class:`~swarmband.ros2.adapter.Ros2Vehicle`
vehicles: each robot's pose from its ``odom`` topic, its command to its ``cmd_vel``, with
ROS 2's topic names, types (:mod:`~swarmband.ros2.messages`, the same CDR bytes as a ROS 2
node's) and QoS (:mod:`~swarmband.ros2.dds`), on Cyclone DDS; no ROS installation. Modules:
:mod:`~swarmband.ros2.drive` (field vector to body velocity, and back for the stand-in fleet),
:mod:`~swarmband.ros2.adapter`, :mod:`~swarmband.ros2.fleet` (the stand-in fleet),
:mod:`~swarmband.ros2.bag` (rosbag2 export). Needs the ros2 extra (``pip install
'swarmband[ros2]'``); nothing here is imported before a ROS 2 command runs.
"""
