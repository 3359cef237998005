<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dualrotor_ros</name>
  <version>0.1.0</version>
  <description>Virtual dual-rotor / ball-bearing test rig: a real-time nonlinear rotor model on ROS 2
    (proximity probes, keyphasors, speed drive), an MCAP recorder that writes rosbag2 bags, replay,
    and offline rotordynamics analysis (orbits, spectra, waterfalls, Poincare maps, bifurcations).</description>
  <maintainer email="maintainers@users.noreply.example">dualrotor_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- The model kernel is C (dualrotor_ros/model/csrc), built by setuptools during
       `colcon build` / `pip install` with the system C compiler; it needs no Python headers. -->
  <build_depend>python3-setuptools</build_depend>
  <!-- Not in rosdep's base set: install with pip (see requirements.lock). -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <!-- foxglove_server: the Foxglove WebSocket server (compiled wheel, PyPI foxglove-sdk). -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-websockets</test_depend>
  <!-- optional, for sweeps on a Dask cluster: python3-distributed -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
