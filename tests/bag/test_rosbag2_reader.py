"""The bag reader on bags rebuilt as rosbag2 wrote its own test bags
(tests/support/rosbag2_bags.py): QoS from the channels or, where a channel has none, from
metadata.yaml; times and counts from the files, not from a metadata.yaml that disagrees; the last
rosbag2 record of a bare file; service events decoded from the .srv schema rosbag2 stores; the
test types' full schemas."""
import os

import pytest
from support.rosbag2_bags import (BASIC_TYPES_SRV, FOXY_INFINITE, LIKE, PRIMITIVES, SERVICE_BAG,
                                  build, service_event_cdr, service_events, wbag_messages)

from dualrotor_ros import compat
from dualrotor_ros.bag import msgdefs
from dualrotor_ros.bag.reader import open_bag


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    parent = tmp_path_factory.mktemp('rosbag2_reader')
    return {name: build(name, parent) for name in LIKE}


def test_qos_from_metadata_yaml_where_the_channel_has_none(bags):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from dualrotor_ros.nodes.bag_ros import publisher_qos
    topics = open_bag(bags['convert_a']).topics()
    offered = topics['a_empty'].offered_qos_profiles
    assert [(p['history'], p['depth'], p['reliability'], p['durability']) for p in offered] == \
        [(1, 1, 1, 1), (1, 2, 2, 1)]
    assert [p['depth'] for p in topics['b_basictypes'].offered_qos_profiles] == [1]
    played = publisher_qos(offered, 10)   # rosbag2's player takes the first offer
    assert (played.reliability, played.durability) == \
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    # no QoS anywhere: nothing offered, the player's defaults apply
    assert open_bag(bags['test_bag_for_seek']).topics()['topic1'].offered_qos_profiles == []


def test_channel_qos_wins_and_rosout_keeps_its_lifespan(bags):
    from dualrotor_ros.nodes.bag_ros import publisher_qos
    from dualrotor_ros.bag.qos import qos_dict
    topics = open_bag(bags['talker']).topics()
    rosout = topics['/rosout'].offered_qos_profiles[0]
    assert rosout['lifespan'] == {'sec': 10, 'nsec': 0}
    assert rosout['deadline'] == FOXY_INFINITE   # the channel's, not metadata.yaml's zeros
    played = publisher_qos(topics['/rosout'].offered_qos_profiles, 10)
    assert played.lifespan.nanoseconds == 10 * 10**9
    assert played.deadline.nanoseconds == publisher_qos([qos_dict()], 10).deadline.nanoseconds


def test_times_and_counts_come_from_the_files(bags):
    bag = open_bag(bags['wbag'])
    assert bag.metadata['starting_time']['nanoseconds_since_epoch'] == 2623   # disagrees
    assert (bag.start_time_ns, bag.end_time_ns, bag.message_count) == (1000, 2998, 6074)
    messages = list(bag.messages())
    times = [m.log_time_ns for m in messages]
    assert times == sorted(times)
    # within a topic the recorded order is kept, also where log times are equal and across splits
    expected = {}
    for topic, _, text in wbag_messages():
        expected.setdefault(topic, []).append(text)
    got = {}
    for topic, _, msg in bag.decoded():
        got.setdefault(topic, []).append(msg.data)
    assert got == expected


def test_a_bare_file_uses_its_last_rosbag2_record(bags):
    bag = open_bag(os.path.join(bags[SERVICE_BAG], f'{SERVICE_BAG}.mcap'))
    assert bag.metadata['message_count'] == 10 and bag.metadata_version == 8
    assert {t.name: t.message_count for t in bag.topics().values()}['/test_service1/'
                                                                    '_service_event'] == 4
    assert all(t.type_hash.startswith('RIHS01_') for t in bag.topics().values())


def _request_fields(message):
    return {name: getattr(message, name) for name in ('int32_value', 'string_value')}


def test_service_events_decode_from_the_srv_schema(bags):
    bag = open_bag(bags[SERVICE_BAG])
    recorded = [(t, e) for _, t, e in service_events()]
    decoded = [(t, msg) for topic, t, msg in bag.decoded() if topic.endswith('/_service_event')]
    assert len(decoded) == len(recorded) == 8
    for (t, event), (log_ns, msg) in zip(recorded, decoded):
        assert log_ns == t
        info = msg.info
        assert (info.event_type, info.sequence_number) == (event['event_type'],
                                                           event['sequence_number'])
        assert (info.stamp.sec, info.stamp.nanosec) == divmod(event['stamp_ns'], 10**9)
        assert bytes(b % 256 for b in info.client_gid) == event['client_gid']
        for part in ('request', 'response'):
            values = event.get(part)
            got = getattr(msg, part)
            assert len(got) == (0 if values is None else 1)
            if values is not None:
                assert _request_fields(got[0]) == values
                assert got[0].float64_value == 0.0 and got[0].bool_value is False


def test_jazzy_srv_schema_form_decodes_alike():
    """Jazzy's writer puts an `SRV:` header on the .srv text and appends `MSG:` sections."""
    jazzy = ('=' * 80 + '\nSRV: test_msgs/srv/BasicTypes\n' + BASIC_TYPES_SRV)
    data = service_event_cdr(0, 5 * 10**9 + 7, bytes(range(16)), 3,
                             request={'int32_value': -4, 'string_value': 'x'})
    for text in (BASIC_TYPES_SRV, jazzy):
        name, definition = msgdefs.service_event_definition('test_msgs/srv/BasicTypes_Event',
                                                            text)
        msg = compat.cdr_decoders(name, definition)[name](data)
        assert msg.info.sequence_number == 3 and msg.info.stamp.nanosec == 7
        assert _request_fields(msg.request[0]) == {'int32_value': -4, 'string_value': 'x'}
        assert msg.response == []
        assert [f for f in dir(msg.request[0]) if f.endswith('_value')] == \
            sorted([f'{t}_value' for t in PRIMITIVES] + ['string_value'])


def test_test_types_decode_from_their_stored_schemas(bags):
    arrays = [msg for _, _, msg in open_bag(bags['cdr_test']).decoded('/array_topic')]
    assert len(arrays) == 4
    for msg in arrays:
        assert msg.string_values == ['Complex Hello1', 'Complex Hello2', 'Complex Hello3']
        assert len(msg.constants_values) == 3 and msg.alignment_check == 0
        assert msg.uint64_values_default == [0, 1, 18446744073709551615]
        assert msg.defaults_values[2].int64_value == -40000000
    empty = [msg for _, _, msg in open_bag(bags['convert_a']).decoded('a_empty')]
    assert len(empty) == 100
    seek = [msg.int32_value for _, _, msg in open_bag(bags['test_bag_for_seek']).decoded()]
    assert seek == [1, 2, 3, 4, 5]
