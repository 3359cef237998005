"""rig + recorder with the params file, for a Jazzy install (`ros2 launch dualrotor_ros
rig.launch.py [params_file:=...]`). The launch package is not installable in the venv, so this
file is exercised only on a Jazzy system; the console scripts and scripts/run.sh are the tested
path. The rig holds at t = 0 until the recorder's displacement subscription is matched
(`wait_for_subscribers`), so the bag starts with the rig's first block."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('dualrotor_ros'), 'config',
                                  'rig.yaml')
    params = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='rig parameters (/**: ros__parameters: ...)'),
        Node(package='dualrotor_ros', executable='rig', name='rig',
             parameters=[params, {'wait_for_subscribers': True}], output='screen'),
        Node(package='dualrotor_ros', executable='recorder', name='recorder', output='screen'),
    ])
