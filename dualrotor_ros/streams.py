"""From model blocks to the rig's message streams, with no ROS import.

One place decides what the rig publishes for a block of samples (displacement block, decimated
preview, joint states, keyphasor pulses, clock) and builds each message's content as a plain
dict in the field layout of its ROS type. The live rig turns these dicts into rclpy messages;
the offline simulator serialises them straight into a bag (``bag.cdr``), so a live recording and
an offline run of the same scenario hold the same content.
"""
from dataclasses import dataclass, field

import numpy as np
import yaml

from . import topics as T


class StreamConfigError(ValueError):
    pass


def whole_ratio(numerator, denominator, what):
    ratio = numerator / denominator
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * ratio:
        raise StreamConfigError(f'{what}: {numerator:g} / {denominator:g} must be a whole number')
    return k


def time_dict(ns):
    return {'sec': int(ns // 1_000_000_000), 'nanosec': int(ns % 1_000_000_000)}


def header_dict(ns, frame_id):
    return {'stamp': time_dict(ns), 'frame_id': frame_id}


@dataclass
class BlockStreams:
    """What the rig publishes for one block (times in ns on the sim clock)."""

    displacement_stamp_ns: int
    displacement: np.ndarray            # (n, n_probes) m, a copy
    preview: list = field(default_factory=list)        # [(stamp_ns, values (n_probes,))]
    joint_states: list = field(default_factory=list)   # [(stamp_ns, angles (2,), speeds (2,))]
    keyphasor: dict = field(default_factory=dict)      # rotor -> [stamp_ns, ...]
    end_ns: int = 0                     # sim time after the block (the clock to publish)


class StreamBuilder:
    """Cuts model blocks into the rig's streams at fixed, sample-index-locked rates."""

    def __init__(self, probe_names, sample_rate, publish_rate=50.0, preview_rate=200.0):
        self.layout = T.PointCloudLayout(tuple(probe_names))
        self.sample_rate = float(sample_rate)
        self.block_samples = whole_ratio(sample_rate, publish_rate,
                                         'sample_rate / publish_rate (samples per block)')
        self.preview_stride = whole_ratio(sample_rate, preview_rate,
                                          'sample_rate / preview_rate (preview decimation)')
        self.sample_period_ns = whole_ratio(1e9, sample_rate, '1e9 / sample_rate (period in ns)')

    def streams(self, block):
        """BlockStreams for a model Block; preview samples are those whose global index is a
        multiple of the stride, so the decimated stream stays contiguous across blocks."""
        first = block.first_sample
        stamps = (first + np.arange(block.n)) * self.sample_period_ns
        offset = (-first) % self.preview_stride
        picks = range(offset, block.n, self.preview_stride)
        preview = [(int(stamps[i]), block.probe[i].copy()) for i in picks]
        joints = [(int(stamps[i]), block.angle[i].copy(), block.speed[i].copy()) for i in picks]
        kp = {rotor: [int(round(t * 1e9)) for t in block.keyphasor[r]]
              for r, rotor in enumerate(T.ROTORS)}
        return BlockStreams(int(stamps[0]), block.probe.copy(), preview, joints, kp,
                            int((first + block.n) * self.sample_period_ns))

    # -- message content as dicts in the ROS field layout ----------------------------------
    def displacement_dict(self, stamp_ns, samples):
        n = samples.shape[0]
        return {
            'header': header_dict(stamp_ns, T.PROBE_FRAME), 'height': 1, 'width': n,
            'fields': [{'name': name, 'offset': off, 'datatype': dtype, 'count': count}
                       for name, off, dtype, count in self.layout.fields()],
            'is_bigendian': False, 'point_step': self.layout.point_step,
            'row_step': self.layout.point_step * n, 'data': self.layout.pack(samples),
            'is_dense': True,
        }

    def preview_dict(self, stamp_ns, values):
        return {'header': header_dict(stamp_ns, T.PROBE_FRAME),
                'name': list(self.layout.field_names),
                'position': [float(v) for v in values], 'velocity': [], 'effort': []}


def joint_state_dict(stamp_ns, angles, speeds):
    return {'header': header_dict(stamp_ns, ''), 'name': list(T.ROTOR_JOINTS),
            'position': [float(a) for a in angles], 'velocity': [float(w) for w in speeds],
            'effort': []}


def keyphasor_dict(rotor, stamp_ns):
    return {'header': header_dict(stamp_ns, T.KEYPHASOR_FRAME[rotor]),
            'time_ref': time_dict(stamp_ns), 'source': T.KEYPHASOR_SOURCE[rotor]}


def clock_dict(ns):
    return {'clock': time_dict(ns)}


def rig_info_text(sim, builder, scenario=None):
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
        'parameters': sim.params.as_dict(),
    }
    return yaml.safe_dump(info, sort_keys=False)
