"""The rosbag2 test bags rebuilt by tests/support/rosbag2_bags.py, read back by independent
readers and checked against what rosbag2 wrote."""
import os

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from rosbags.rosbag2 import Reader as RosbagsReader

from dualrotor_ros.bag.qos import qos_dict
from support.rosbag2_bags import (FILES, FOXY_INFINITE, FOXY_ZERO, LIKE, SERVICE_BAG,
                                  WBAG_TOPICS, WBAG_YAML_ORDER, Topic, build,
                                  log_times, metadata, profile, qos_string, qos_text, records,
                                  summary, yaml_metadata)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    parent = tmp_path_factory.mktemp('rosbag2_like')
    return {name: build(name, parent) for name in LIKE}


# rosbags keeps only messages whose channel matches metadata.yaml's QoS string: none of talker
# (channel durations differ) and convert_a (empty channel QoS), as with rosbag2's originals.
ROSBAGS_READS_NOTHING = ('talker', 'convert_a')


def test_independent_readers_open_every_bag(bags):
    for name, (_, expected, services) in LIKE.items():
        directory = bags[name]
        with_messages = {t: c for t, c in expected.items() if c}
        with_messages.update({s + '/_service_event': n for s, (_, n) in services.items()})
        counts = {}
        for f in FILES[name]:
            with open(os.path.join(directory, f), 'rb') as stream:
                for _, channel, _ in make_reader(stream).iter_messages():
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert counts == with_messages, name
        with RosbagsReader(directory) as reader:   # reads metadata.yaml v4-v8 as rosbag2 does
            listed = {c.topic: c.msgcount for c in reader.connections}
            assert {t: listed.get(t, 0) for t in with_messages} == with_messages, name
            read = sum(1 for _ in reader.messages())
        assert read == (0 if name in ROSBAGS_READS_NOTHING else sum(with_messages.values())), name


def test_file_names_are_the_originals(bags):
    for name, files in FILES.items():
        assert sorted(os.listdir(bags[name])) == sorted(files + ['metadata.yaml']), name
        assert yaml_metadata(bags[name])['relative_file_paths'] == files, name


def test_wbag_counts_shared_times_schemas_and_metadata(bags):
    directory = bags['wbag']
    per_file = [[m for m in records(os.path.join(directory, f)) if isinstance(m, Message)]
                for f in FILES['wbag']]
    assert [len(p) for p in per_file] == [1246, 1240, 1240, 1240, 1108]
    times = log_times(directory, 'wbag')
    assert len(times) == 6074 and (min(times), max(times)) == (1000, 2998)
    assert len(set(times)) < len(times) / 2           # several messages per nanosecond
    assert any(a[-1].log_time == b[0].log_time for a, b in zip(per_file, per_file[1:]))
    meta = yaml_metadata(directory)
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in meta['topics_with_message_count']}
    assert sum(counts.values()) == meta['message_count'] == 6074
    assert (min(counts.values()), max(counts.values())) == (726, 804)
    assert (meta['starting_time']['nanoseconds_since_epoch'],
            meta['duration']['nanoseconds']) == (2623, 411)
    for index, f in enumerate(FILES['wbag']):
        s = summary(os.path.join(directory, f))
        assert len(s.schemas) == len(s.channels) == 8
        assert {c.schema_id for c in s.channels.values()} == set(s.schemas)
        assert {sc.name for sc in s.schemas.values()} == {'std_msgs/msg/String'}
        order = [c.topic for c in sorted(s.channels.values(), key=lambda c: c.id)]
        assert order == (list(WBAG_TOPICS) if index == 0 else list(WBAG_YAML_ORDER))
        assert all(c.metadata['offered_qos_profiles'] == '' for c in s.channels.values())


def test_convert_a_qos_schema_and_statistics(bags):
    directory = bags['convert_a']
    path = os.path.join(directory, 'rewriter_a_0.mcap')
    s = summary(path)
    assert {c.topic: c.metadata for c in s.channels.values()} == {
        'a_empty': {'offered_qos_profiles': ''}, 'b_basictypes': {'offered_qos_profiles': ''}}
    assert {sc.name: len(sc.data) for sc in s.schemas.values()} == {
        'test_msgs/msg/Empty': 0, 'test_msgs/msg/BasicTypes': 240}
    offered = {e['topic_metadata']['name']: yaml.safe_load(e['topic_metadata'][
        'offered_qos_profiles']) for e in yaml_metadata(directory)['topics_with_message_count']}
    assert [(p['depth'], p['reliability'], p['durability']) for p in offered['a_empty']] == \
        [(1, 1, 1), (2, 2, 1)]
    assert len(offered['b_basictypes']) == 1
    times = log_times(directory, 'convert_a')
    assert (min(times), max(times)) == (0, 100_000_000)
    assert (s.statistics.message_start_time, s.statistics.message_end_time) == \
        (1_000_000, 100_000_000)


