"""dualrotor_ros: a virtual dual-rotor / ball-bearing test rig on ROS 2.

Subpackages: ``model`` (pure numerical core, no ROS), ``bag`` (rosbag2-compatible MCAP logs),
``analysis`` (offline rotordynamics analysis of logs), ``nodes`` (thin ROS 2 adapters).
"""

__version__ = '0.1.0'
