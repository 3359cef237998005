"""From model blocks to the rig's serialised messages, with no ROS import.

One place decides what the rig publishes for a block of samples (displacement block, decimated
preview, joint states, keyphasor pulses, clock) and how: each topic's message is serialised to
CDR once, as a template, by the bag layer's encoder (``bag.cdr``, mcap_ros2); per block only the
stamps and the values are written into the template's buffer, in place, and its bytes are
handed out. The live rig publishes those bytes as they are; the offline simulator writes the
same bytes into a bag. So a live recording and an offline run of the same scenario hold the
same messages, byte for byte, and the hot path builds no message objects or dicts.

A template's patchable slots are found by serialising it a second time with a marker value in
one slot (every byte non-zero where the template has zeros): the bytes that differ are the slot.
That keeps the encoder the single authority on the layout (alignment, padding).
"""
from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

import numpy as np
import yaml

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract.units import NS_PER_S
from dualrotor_ros.bag import cdr

if TYPE_CHECKING:
    from dualrotor_ros.model.simulator import Block, Simulator

MAX_BLOCK_SAMPLES = 1_000_000   # one message per block: beyond this a block is a typo
_MARK_BYTE = 0x11
_MARK_INT = 0x11111111          # a valid int32 sec and uint32 nanosec, no zero byte
_MARK_FLOAT = struct.unpack('<d', bytes([_MARK_BYTE]) * 8)[0]
_STAMP = struct.Struct('<iI')   # builtin_interfaces/Time: int32 sec, uint32 nanosec


class StreamConfigError(ValueError):
    pass


def positive_rate(value: object, what: str) -> float:
    """value as a float if it is a positive finite number, else StreamConfigError."""
    try:
        rate = float(value)
    except (TypeError, ValueError):
        raise StreamConfigError(f'{what} must be a number, got {value!r}') from None
    if not (math.isfinite(rate) and rate > 0):
        raise StreamConfigError(f'{what} must be a positive finite number, got {value!r}')
    return rate


def whole_ratio(numerator: float, denominator: float, what: str) -> int:
    ratio = numerator / denominator
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * ratio:
        raise StreamConfigError(f'{what}: {numerator:g} / {denominator:g} must be a whole number')
    return k


