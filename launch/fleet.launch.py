"""N rigs in namespaces /rig_1 ... /rig_N with a vibration node and a recorder each, for a Jazzy
install (`ros2 launch dualrotor_ros fleet.launch.py rigs:=3`). Clock policy (docs/fleet.md):
each rig publishes its clock on /rig_k/clock, nobody on /clock. Exercised only on a Jazzy
system (the launch package is not installable in the venv); `dualrotor fleet` is the tested
path and also reads a fleet file."""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _rigs(context):
    n = int(LaunchConfiguration('rigs').perform(context))
    scenario = LaunchConfiguration('scenario').perform(context)
    nodes = []
    for k in range(1, n + 1):
        ns = f'/rig_{k}'
        clock = [('/clock', f'{ns}/clock')]
        nodes += [
            Node(package='dualrotor_ros', executable='rig', name='rig', namespace=ns,
                 parameters=[{'scenario': scenario, 'wait_for_subscribers': True}],
                 remappings=clock, output='screen'),
            Node(package='dualrotor_ros', executable='vibration', name='vibration',
                 namespace=ns, remappings=clock, output='screen'),
            Node(package='dualrotor_ros', executable='recorder', name='recorder', namespace=ns,
                 parameters=[{'output_dir': f'recordings/fleet/rig_{k}'}], output='screen'),
        ]
    return nodes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('rigs', default_value='3', description='number of rigs'),
        DeclareLaunchArgument('scenario', default_value='S2', description='every rig'),
        OpaqueFunction(function=_rigs),
    ])
