"""Schema text in rosbag2's framing and RIHS01 type hashes, from the installed .msg files."""
import json
import os

import pytest
from dualrotor_ros.bag import msgdefs

SEP = '\n' + '=' * 80 + '\nMSG: '


def test_point_cloud2_framing():
    text = msgdefs.schema_text('sensor_msgs/msg/PointCloud2')
    parts = text.split(SEP)
    assert parts[0] == msgdefs.msg_text('sensor_msgs/msg/PointCloud2')
    # sorted at each level, depth first, each once; names as written in the .msg (no msg/)
    names = [p.split('\n', 1)[0] for p in parts[1:]]
    assert names == ['sensor_msgs/PointField', 'std_msgs/Header', 'builtin_interfaces/Time']
    for part, name in zip(parts[1:], names):
        assert part == name + '\n' + msgdefs.msg_text(name)
    assert '\n\n' + '=' * 80 in text   # the file's own newline + the separator's newline


def test_dependency_order_matches_rosbag2_sample():
    # what the notes found in rosbag2's own sample bag for ParameterEvent
    names = [p.split('\n', 1)[0]
             for p in msgdefs.schema_text('rcl_interfaces/msg/ParameterEvent').split(SEP)[1:]]
    assert names == ['builtin_interfaces/Time', 'rcl_interfaces/Parameter',
                     'rcl_interfaces/ParameterValue']


def test_schema_text_parses_with_mcap_ros2():
    from dualrotor_ros import compat
    for name in ('sensor_msgs/msg/PointCloud2', 'diagnostic_msgs/msg/DiagnosticArray',
                 'sensor_msgs/msg/JointState'):
        assert name in compat.cdr_decoders(name, msgdefs.schema_text(name))


def test_type_hash_from_json_and_rclpy():
    share = msgdefs.package_share_directory('sensor_msgs')
    with open(os.path.join(share, 'msg', 'TimeReference.json')) as f:
        expected = json.load(f)['type_hashes'][0]['hash_string']
    assert msgdefs.type_hash('sensor_msgs/msg/TimeReference') == expected
    assert expected.startswith('RIHS01_') and len(expected) == 7 + 64


def test_ament_prefix_path_is_searched_first(tmp_path, monkeypatch):
    prefix = tmp_path / 'install'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'fake_msgs').touch()
    (prefix / 'share' / 'fake_msgs' / 'msg').mkdir(parents=True)
    (prefix / 'share' / 'fake_msgs' / 'msg' / 'Thing.msg').write_text('std_msgs/Header h\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    msgdefs.package_share_directory.cache_clear()
    try:
        text = msgdefs.schema_text('fake_msgs/msg/Thing')
        assert text.startswith('std_msgs/Header h\n' + SEP + 'std_msgs/Header\n')
    finally:
        msgdefs.package_share_directory.cache_clear()
        msgdefs.schema_text.cache_clear()


def test_unknown_type_is_a_clear_error():
    with pytest.raises(msgdefs.MessageDefinitionError, match='no_such_msgs'):
        msgdefs.schema_text('no_such_msgs/msg/Nothing')
