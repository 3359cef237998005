"""Shared test settings.

* DDS stays on this machine whatever the caller's environment.
* Every test in a module that uses ROS is marked ``ros`` (markers are registered in setup.cfg),
  so ``pytest -m "not ros"`` runs the pure-Python tests without rclpy or DDS. A module uses ROS
  when it imports rclpy, a ROS message/runtime package or a node of dualrotor_ros (anywhere in
  the module, also inside a function or through ``pytest.importorskip``), a tests/support module
  that uses ROS (the rig and Foxglove fixtures), or the ROS helpers of support.bagtools
  (``ros_env``, ``start_publisher``: ROS processes on their own domain). A test may also carry
  the mark itself.
"""
import ast
import functools
import os
import signal

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A suite started in the background of a shell without job control (`cmd &`, some CI runners)
# inherits SIGINT ignored, and so would every node the tests start and then stop with SIGINT.
# A Python handler here is reset to the default action in each child at exec.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

TESTS_DIR = os.path.dirname(os.path.abspath(__file__))
ROS_PACKAGES = {'rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'rosbag2_py', 'launch',
                'launch_ros', 'std_msgs', 'sensor_msgs', 'rosgraph_msgs', 'diagnostic_msgs',
                'std_srvs', 'rcl_interfaces', 'builtin_interfaces'}
ROS_MODULE_PREFIXES = ('dualrotor_ros.nodes',)
SUPPORT_PACKAGE = 'support'     # tests/support/: fixtures, judged by their own imports
BAGTOOLS = 'support.bagtools'
BAGTOOLS_ROS_NAMES = {'ros_env', 'start_publisher'}


def _imported(tree):
    """(module, names) pairs of every import in the tree, and importorskip('...') targets."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, ()
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module, tuple(a.name for a in node.names)
        elif (isinstance(node, ast.Call) and getattr(node.func, 'attr', '') == 'importorskip'
              and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            yield node.args[0].value, ()


@functools.lru_cache(maxsize=None)
def uses_ros(path, _visiting=()):
    """True if the test module at ``path`` needs ROS (see the module docstring)."""
    if path in _visiting:      # support modules importing each other
        return False
    try:
        with open(path, encoding='utf-8') as f:
            tree = ast.parse(f.read(), filename=path)
    except (OSError, SyntaxError):
        return False
    for module, names in _imported(tree):
        top = module.split('.')[0]
        if top in ROS_PACKAGES or module.startswith(ROS_MODULE_PREFIXES):
            return True
        if module == BAGTOOLS:    # ROS only through its ROS helpers
            if BAGTOOLS_ROS_NAMES & set(names):
                return True
            continue
        if top == SUPPORT_PACKAGE and module != top:   # a fixture module that may use ROS
            helper = os.path.join(TESTS_DIR, *module.split('.')) + '.py'
            if os.path.isfile(helper) and uses_ros(helper, _visiting + (path,)):
                return True
    return False


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = str(getattr(item, 'path', item.fspath))
        if uses_ros(path):
            item.add_marker(pytest.mark.ros)
