"""BagWriter output read back by independent readers: rosbags (directory, bare file, AnyReader
with an empty typestore) and mcap with CRC validation + mcap_ros2 decoding."""
import gc
import os
import tracemalloc
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from support.bagtools import SAMPLES_PER_BLOCK, block_sequence, write_test_bag
from dualrotor_ros.bag import BagError, msgdefs
from dualrotor_ros.bag.reader import open_bag
from dualrotor_ros.bag.writer import BagWriter

N_BLOCKS = 120
EXPECTED = [('/displacement', i) for i in range(N_BLOCKS)]
EXPECTED_KEYPHASOR = [('/inner/keyphasor', i) for i in range(N_BLOCKS)]


def sequences(pairs):
    """[(topic, decoded msg)] -> [(topic, sequence)] per our test-bag convention."""
    out = []
    for topic, msg in pairs:
        out.append((topic, block_sequence(msg.data) if topic == '/displacement'
                    else msg.time_ref.sec))
    return out


def interleaved():
    out = []
    for i in range(N_BLOCKS):
        out += [('/displacement', i), ('/inner/keyphasor', i)]
    return out


def read_mcap(path):
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        return header, [(c.topic, m) for _, c, _, m in reader.iter_decoded_messages()]


def read_rosbags(path):
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        return [(c.topic, reader.deserialize(raw, c.msgtype))
                for c, _, raw in reader.messages()]


@pytest.mark.parametrize('compression', ['none', 'lz4', 'zstd'])
def test_independent_readers_see_every_message_once_in_order(tmp_path, compression):
    bag = tmp_path / 'bag'
    writer = write_test_bag(str(bag), N_BLOCKS, compression=compression, chunk_size=64 * 1024)
    (mcap_file,) = writer.files
    header, decoded = read_mcap(mcap_file)
    assert header.profile == 'ros2'
    assert sequences(decoded) == interleaved()
    assert sequences(read_rosbags(bag)) == interleaved()
    assert sequences(read_rosbags(os.path.abspath(mcap_file))) == interleaved()
    for path in (bag, mcap_file):
        with Reader(Path(path)) as reader:
            assert {c.topic: c.msgcount for c in reader.connections} == \
                {'/displacement': N_BLOCKS, '/inner/keyphasor': N_BLOCKS}
            qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
            assert qos['/inner/keyphasor'][0].reliability.name == 'BEST_EFFORT'
    ours = open_bag(str(bag))
    assert ours.compression == compression
    assert [(t, block_sequence(m.data) if t == '/displacement' else m.time_ref.sec)
            for t, _, m in ours.decoded()] == interleaved()


