"""The rig's topic contract, in one place, with no ROS import.

Used by the rig node (to build rclpy messages), the offline simulator (to write the same messages
into a bag without ROS), the recorder (default topic set) and the analysis (to find the data).
Names are relative so that ``__ns`` and remaps work. Units are SI (REP 103).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from dualrotor_ros.contract.units import NS_PER_S

DISPLACEMENT = 'displacement'                  # sensor_msgs/PointCloud2, one message per block
DISPLACEMENT_PREVIEW = 'displacement/preview'  # sensor_msgs/JointState, decimated, position in m
KEYPHASOR = {'inner': 'inner/keyphasor', 'outer': 'outer/keyphasor'}   # sensor_msgs/TimeReference
SPEED_SETPOINT = {'inner': 'inner/speed_setpoint', 'outer': 'outer/speed_setpoint'}  # Float64 rad/s
# std_msgs/Float64MultiArray data = [target rad/s, rate rad/s^2]: a ramp the rig runs in sim time
SPEED_RAMP = {'inner': 'inner/speed_ramp', 'outer': 'outer/speed_ramp'}
JOINT_STATES = 'joint_states'                  # sensor_msgs/JointState: angle rad, speed rad/s
DIAGNOSTICS = 'diagnostics'                    # diagnostic_msgs/DiagnosticArray, 1 Hz
RIG_INFO = 'rig_info'                          # std_msgs/String (YAML), transient local
CLOCK = '/clock'                               # rosgraph_msgs/Clock
ACCELERATION = 'acceleration'                  # sensor_msgs/PointCloud2, pedestals, m/s^2
FAULTS = 'faults'                              # std_msgs/String (YAML ground truth), latched
# Derived by the `vibration` node (sensor_msgs/JointState, name = probes): direct amplitude
# (position, m pk-pk) and per rotor the 1X vector (position m pk-pk, velocity = phase lag rad).
VIBRATION = {'direct': 'vibration/direct', 'inner': 'vibration/inner_1x',
             'outer': 'vibration/outer_1x'}
ORBIT_NAMESPACE = 'orbit'   # orbit/<station>: geometry_msgs/PolygonStamped, points x, y in m

ROTORS = ('inner', 'outer')
ROTOR_JOINTS = ('inner_rotor', 'outer_rotor')
PROBE_FRAME = 'rig'            # header.frame_id of displacement messages
KEYPHASOR_FRAME = {'inner': 'inner_rotor', 'outer': 'outer_rotor'}
KEYPHASOR_SOURCE = {'inner': 'inner_keyphasor', 'outer': 'outer_keyphasor'}

TYPES = {
    DISPLACEMENT: 'sensor_msgs/msg/PointCloud2',
    DISPLACEMENT_PREVIEW: 'sensor_msgs/msg/JointState',
    KEYPHASOR['inner']: 'sensor_msgs/msg/TimeReference',
    KEYPHASOR['outer']: 'sensor_msgs/msg/TimeReference',
    SPEED_SETPOINT['inner']: 'std_msgs/msg/Float64',
    SPEED_SETPOINT['outer']: 'std_msgs/msg/Float64',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
    RIG_INFO: 'std_msgs/msg/String',
    CLOCK: 'rosgraph_msgs/msg/Clock',
    ACCELERATION: 'sensor_msgs/msg/PointCloud2',
    FAULTS: 'std_msgs/msg/String',
    VIBRATION['direct']: 'sensor_msgs/msg/JointState',
    VIBRATION['inner']: 'sensor_msgs/msg/JointState',
    VIBRATION['outer']: 'sensor_msgs/msg/JointState',
}

# Topics the rig publishes that a recording keeps by default (/clock is regenerated on replay).
RECORDED_BY_DEFAULT = (
    DISPLACEMENT, DISPLACEMENT_PREVIEW, KEYPHASOR['inner'], KEYPHASOR['outer'], JOINT_STATES,
    DIAGNOSTICS, RIG_INFO, SPEED_SETPOINT['inner'], SPEED_SETPOINT['outer'], ACCELERATION,
    FAULTS,
)

POINTFIELD_FLOAT64 = 8   # sensor_msgs/PointField.FLOAT64


@dataclass(frozen=True)
class PointCloudLayout:
    """Layout of a displacement block: one little-endian FLOAT64 field per probe."""

    field_names: tuple

    @property
    def point_step(self) -> int:
        return 8 * len(self.field_names)

    def fields(self) -> list[tuple[str, int, int, int]]:
        """(name, offset, datatype, count) for each PointField."""
        return [(n, 8 * i, POINTFIELD_FLOAT64, 1) for i, n in enumerate(self.field_names)]

    def pack(self, samples: ArrayLike) -> bytes:
        """samples: (n_samples, n_probes) float64 in m -> bytes of the PointCloud2 data field."""
        a = np.ascontiguousarray(samples, dtype='<f8')
        if a.ndim != 2 or a.shape[1] != len(self.field_names):
            raise ValueError(f'expected (n, {len(self.field_names)}) samples, got {a.shape}')
        return a.tobytes()

    def message_dict(self, header: Mapping[str, object], samples: np.ndarray) -> dict[str, object]:
        """The sensor_msgs/PointCloud2 message (as a dict) of one block: the one builder for
        the rig, the offline simulator, synthetic recordings and the tests."""
        width = len(samples)
        return {'header': header, 'height': 1, 'width': width,
                'fields': [{'name': n, 'offset': o, 'datatype': d, 'count': c}
                           for n, o, d, c in self.fields()],
                'is_bigendian': False, 'point_step': self.point_step,
                'row_step': self.point_step * width, 'data': self.pack(samples), 'is_dense': True}

    def unpack(self, data: bytes, width: int) -> np.ndarray:
        """bytes of a PointCloud2 data field -> (width, n_probes) float64 array (a view)."""
        return np.frombuffer(data, dtype='<f8').reshape(width, len(self.field_names))


def split_stamp(t_s: float) -> tuple[int, int]:
    """Sim time in s -> (sec, nanosec) of a builtin_interfaces/Time, rounded to the nanosecond."""
    ns = int(round(t_s * NS_PER_S))
    return ns // NS_PER_S, ns % NS_PER_S


def stamp_to_ns(sec: int, nanosec: int) -> int:
    return int(sec) * NS_PER_S + int(nanosec)
