"""The rig's serialised streams (contract/streams.py): every message, decoded by rclpy's own
deserialize_message, equals the message built field by field from the documented contract with
rclpy's message classes (what the rig published before the byte templates). Also: decimation
stays locked to the global sample index across blocks, stamps cross second boundaries, the
reused buffers leak nothing between messages, and bad rates are refused with their name."""
import array
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, PointField, TimeReference
from std_msgs.msg import Header, String

from dualrotor_ros.contract import topics as T
from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.model.simulator import Block
from dualrotor_ros.contract.streams import StreamBuilder, StreamConfigError, string_message

PROBES = ('inner_disk_x', 'inner_disk_y', 'outer_rotor_x', 'outer_rotor_y', 'pedestal_1_x')
ACCELEROMETERS = ('pedestal_1_x', 'pedestal_1_y', 'pedestal_2_x', 'pedestal_2_y',
                  'pedestal_4_x', 'pedestal_4_y')
RATE = 10_000.0
PERIOD_NS = 100_000
CLASSES = {T.DISPLACEMENT: PointCloud2, T.ACCELERATION: PointCloud2,
           T.DISPLACEMENT_PREVIEW: JointState, T.JOINT_STATES: JointState, T.CLOCK: Clock,
           T.KEYPHASOR['inner']: TimeReference, T.KEYPHASOR['outer']: TimeReference}


def stamp(ns):
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def fake_block(first_sample, n, seed):
    """A Block with random content (the mapping does not care where the numbers come from)."""
    rng = np.random.default_rng(seed)
    t0 = first_sample / RATE
    kp_inner = t0 + np.sort(rng.uniform(0, n / RATE, 3))
    return Block(first_sample, t0, 1 / RATE, rng.normal(0, 1e-5, (n, len(PROBES))),
                 rng.normal(size=(n, 14)), rng.uniform(0, 1300, (n, 2)),
                 rng.uniform(0, 2 * math.pi, (n, 2)), rng.uniform(0, 1e3, (n, 4)),
                 (kp_inner, np.array([])), rng.normal(0, 10.0, (n, 6)))