def time_dict(ns: int) -> dict[str, int]:
    return {'sec': int(ns // NS_PER_S), 'nanosec': int(ns % NS_PER_S)}


def header_dict(ns: int, frame_id: str) -> dict[str, object]:
    return {'stamp': time_dict(ns), 'frame_id': frame_id}


def _replaced(content, path, value):
    """A copy of the nested dict `content` with content[path[0]][path[1]]... = value."""
    out = dict(content)
    if len(path) == 1:
        out[path[0]] = value
    else:
        out[path[0]] = _replaced(content[path[0]], path[1:], value)
    return out


def _encode(type_name, content):
    """CDR bytes padded to a multiple of 4, as Fast DDS sends a serialised payload: so the bytes
    published are the bytes a subscriber (the recorder) receives, and simulate writes those."""
    data = cdr.encode(type_name, content)
    return data + bytes(-len(data) % 4)


class Template:
    """One message of `type_name` serialised once; slots in its buffer are patched per use."""

    def __init__(self, type_name, content):
        self.type_name = type_name
        self.content = content
        self.buffer = bytearray(_encode(type_name, content))

    def _locate(self, path, marker, size):
        base = np.frombuffer(bytes(self.buffer), np.uint8)
        other = np.frombuffer(_encode(self.type_name, _replaced(self.content, path, marker)),
                              np.uint8)
        diff = np.flatnonzero(base != other) if base.size == other.size else []
        if len(diff) == 0 or diff[-1] + 1 - diff[0] != size or len(diff) != size:
            raise RuntimeError(f'{self.type_name}: cannot locate {".".join(path)} in the '
                               f'serialised template')
        return int(diff[0])

    def stamp_slot(self, *path: str) -> int:
        """Offset of a builtin_interfaces/Time (zero in the template) for write_stamp."""
        return self._locate(path, {'sec': _MARK_INT, 'nanosec': _MARK_INT}, 8)

    def float64_slot(self, *path: str, shape: tuple[int, ...]) -> np.ndarray:
        """A writable float64 view of a float64[] field (zeros in the template)."""
        n = int(np.prod(shape))
        offset = self._locate(path, [_MARK_FLOAT] * n, 8 * n)
        return np.ndarray(shape, dtype='<f8', buffer=self.buffer, offset=offset)

    def bytes_as_float64_slot(self, *path: str, shape: tuple[int, ...]) -> np.ndarray:
        """A writable float64 view of a uint8[] field holding little-endian float64s."""
        n = int(np.prod(shape))
        offset = self._locate(path, bytes([_MARK_BYTE]) * (8 * n), 8 * n)
        return np.ndarray(shape, dtype='<f8', buffer=self.buffer, offset=offset)

    def write_stamp(self, offset: int, ns: int) -> None:
        _STAMP.pack_into(self.buffer, offset, ns // NS_PER_S, ns % NS_PER_S)

    def data(self) -> bytes:
        return bytes(self.buffer)


def string_message(text: str) -> bytes:
    """CDR of a std_msgs/String (rig_info, faults)."""
    return _encode(T.TYPES[T.RIG_INFO], {'data': text})


class _PointCloudStream:
    """PointCloud2 blocks of a fixed width: one little-endian FLOAT64 field per channel."""

    def __init__(self, field_names, width, frame_id):
        self.layout = T.PointCloudLayout(tuple(field_names))
        self.width = width
        n = len(self.layout.field_names)
        self.template = Template(T.TYPES[T.DISPLACEMENT], self.layout.message_dict(
            header_dict(0, frame_id), np.zeros((width, n))))
        self.stamp = self.template.stamp_slot('header', 'stamp')
        self.values = self.template.bytes_as_float64_slot('data', shape=(width, n))

    def message(self, stamp_ns, samples):
        self.template.write_stamp(self.stamp, stamp_ns)
        self.values[...] = samples
        return self.template.data()


class StreamBuilder:
    """Cuts model blocks into the rig's serialised streams at fixed, sample-index-locked rates."""

    def __init__(self, probe_names, sample_rate, publish_rate=50.0, preview_rate=200.0,
                 accelerometer_names=()):
        self.probe_names = tuple(probe_names)
        self.accelerometer_names = tuple(accelerometer_names)
        self.sample_rate = positive_rate(sample_rate, 'sample_rate')
        publish_rate = positive_rate(publish_rate, 'publish_rate')
        preview_rate = positive_rate(preview_rate, 'preview_rate')
        if self.sample_rate / publish_rate > MAX_BLOCK_SAMPLES:
            raise StreamConfigError(
                f'publish_rate {publish_rate:g} gives blocks of more than {MAX_BLOCK_SAMPLES} '
                f'samples at {self.sample_rate:g} Hz: raise publish_rate')
        self.block_samples = whole_ratio(self.sample_rate, publish_rate,
                                         'sample_rate / publish_rate (samples per block)')
        self.preview_stride = whole_ratio(self.sample_rate, preview_rate,
                                          'sample_rate / preview_rate (preview decimation)')
        self.sample_period_ns = whole_ratio(NS_PER_S, self.sample_rate,
                                            '1e9 / sample_rate (period in ns)')
        self.layout = T.PointCloudLayout(self.probe_names)
        self._build_templates()

    def _build_templates(self):
        n_probes = len(self.probe_names)
        self.displacement = _PointCloudStream(self.probe_names, self.block_samples,
                                              T.PROBE_FRAME)
        self.acceleration = (_PointCloudStream(self.accelerometer_names, self.block_samples,
                                               T.PROBE_FRAME)
                             if self.accelerometer_names else None)
        self.clock = Template(T.TYPES[T.CLOCK], {'clock': time_dict(0)})
        self.clock_stamp = self.clock.stamp_slot('clock')
        self.preview = Template(T.TYPES[T.DISPLACEMENT_PREVIEW], {
            'header': header_dict(0, T.PROBE_FRAME), 'name': list(self.probe_names),
            'position': [0.0] * n_probes, 'velocity': [], 'effort': []})
        self.preview_stamp = self.preview.stamp_slot('header', 'stamp')
        self.preview_values = self.preview.float64_slot('position', shape=(n_probes,))
        self.joints = Template(T.TYPES[T.JOINT_STATES], {
            'header': header_dict(0, ''), 'name': list(T.ROTOR_JOINTS),
            'position': [0.0, 0.0], 'velocity': [0.0, 0.0], 'effort': []})
        self.joints_stamp = self.joints.stamp_slot('header', 'stamp')
        self.joints_angle = self.joints.float64_slot('position', shape=(2,))
        self.joints_speed = self.joints.float64_slot('velocity', shape=(2,))
        self.keyphasor = {}
        for rotor in T.ROTORS:
            template = Template(T.TYPES[T.KEYPHASOR[rotor]], {
                'header': header_dict(0, T.KEYPHASOR_FRAME[rotor]), 'time_ref': time_dict(0),
                'source': T.KEYPHASOR_SOURCE[rotor]})
            self.keyphasor[rotor] = (template, template.stamp_slot('header', 'stamp'),
                                     template.stamp_slot('time_ref'))

    def messages(self, block: Block, clock: bool = True) -> list[tuple[str, int, bytes]]:
        """[(topic, ns, CDR bytes)] for a model Block, in publishing order: /clock (if asked),
        displacement and acceleration (the same stamp and samples) at the block's end (ns = the
        sim time after it), then preview, joint states and keyphasor pulses at their stamps.
        Preview samples are those whose global index is a multiple of the stride, so the
        decimated streams stay contiguous."""
        first, n, period = block.first_sample, block.n, self.sample_period_ns
        if n != self.block_samples:
            raise ValueError(f'expected a block of {self.block_samples} samples, got {n}')
        end_ns = (first + n) * period
        out = []
        if clock:
            self.clock.write_stamp(self.clock_stamp, end_ns)
            out.append((T.CLOCK, end_ns, self.clock.data()))
        out.append((T.DISPLACEMENT, end_ns,
                    self.displacement.message(first * period, block.probe)))
        if self.acceleration is not None:
            out.append((T.ACCELERATION, end_ns,
                        self.acceleration.message(first * period, block.acceleration)))
        picks = range((-first) % self.preview_stride, n, self.preview_stride)
        preview, joints = self.preview, self.joints
        for i in picks:
            ns = (first + i) * period
            preview.write_stamp(self.preview_stamp, ns)
            self.preview_values[:] = block.probe[i]
            out.append((T.DISPLACEMENT_PREVIEW, ns, preview.data()))
        for i in picks:
            ns = (first + i) * period
            joints.write_stamp(self.joints_stamp, ns)
            self.joints_angle[:] = block.angle[i]
            self.joints_speed[:] = block.speed[i]
            out.append((T.JOINT_STATES, ns, joints.data()))
        for r, rotor in enumerate(T.ROTORS):
            template, header, time_ref = self.keyphasor[rotor]
            for t in block.keyphasor[r]:
                ns = int(round(t * NS_PER_S))
                template.write_stamp(header, ns)
                template.write_stamp(time_ref, ns)
                out.append((T.KEYPHASOR[rotor], ns, template.data()))
        return out


def rig_info_text(sim: Simulator, builder: StreamBuilder, scenario: str | None = None) -> str:
    """YAML self-description of the stream (std_msgs/String on ``rig_info``): sample rate,
    probes and the full parameter set, so a recording can be analysed without the config."""
    info = {
        'sample_rate': builder.sample_rate,
        'block_samples': builder.block_samples,
        'preview_stride': builder.preview_stride,
        'dt': sim.dt,
        'scenario': scenario if scenario is not None else sim.params.scenario,
        'probes': [{'name': p.name, 'body': p.body, 'angle_rad': p.angle_rad,
                    'axial_position': p.axial_position} for p in sim.probes],
        # `acceleration`: absolute acceleration of each pedestal along X or Y, m/s^2.
        'accelerometers': [{'name': name, 'body': name.rsplit('_', 1)[0],
                            'axis': name.rsplit('_', 1)[1], 'unit': 'm/s^2'}
                           for name in builder.accelerometer_names],
        'parameters': sim.params.as_dict(),
    }
    return yaml.safe_dump(info, sort_keys=False)
