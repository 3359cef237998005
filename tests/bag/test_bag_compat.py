"""dualrotor_ros.compat: the private APIs in one place, with a version check that fails there."""
import subprocess
import sys
import time

import pytest

from dualrotor_ros import compat
from dualrotor_ros.bag import BagError, cdr

DOMAIN_ID = 100


@pytest.fixture
def fresh_checks():
    compat.check_version.cache_clear()
    cdr.encoder.cache_clear()
    yield
    compat.check_version.cache_clear()
    cdr.encoder.cache_clear()


def test_installed_versions_are_the_tested_ones(fresh_checks):
    assert compat.check_version('mcap-ros2-support').startswith(
        compat.TESTED['mcap-ros2-support'])
    assert compat.check_version('rclpy').startswith(compat.TESTED['rclpy'])


def test_untested_version_fails_in_one_place_with_a_clear_message(fresh_checks, monkeypatch):
    monkeypatch.delenv(compat.UNCHECKED_ENV, raising=False)
    monkeypatch.setattr(compat, 'installed_version', lambda package: '9.9.9')
    with pytest.raises(compat.CompatError, match=r'mcap-ros2-support 9\.9\.9 is installed.*'
                                                 r'tested with 0\.5\.x or 0\.6\.x'):
        compat.cdr_decoders('std_msgs/msg/String', 'string data')
    # The bag layer turns it into its one-line error.
    with pytest.raises(BagError, match='cannot serialise std_msgs/msg/String: mcap-ros2-support'):
        cdr.encode('std_msgs/msg/String', {'data': 'x'})
    compat.check_version.cache_clear()
    monkeypatch.setenv(compat.UNCHECKED_ENV, '1')
    assert compat.cdr_decoders('std_msgs/msg/String', 'string data')


def test_cdr_round_trip_through_the_wrappers(fresh_checks):
    from rosbags.typesys import Stores, get_typestore   # an independent CDR reader
    data = compat.cdr_encoders('std_msgs/msg/String', 'string data')['std_msgs/msg/String'](
        {'data': 'hello'})
    assert compat.cdr_decoders('std_msgs/msg/String', 'string data')[
        'std_msgs/msg/String'](data).data == 'hello'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    assert typestore.deserialize_cdr(data, 'std_msgs/msg/String').data == 'hello'


def test_bag_layer_and_compat_import_no_ros():
    code = ('import sys, dualrotor_ros.compat, dualrotor_ros.bag.reader, dualrotor_ros.bag.cdr, '
            'dualrotor_ros.bag.info, dualrotor_ros.bag.recover; '
            'from dualrotor_ros.bag.cdr import encode; '
            'encode("std_msgs/msg/String", {"data": "x"}); '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.fixture
def ros_context():
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    yield context
    rclpy.try_shutdown(context=context)


def test_take_serialized_outside_an_executor(ros_context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    node = Node('compat_take', context=ros_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    publisher = node.create_publisher(String, 'compat_take', qos)
    subscription = node.create_subscription(String, 'compat_take', lambda _: None, qos, raw=True)
    try:
        deadline = time.monotonic() + 10.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert publisher.get_subscription_count() == 1
        assert compat.take_serialized(subscription) is None   # nothing queued yet
        for k in range(3):
            publisher.publish(String(data=f'm{k}'))
        taken = []
        deadline = time.monotonic() + 10.0
        while len(taken) < 3 and time.monotonic() < deadline:
            taken += list(compat.drain_serialized(subscription))
            time.sleep(0.02)
        assert [deserialize_message(data, String).data for data, _ in taken] == ['m0', 'm1', 'm2']
        assert all(info['received_timestamp'] > 0 for _, info in taken)
    finally:
        node.destroy_node()


def test_take_typed_messages_outside_an_executor(ros_context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    node = Node('compat_take_typed', context=ros_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    publisher = node.create_publisher(String, 'compat_take_typed', qos)
    subscription = node.create_subscription(String, 'compat_take_typed', lambda _: None, qos)
    try:
        deadline = time.monotonic() + 10.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert publisher.get_subscription_count() == 1
        for k in range(3):
            publisher.publish(String(data=f't{k}'))
        taken = []
        deadline = time.monotonic() + 10.0
        while len(taken) < 3 and time.monotonic() < deadline:
            taken += list(compat.drain_serialized(subscription, raw=False))
            time.sleep(0.02)
        assert [msg.data for msg, _ in taken] == ['t0', 't1', 't2']
        assert all(isinstance(msg, String) for msg, _ in taken)
    finally:
        node.destroy_node()


def test_rcl_error_is_what_rclpy_init_raises_on_bad_arguments():
    import rclpy
    context = rclpy.Context()
    with pytest.raises(compat.rcl_error()):
        rclpy.init(args=['x', '--ros-args', '-r'], context=context, domain_id=DOMAIN_ID)
    rclpy.try_shutdown(context=context)


def test_foxglove_drop_counter_counts_per_client(fresh_checks):
    import logging
    assert compat.check_version('foxglove-sdk').startswith(compat.TESTED['foxglove-sdk'])
    counter = compat.watch_foxglove_drops()
    try:
        log = logging.getLogger(compat.FOXGLOVE_DROP_LOGGER)
        for addr in ('127.0.0.1:5001', '127.0.0.1:5001', '[::1]:6002'):
            log.info('outbox for client %s full, dropping oldest message', addr)
        log.info('client 127.0.0.1:5001 connected')
        assert counter.reports == {'127.0.0.1:5001': 2, '[::1]:6002': 1}
    finally:
        compat.unwatch_foxglove_drops(counter)
    log.info('outbox for client 127.0.0.1:5001 full')
    assert counter.reports['127.0.0.1:5001'] == 2   # detached: no longer counts