def cloud(first, names, samples):
    """A PointCloud2 block: one little-endian FLOAT64 field per channel, stamp = first sample."""
    n = samples.shape[0]
    data = np.ascontiguousarray(samples, dtype='<f8').tobytes()
    return PointCloud2(
        header=Header(stamp=stamp(first * PERIOD_NS), frame_id=T.PROBE_FRAME), height=1,
        width=n, fields=[PointField(name=p, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                         for i, p in enumerate(names)],
        is_bigendian=False, point_step=8 * len(names), row_step=8 * len(names) * n,
        data=array.array('B', data), is_dense=True)


def expected(block, stride, clock=True, accelerometers=()):
    """[(topic, message)] for a block, built with rclpy's classes from the contract."""
    first, n = block.first_sample, block.n
    end = (first + n) * PERIOD_NS
    out = [(T.CLOCK, Clock(clock=stamp(end)))] if clock else []
    out.append((T.DISPLACEMENT, cloud(first, PROBES, block.probe)))
    if accelerometers:
        out.append((T.ACCELERATION, cloud(first, accelerometers, block.acceleration)))
    picks = [i for i in range(n) if (first + i) % stride == 0]
    for i in picks:
        out.append((T.DISPLACEMENT_PREVIEW, JointState(
            header=Header(stamp=stamp((first + i) * PERIOD_NS), frame_id=T.PROBE_FRAME),
            name=list(PROBES), position=[float(v) for v in block.probe[i]])))
    for i in picks:
        out.append((T.JOINT_STATES, JointState(
            header=Header(stamp=stamp((first + i) * PERIOD_NS), frame_id=''),
            name=list(T.ROTOR_JOINTS), position=[float(v) for v in block.angle[i]],
            velocity=[float(v) for v in block.speed[i]])))
    for r, rotor in enumerate(T.ROTORS):
        for t in block.keyphasor[r]:
            ns = int(round(t * 1e9))
            out.append((T.KEYPHASOR[rotor], TimeReference(
                header=Header(stamp=stamp(ns), frame_id=T.KEYPHASOR_FRAME[rotor]),
                time_ref=stamp(ns), source=T.KEYPHASOR_SOURCE[rotor])))
    return out


def decoded(messages):
    return [(topic, deserialize_message(data, CLASSES[topic])) for topic, _, data in messages]


@pytest.mark.parametrize('publish_rate, preview_rate, first_blocks', [
    (50.0, 200.0, (0, 1, 2)),           # the defaults: 200 samples, every 50th previewed
    (80.0, 200.0, (0, 1, 2, 3)),        # 125 samples: the preview phase moves block to block
    (50.0, 200.0, (12_345, 60_000)),    # stamps beyond 1 s, 20 min
])
def test_every_message_decodes_equal_to_the_contract(publish_rate, preview_rate, first_blocks):
    builder = StreamBuilder(PROBES, RATE, publish_rate, preview_rate, ACCELEROMETERS)
    n = builder.block_samples
    for k in first_blocks:
        block = fake_block(k * n, n, seed=k)
        messages = builder.messages(block)
        want = expected(block, builder.preview_stride, accelerometers=ACCELEROMETERS)
        assert [t for t, _, _ in messages] == [t for t, _ in want]
        assert decoded(messages) == want
        # The ns beside each message: the block's end for /clock and displacement, the
        # message's own stamp for the others.
        end = (block.first_sample + n) * PERIOD_NS
        for (topic, ns, _), (_, msg) in zip(messages, want):
            if topic in (T.CLOCK, T.DISPLACEMENT, T.ACCELERATION):
                assert ns == end
            else:
                assert ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_a_model_block_decodes_equal_and_clock_is_optional():
    sim = Simulator(load_parameters('S2'))
    assert tuple(sim.accelerometer_names) == ACCELEROMETERS
    builder = StreamBuilder(sim.probe_names, sim.params['simulation.sample_rate'],
                            accelerometer_names=sim.accelerometer_names)
    global PROBES
    saved, PROBES = PROBES, tuple(sim.probe_names)
    try:
        sim.advance(200)
        block = sim.advance(200)
        assert block.acceleration.shape == (200, 6)
        messages = builder.messages(block, clock=False)
        assert decoded(messages) == expected(block, builder.preview_stride, clock=False,
                                             accelerometers=ACCELEROMETERS)
    finally:
        PROBES = saved


def test_buffers_are_reused_but_handed_out_bytes_stay_as_they_were():
    builder = StreamBuilder(PROBES, RATE)
    first = builder.messages(fake_block(0, 200, seed=1))
    copy = [(t, n, bytes(d)) for t, n, d in first]
    second = builder.messages(fake_block(200, 200, seed=2))
    assert first == copy
    assert all(a[2] != b[2] for a, b in zip(first, second) if a[0] == T.DISPLACEMENT)


def test_rclpy_serialisation_decodes_the_same_as_the_template():
    # Fast CDR and the template differ in alignment padding only (Fast CDR pads after empty
    # float64 sequences, see bag/cdr.py): both decode to the same message.
    builder = StreamBuilder(PROBES, RATE)
    block = fake_block(400, 200, seed=3)
    for (topic, _, data), (_, msg) in zip(builder.messages(block),
                                          expected(block, builder.preview_stride)):
        theirs = serialize_message(msg)
        assert deserialize_message(theirs, CLASSES[topic]) == deserialize_message(
            data, CLASSES[topic])


def test_string_message():
    text = 'sample_rate: 10000.0\nname: ümlaut\n'
    assert deserialize_message(string_message(text), String) == String(data=text)


def test_a_block_of_another_size_is_refused():
    builder = StreamBuilder(PROBES, RATE)
    with pytest.raises(ValueError, match='200 samples'):
        builder.messages(fake_block(0, 100, seed=0))


@pytest.mark.parametrize('kwargs, message', [
    ({'publish_rate': 0.0}, 'publish_rate must be a positive finite number'),
    ({'publish_rate': math.nan}, 'publish_rate must be a positive finite number'),
    ({'publish_rate': -50.0}, 'publish_rate must be a positive finite number'),
    ({'preview_rate': math.inf}, 'preview_rate must be a positive finite number'),
    ({'preview_rate': 'fast'}, 'preview_rate must be a number'),
    ({'publish_rate': 3.0}, 'must be a whole number'),
    ({'publish_rate': 1e-4}, 'more than 1000000 samples'),
])
def test_bad_rates_are_refused_with_their_name(kwargs, message):
    with pytest.raises(StreamConfigError, match=message):
        StreamBuilder(PROBES, RATE, **kwargs)


def test_blocks_above_the_simulators_default_limit_work():
    builder = StreamBuilder(PROBES, RATE, publish_rate=2.0)   # 5000 samples per block
    block = fake_block(5000, 5000, seed=4)
    assert decoded(builder.messages(block)) == expected(block, builder.preview_stride)
