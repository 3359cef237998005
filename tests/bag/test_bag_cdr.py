"""dualrotor_ros.bag.cdr (no rclpy) produces rclpy's serialize_message bytes.

Exactly, for types without alignment padding. Where CDR pads (a uint8/bool before a uint32, a
sequence length before float64s), Fast CDR leaves the padding bytes uninitialised (they change
from call to call) and also pads after an empty trailing float64 sequence; our encoder writes
zeros and no trailing pad. So for those types: every byte equal or zero padding on our side, at
most 7 extra trailing bytes on rclpy's side, and each side decodes the other's bytes to the
same message.
"""
import functools

import pytest
from support.bagtools import PROBES, SAMPLES_PER_BLOCK, block_dict
from dualrotor_ros.bag.cdr import encode

rclpy_serialization = pytest.importorskip('rclpy.serialization')


def stamped(msg, sec=12, nanosec=345_678_901, frame_id='rig'):
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame_id
    return msg


def header_dict(sec=12, nanosec=345_678_901, frame_id='rig'):
    return {'stamp': {'sec': sec, 'nanosec': nanosec}, 'frame_id': frame_id}


def point_cloud():
    from sensor_msgs.msg import PointCloud2, PointField
    d = block_dict(7)
    msg = PointCloud2(height=1, width=SAMPLES_PER_BLOCK, point_step=PROBES.point_step,
                      row_step=d['row_step'], is_dense=True, data=d['data'],
                      fields=[PointField(**f) for f in d['fields']])
    msg.header.stamp.sec = d['header']['stamp']['sec']
    msg.header.stamp.nanosec = d['header']['stamp']['nanosec']
    msg.header.frame_id = 'rig'
    return msg, d


def joint_state():
    from sensor_msgs.msg import JointState
    msg = stamped(JointState(name=['inner_rotor', 'outer_rotor'], position=[1.5, -2.25],
                             velocity=[1047.2, 1256.6], effort=[]))
    return msg, {'header': header_dict(), 'name': ['inner_rotor', 'outer_rotor'],
                 'position': [1.5, -2.25], 'velocity': [1047.2, 1256.6], 'effort': []}


def time_reference():
    from sensor_msgs.msg import TimeReference
    msg = stamped(TimeReference(source='inner_keyphasor'), frame_id='inner_rotor')
    msg.time_ref.sec, msg.time_ref.nanosec = 3, 999_999_999
    return msg, {'header': header_dict(frame_id='inner_rotor'),
                 'time_ref': {'sec': 3, 'nanosec': 999_999_999}, 'source': 'inner_keyphasor'}


def float64():
    from std_msgs.msg import Float64
    return Float64(data=1047.1975511965977), {'data': 1047.1975511965977}


def string():
    from std_msgs.msg import String
    text = 'probe: x_de\nsample_rate: 10000.0 # Hz, µm'
    return String(data=text), {'data': text}


def diagnostic_array():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name='/rig', message='late blocks',
                              hardware_id='sim', values=[KeyValue(key='rtf', value='0.98'),
                                                         KeyValue(key='late', value='3')])
    msg = stamped(DiagnosticArray(status=[status, DiagnosticStatus(name='empty')]))
    return msg, {'header': header_dict(), 'status': [
        {'level': 1, 'name': '/rig', 'message': 'late blocks', 'hardware_id': 'sim',
         'values': [{'key': 'rtf', 'value': '0.98'}, {'key': 'late', 'value': '3'}]},
        {'level': 0, 'name': 'empty', 'message': '', 'hardware_id': '', 'values': []}]}


def clock():
    from rosgraph_msgs.msg import Clock
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 1_765_000_000, 1
    return msg, {'clock': {'sec': 1_765_000_000, 'nanosec': 1}}


NO_PADDING = {'sensor_msgs/msg/TimeReference', 'std_msgs/msg/Float64', 'std_msgs/msg/String',
              'rosgraph_msgs/msg/Clock'}

CASES = {
    'sensor_msgs/msg/PointCloud2': point_cloud,
    'sensor_msgs/msg/JointState': joint_state,
    'sensor_msgs/msg/TimeReference': time_reference,
    'std_msgs/msg/Float64': float64,
    'std_msgs/msg/String': string,
    'diagnostic_msgs/msg/DiagnosticArray': diagnostic_array,
    'rosgraph_msgs/msg/Clock': clock,
}


@functools.lru_cache(maxsize=None)
def decoder(type_name):
    """One decoder per type: decoded objects only compare equal within one generated class."""
    from dualrotor_ros import compat
    from dualrotor_ros.bag import msgdefs
    return compat.cdr_decoders(type_name, msgdefs.schema_text(type_name))[type_name]


def decode(type_name, data):
    return decoder(type_name)(data)


@pytest.mark.parametrize('type_name', sorted(CASES))
def test_encode_matches_rclpy(type_name):
    msg, as_dict = CASES[type_name]()
    ours = encode(type_name, as_dict)
    theirs = bytes(rclpy_serialization.serialize_message(msg))
    if type_name in NO_PADDING:
        assert ours == theirs
    else:
        assert 0 <= len(theirs) - len(ours) < 8
        differing = [i for i in range(len(ours)) if ours[i] != theirs[i]]
        assert all(ours[i] == 0 for i in differing), 'a content byte differs'
        assert len(differing) < 4 * 16   # padding only, never a run of content
    assert rclpy_serialization.deserialize_message(ours, type(msg)) == msg
    assert decode(type_name, theirs) == decode(type_name, ours)


def test_point_cloud_data_as_bytes_is_the_fast_path():
    # bytes go through in one copy; a list of ints would be encoded element by element
    _, d = point_cloud()
    assert encode('sensor_msgs/msg/PointCloud2', d) == \
        encode('sensor_msgs/msg/PointCloud2', dict(d, data=list(d['data'])))