def test_cdr_test_arrays_schema_and_qos(bags):
    s = summary(os.path.join(bags['cdr_test'], 'cdr_test_0.mcap'))
    schemas = {sc.name: sc.data.decode() for sc in s.schemas.values()}
    arrays = schemas['test_msgs/msg/Arrays']
    assert len(arrays.encode()) == 2462
    assert [line for line in arrays.splitlines() if line.startswith('MSG: ')] == [
        'MSG: test_msgs/BasicTypes', 'MSG: test_msgs/Constants', 'MSG: test_msgs/Defaults']
    for channel in s.channels.values():
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert len(qos) == 1 and channel.metadata['topic_type_hash'] == ''
        assert (qos[0]['history'], qos[0]['reliability'], qos[0]['durability']) == (3, 1, 1)
        assert qos[0]['depth'] == {'/test_topic': 3, '/array_topic': 4}[channel.topic]
    sizes = {m.channel_id: len(m.data) for m in records(
        os.path.join(bags['cdr_test'], 'cdr_test_0.mcap')) if isinstance(m, Message)}
    assert sizes == {1: 52, 2: 696}   # the originals' message sizes


def test_service_bag_qos_hashes_records_and_registration(bags):
    directory = bags[SERVICE_BAG]
    path = os.path.join(directory, f'{SERVICE_BAG}.mcap')
    s = summary(path)
    for channel in s.channels.values():
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        durability = 1 if channel.topic.endswith('/_service_event') else 2
        assert qos[0]['durability'] == durability, channel.topic
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        assert len(channel.metadata['topic_type_hash']) == len('RIHS01_') + 64
    for entry in yaml_metadata(directory)['topics_with_message_count']:
        assert entry['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    data = records(path)
    rosbag2 = [yaml.safe_load(r.metadata['serialized_metadata']) for r in data
               if isinstance(r, Metadata) and r.name == 'rosbag2']
    assert [m['message_count'] for m in rosbag2] == [0, 10]
    assert isinstance(data[1], Metadata)   # the first one before any chunk
    # every schema and channel of the data section comes right before its first message
    first_message = {}
    for i, r in enumerate(data):
        if isinstance(r, Message):
            first_message.setdefault(r.channel_id, i)
    channels = {r.id: i for i, r in enumerate(data) if isinstance(r, Channel)}
    assert set(channels) == {1, 2, 3, 4}
    assert all(first_message[c] == i + 1 for c, i in channels.items())
    assert list(channels) != sorted(channels)   # written in first-message order, not id order
    schema_at = {r.id: i for i, r in enumerate(data) if isinstance(r, Schema)}
    assert set(schema_at) == {1, 2}
    assert all(isinstance(data[i + 1], Channel) for i in schema_at.values())
    assert s.channels[5].topic == '/events/write_split' and 3 in s.schemas
    assert (s.statistics.channel_count, s.statistics.schema_count) == (4, 2)
    assert '\n---\n' in s.schemas[2].data.decode()   # the event schema is the .srv text


def test_talker_qos_forms_and_rosout_lifespan(bags):
    directory = bags['talker']
    channels = {c.topic: yaml.safe_load(c.metadata['offered_qos_profiles'])[0]
                for c in summary(os.path.join(directory, 'talker.mcap')).channels.values()}
    stored = {e['topic_metadata']['name']: yaml.safe_load(e['topic_metadata'][
        'offered_qos_profiles'])[0] for e in yaml_metadata(directory)['topics_with_message_count']}
    for name in ('/topic', '/rosout', '/parameter_events'):
        assert channels[name]['deadline'] == FOXY_INFINITE and stored[name]['deadline'] == \
            FOXY_ZERO
    assert channels['/rosout']['lifespan'] == stored['/rosout']['lifespan'] == \
        {'sec': 10, 'nsec': 0}
    assert channels['/rosout']['durability'] == 1 and channels['/topic']['durability'] == 2


def test_qos_forms_by_version():
    profile_ = qos_dict('keep_last', 5, 'best_effort', 'transient_local')
    old = yaml.safe_load(qos_string([profile_], 8))[0]
    assert (old['history'], old['reliability'], old['durability'], old['liveliness']) == \
        (1, 2, 1, 1)
    new = yaml.safe_load(qos_string([profile_], 9))[0]
    assert (new['reliability'], new['durability']) == ('best_effort', 'transient_local')
    assert isinstance(metadata(9, 'b', [Topic('/x', 'std_msgs/msg/String', [profile_])], {}, [])[
        'topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'], list)
    # rosbag2's string form parses to the same profile
    assert yaml.safe_load(qos_text([profile()])) == [profile()]
