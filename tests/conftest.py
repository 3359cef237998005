"""Shared test settings: DDS stays on this machine whatever the caller's environment."""
import os

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
