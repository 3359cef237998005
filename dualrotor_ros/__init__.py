"""dualrotor_ros: a virtual dual-rotor / ball-bearing test rig on ROS 2.

Subpackages, lowest layer first: ``contract`` (topic names, QoS, what is published per block,
units), ``model`` (the pure numerical core, no ROS), ``bag`` (rosbag2-compatible MCAP logs),
``analysis`` (offline analysis of recordings), ``studies`` (sweeps, maps, reproduction,
campaigns), ``nodes`` (thin ROS 2 adapters), ``tools`` (the command-line tools).
"""

__version__ = '0.1.0'