def test_schemas_channels_and_rosbag2_record(tmp_path):
    writer = write_test_bag(str(tmp_path / 'bag'), 5)
    with open(writer.files[0], 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = [m for m in reader.iter_metadata()]
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {'sensor_msgs/msg/PointCloud2', 'sensor_msgs/msg/TimeReference'}
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    assert schemas['sensor_msgs/msg/PointCloud2'].data.decode() == \
        msgdefs.schema_text('sensor_msgs/msg/PointCloud2')
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert list(profiles[0]) == ['history', 'depth', 'reliability', 'durability', 'deadline',
                                     'lifespan', 'liveliness', 'liveliness_lease_duration',
                                     'avoid_ros_namespace_conventions']
    assert [m.name for m in metadata] == ['rosbag2', 'rosbag2']   # at open and at close
    final = yaml.safe_load(metadata[-1].metadata['serialized_metadata'])
    assert final['message_count'] == 10 and final['version'] == 9
    assert summary.statistics.message_count == 10 and summary.chunk_indexes


def test_metadata_yaml_v9_has_every_field(tmp_path):
    writer = write_test_bag(str(tmp_path / 'bag'), 30)
    with open(tmp_path / 'bag' / 'metadata.yaml') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 60 and info['ros_distro'] == 'jazzy'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_700_000_000_000_000_000
    assert info['duration']['nanoseconds'] == 29 * 20_000_000 + 10_000_000
    topic = info['topics_with_message_count'][0]
    assert topic['message_count'] == 30
    meta = topic['topic_metadata']
    assert meta['type'] == 'sensor_msgs/msg/PointCloud2' and meta['serialization_format'] == 'cdr'
    assert isinstance(meta['offered_qos_profiles'], list)   # v9: a list, not a YAML string
    assert meta['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert meta['type_description_hash'] == msgdefs.type_hash('sensor_msgs/msg/PointCloud2')
    assert info['files'] == [{'path': 'bag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': info['starting_time'][
                                  'nanoseconds_since_epoch']},
                              'duration': info['duration'], 'message_count': 60}]
    assert writer.message_count == 60


def test_split_by_size_gives_standalone_files(tmp_path):
    bag = tmp_path / 'bag'
    # Test data compresses very well: split on uncompressed chunks for predictable sizes.
    writer = write_test_bag(str(bag), N_BLOCKS, compression='none', chunk_size=40_000,
                            split_size_bytes=300_000)
    assert len(writer.files) >= 3
    assert [os.path.basename(f) for f in writer.files] == \
        [f'bag_{i}.mcap' for i in range(len(writer.files))]
    combined = []
    for path in writer.files:   # each file has its own schemas and channels
        _, decoded = read_mcap(path)
        assert decoded
        combined += sequences(decoded)
    assert combined == interleaved()
    assert sequences(read_rosbags(bag)) == interleaved()
    with open(bag / 'metadata.yaml') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert [f['path'] for f in info['files']] == info['relative_file_paths']
    assert sum(f['message_count'] for f in info['files']) == 2 * N_BLOCKS
    reader = open_bag(str(bag))
    assert reader.message_count == 2 * N_BLOCKS and len(reader.files) == len(writer.files)
    assert [m.topic for m in reader.messages()] == [t for t, _ in interleaved()]


def test_split_by_duration(tmp_path):
    writer = write_test_bag(str(tmp_path / 'bag'), 100, split_duration_s=0.5)
    assert len(writer.files) == 4   # 2 s of blocks at 20 ms, a new file every 0.5 s
    reader = open_bag(str(tmp_path / 'bag'))
    assert reader.message_count == 200
    assert [f.statistics.message_count for f in reader.file_infos] == [50, 50, 50, 50]


def index_memory_bytes(tmp_path, name, split_duration_s):
    """Python memory a writer holds after 60 s of 2 kB messages at 100 Hz in 2 kB chunks (one
    chunk per message, so 6000 chunk indexes), measured by tracemalloc."""
    writer = BagWriter(str(tmp_path / name), compression='none', chunk_size=2000,
                       split_duration_s=split_duration_s)
    writer.add_topic('/a', 'std_msgs/msg/String', schema_text='string data\n')
    payload = bytes(2000)
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for i in range(6000):
            writer.write('/a', payload, 1_700_000_000_000_000_000 + i * 10_000_000)
        gc.collect()
        held = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
        writer.close()
    return held, writer.split_count


def test_a_split_bag_holds_only_the_open_files_index(tmp_path):
    # The index of a file grows with its chunks until the file is finished; a finished file's
    # index must be let go, so a writer splitting every 10 s holds about a sixth of what one
    # 60 s file holds (at most a third here, leaving room for the writer's fixed costs).
    whole, splits = index_memory_bytes(tmp_path, 'whole', None)
    split, split_count = index_memory_bytes(tmp_path, 'split', 10.0)
    assert splits == 0 and split_count == 5
    assert whole > 6000 * 100        # the index is there to be let go (over 100 B a chunk)
    assert split < whole / 3, (split, whole)


def test_decoded_attribute_access(tmp_path):
    write_test_bag(str(tmp_path / 'bag'), 3)
    topic, log_time, msg = next(open_bag(str(tmp_path / 'bag')).decoded(['/displacement']))
    assert topic == '/displacement' and log_time == 1_700_000_000_000_000_000
    assert msg.header.frame_id == 'rig' and msg.width == SAMPLES_PER_BLOCK
    assert isinstance(msg.data, bytes) and len(msg.data) == SAMPLES_PER_BLOCK * 80
    assert [f.name for f in msg.fields][:2] == ['x_0', 'y_0']


def test_writer_refuses_non_empty_or_unwritable_directory(tmp_path):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    with pytest.raises(BagError, match='not empty'):
        BagWriter(str(tmp_path / 'full'))
    # A regular file where a parent directory should be: fails even for root.
    blocker = tmp_path / 'blocker'
    blocker.write_text('x')
    with pytest.raises(BagError, match='blocker.*cannot create output directory'):
        BagWriter(str(blocker / 'bag'))
