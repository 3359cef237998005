"""The live rig and the recorder in separate processes (console scripts), 10 s of sim time at
real-time factor 1, the recorder stopped with SIGTERM; the bag read back by independent readers
(rosbags on the directory and on the bare .mcap, AnyReader with an empty typestore, the mcap
reader with CRC checks + mcap_ros2): every displacement block and keyphasor from the first
recorded one to the last is there exactly once, in order, decodes, and is contiguous in sim time.

The recorder is started first, but it subscribes only once it has seen the rig's publishers (it
adopts their QoS), so the first blocks the rig publishes may predate the subscriptions: the
checks run from the first recorded message onward."""
import math
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from dualrotor_ros.contract import topics as T
from support.recorder import TOPIC, content, read_mcap, record_live

DOMAIN = 90
RECORD_S = 10.0


def read_rosbags_raw(path):
    """rosbags.rosbag2.Reader (directory or bare .mcap): {topic: [(log ns, raw)]}, types."""
    messages = {}
    with Reader(Path(path)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, log_ns, raw in reader.messages():
            messages.setdefault(connection.topic, []).append((log_ns, bytes(raw)))
    return messages, types


def read_anyreader(path):
    """AnyReader with an empty typestore (types built from the bag's schemas):
    {topic: [(log ns, raw, content)]}."""
    messages = {}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for connection, log_ns, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, connection.msgtype)
            messages.setdefault(connection.topic, []).append(
                (log_ns, bytes(raw), content(connection.topic, msg)))
    return messages


def read_everywhere(bag):
    """Read the bag with every independent reader; check they agree message for message.
    Returns (mcap file, {topic: [content]}, {topic: (schema name, text)})."""
    (mcap_file,) = sorted(Path(bag).glob('*.mcap'))
    by_mcap, schemas, statistics = read_mcap(mcap_file)
    raw = {topic: [(t, r) for t, r, _ in items] for topic, items in by_mcap.items()}
    assert statistics == {topic: len(items) for topic, items in raw.items()}
    for path in (bag, mcap_file):
        by_rosbags, types = read_rosbags_raw(path)
        assert by_rosbags == raw, f'rosbags reads {path} differently'
        assert types == {topic: name for topic, (name, _) in schemas.items()}
    by_anyreader = read_anyreader(bag)
    assert {t: [(lt, r) for lt, r, _ in items] for t, items in by_anyreader.items()} == raw
    decoded = {topic: [c for _, _, c in items] for topic, items in by_mcap.items()}
    assert {t: [c for _, _, c in items] for t, items in by_anyreader.items()} == decoded
    return mcap_file, decoded, schemas


# -- the test --------------------------------------------------------------------------------
def test_live_rig_recording_is_complete_for_independent_readers(tmp_path):
    bag = tmp_path / 'bag'
    record_live(bag, DOMAIN, RECORD_S)
    _, got, schemas = read_everywhere(bag)

    # rig_info is transient local: recorded although published before the subscription.
    (info_msg,) = got[TOPIC[T.RIG_INFO]]
    info = yaml.safe_load(info_msg['data'])
    probes = [p['name'] for p in info['probes']]
    period_ns = round(1e9 / info['sample_rate'])
    assert info['scenario'] == 'S2' and info['sample_rate'] == 10000.0

    for topic in TOPIC.values():
        if topic in got:
            assert schemas[topic][0] == T.TYPES[topic.lstrip('/')]

    # Displacement: one block after the other, each sample once, RECORD_S s at least.
    blocks = got[TOPIC[T.DISPLACEMENT]]
    stamps = np.array([b['stamp'] for b in blocks], dtype=np.int64)
    widths = np.array([b['width'] for b in blocks], dtype=np.int64)
    steps = np.diff(stamps) - widths[:-1] * period_ns
    assert not steps.any(), f'{np.count_nonzero(steps)} gaps/repeats, first at block ' \
                            f'{np.flatnonzero(steps)[0]}'
    assert (stamps[-1] + widths[-1] * period_ns - stamps[0]) * 1e-9 >= RECORD_S
    fields = [(name, 8 * i, 8, 1) for i, name in enumerate(probes)]
    for b in blocks:
        assert b['fields'] == fields and b['frame_id'] == T.PROBE_FRAME
        assert b['height'] == 1 and not b['is_bigendian'] and b['is_dense']
        assert b['point_step'] == 8 * len(probes) == b['row_step'] // b['width']
    samples = np.concatenate([np.frombuffer(b['data'], '<f8').reshape(b['width'], -1)
                              for b in blocks])
    assert samples.shape == (widths.sum(), len(probes))
    assert np.all(np.isfinite(samples)) and np.all(np.ptp(samples, axis=0) > 0)

    # Keyphasors: one per turn, 2 pi / omega apart (1 us), none missing across the blocks.
    first_ns, end_ns = stamps[0], stamps[-1] + widths[-1] * period_ns
    for rotor in T.ROTORS:
        pulses = got[TOPIC[T.KEYPHASOR[rotor]]]
        kp = np.array([p['stamp'] for p in pulses], dtype=np.int64)
        turn_s = 2 * math.pi / info['parameters'][f'drive.{rotor}_speed']
        error = np.abs(np.diff(kp) * 1e-9 - turn_s)
        assert error.max() < 1e-6, f'{rotor}: keyphasor interval off by {error.max():.3g} s'
        # Each subscription matched on its own (up to ~0.5 s apart when discovery is slow);
        # all end at the recorder's final drain.
        assert kp[0] - first_ns < 1e9 and end_ns - kp[-1] < (turn_s + 0.1) * 1e9
        assert all(p['frame_id'] == T.KEYPHASOR_FRAME[rotor] and p['time_ref'] == p['stamp']
                   and p['source'] == T.KEYPHASOR_SOURCE[rotor] for p in pulses)

    # Preview and joint states: every preview_stride-th sample, none missing.
    stride_ns = info['preview_stride'] * period_ns
    for topic in (TOPIC[T.DISPLACEMENT_PREVIEW], TOPIC[T.JOINT_STATES]):
        assert set(np.diff([m['stamp'] for m in got[topic]])) == {stride_ns}, topic
