"""The recorder in its own process, recording a test publisher in another: every message
exactly once, in order, read back by independent readers; clean finish on SIGTERM/SIGINT;
SIGKILL then `dualrotor bag recover`; unwritable output."""
import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from dualrotor_ros.bag.reader import open_bag
from support.bagtools import block_sequence, start_publisher
from support.recorder import sequences_mcap, start_recorder

PUBLISH_S = 3.0
DOMAINS = {'SIGTERM': 45, 'SIGINT': 46, 'SIGKILL': 47, 'unwritable': 48, 'split': 51}


def record(tmp_path, domain_id, *params):
    """Recorder + publisher run; returns (recorder process, bag dir, published counts)."""
    bag = tmp_path / 'bag'
    recorder = start_recorder(domain_id, bag, *params)
    publisher = start_publisher(domain_id, PUBLISH_S, tmp_path / 'published.json')
    try:
        _, err = publisher.communicate(timeout=60)
    finally:
        if publisher.poll() is None:
            publisher.kill()
    assert publisher.returncode == 0, err
    return recorder, bag, json.loads((tmp_path / 'published.json').read_text())


def stop(recorder, signum):
    recorder.send_signal(signum)
    out, _ = recorder.communicate(timeout=30)
    return out


def sequences_rosbags(path):
    got = {'/displacement': [], '/inner/keyphasor': []}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        connections = [c for c in reader.connections if c.topic in got]
        for c, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, c.msgtype)
            got[c.topic].append(block_sequence(msg.data.tobytes()) if c.topic ==
                                '/displacement' else msg.time_ref.sec)
    return got


@pytest.mark.parametrize('signame', ['SIGTERM', 'SIGINT'])
def test_recorder_records_everything_once_in_order(tmp_path, signame):
    recorder, bag, published = record(tmp_path, DOMAINS[signame])
    out = stop(recorder, getattr(signal, signame))
    assert recorder.returncode == 0, out
    assert 'bag finished' in out and 'Traceback' not in out
    assert '(a new file every 600 s)' in out     # the default: memory flat however long
    expected = {'/displacement': list(range(published['blocks'])),
                '/inner/keyphasor': list(range(published['keyphasor']))}
    assert published['blocks'] >= 0.9 * PUBLISH_S * 50
    (mcap_file,) = sorted(bag.glob('*.mcap'))
    assert sequences_mcap(mcap_file) == expected
    assert sequences_rosbags(bag) == expected
    assert sequences_rosbags(mcap_file) == expected
    reader = open_bag(str(bag))
    topics = reader.topics()
    assert topics['/displacement'].type == 'sensor_msgs/msg/PointCloud2'
    assert topics['/displacement'].offered_qos_profiles[0]['reliability'] == 'reliable'
    assert topics['/displacement'].type_hash.startswith('RIHS01_')
    assert reader.compression == 'zstd'
    # rosbag2 times: publish_time is the source timestamp, log_time the (later) receive time
    for m in reader.messages(['/displacement']):
        assert 0 <= m.log_time_ns - m.publish_time_ns < 1_000_000_000
    assert '/diagnostics' in topics   # the recorder's own status, 1 Hz
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'info', str(bag)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


def test_a_split_recording_loses_nothing(tmp_path):
    # the split period cut from its default 600 s to 1 s: a 3 s run gives at least three
    # standalone files that hold every message once, in order, between them
    recorder, bag, published = record(tmp_path, DOMAINS['split'], 'split_duration_s:=1.0')
    out = stop(recorder, signal.SIGINT)
    assert recorder.returncode == 0, out
    assert 'bag finished' in out and 'Traceback' not in out
    expected = {'/displacement': list(range(published['blocks'])),
                '/inner/keyphasor': list(range(published['keyphasor']))}
    files = sorted(bag.glob('*.mcap'), key=lambda p: int(p.stem.rsplit('_', 1)[1]))
    assert len(files) >= 3, files
    combined = {topic: [] for topic in expected}
    for path in files:
        for topic, got in sequences_mcap(path).items():
            combined[topic] += got
    assert combined == expected
    assert sequences_rosbags(bag) == expected


def test_sigkill_then_recover(tmp_path):
    # small chunks so several are complete when the recorder dies
    recorder, bag, published = record(tmp_path, DOMAINS['SIGKILL'], 'chunk_size:=200000')
    recorder.kill()
    recorder.communicate(timeout=30)
    with pytest.raises(Exception, match='recover'):
        open_bag(str(bag))
    out = tmp_path / 'recovered'
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'recover',
                             str(bag), '--out', str(out)], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    got = sequences_rosbags(out)
    assert got == sequences_mcap(next(out.glob('*.mcap')))
    blocks = got['/displacement']
    assert blocks == list(range(len(blocks)))   # a gap-free prefix, each block once
    # everything but the last incomplete chunk: 200 kB chunks hold >= 12 blocks of 16 kB
    assert len(blocks) >= published['blocks'] - 15, (len(blocks), published)
    keyphasors = got['/inner/keyphasor']
    assert keyphasors == list(range(len(keyphasors)))
    assert len(keyphasors) >= published['keyphasor'] - 60
    info = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'info', str(out)],
                          capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr


def test_unwritable_output_is_a_clear_error(tmp_path):
    blocker = tmp_path / 'not_a_directory'
    blocker.write_text('x')
    recorder = start_recorder(DOMAINS['unwritable'], blocker / 'bag')
    out, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 1
    assert 'recorder: error:' in out and 'not_a_directory' in out
    assert 'cannot create output directory' in out and 'Traceback' not in out
