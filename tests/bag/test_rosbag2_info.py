"""`dualrotor bag info` on bags written the way rosbag2 writes them (tests/support/rosbag2_bags.py
rebuilds rosbag2's own test bags): right counts, topic and service listing, warnings named,
exit 0; `--strict` keeps the strict verdict; metadata versions 4-9 read, a newer one refused."""
import re
import subprocess
import sys

import pytest
from support.bagtools import REPO
from support.rosbag2_bags import LIKE, Topic, build, qos_for_version, string_message, write_rosbag2

from dualrotor_ros.bag import BagError
from dualrotor_ros.bag.qos import qos_dict
from dualrotor_ros.bag.reader import open_bag

TOPIC_LINE = re.compile(r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: cdr')
SERVICE_LINE = re.compile(r'Service: (\S+) \| Type: (\S+) \| Event Count: (\d+) \| '
                          r'Serialization Format: cdr')
# The deviations of two of rosbag2's bags: warnings by default, errors with --strict.
WARNINGS = {
    'bag_with_topics_and_service_events': [
        'channel 5 (/events/write_split, 0 messages) is only in the summary section',
        'schema 3 (rosbag2_interfaces/msg/WriteSplitEvent) is only in the summary section'],
    'convert_a': ['statistics start/end times (1000000, 100000000 ns) differ from the messages '
                  '(0, 100000000 ns)'],
}


def bag_info(*args):
    return subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'bag', 'info', *args],
                          capture_output=True, text=True, timeout=60, cwd=REPO)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    parent = tmp_path_factory.mktemp('rosbag2')
    return {name: build(name, parent) for name in LIKE}


@pytest.mark.parametrize('name', sorted(LIKE))
def test_info_counts_names_and_warnings(bags, name):
    _, topics, services = LIKE[name]
    result = bag_info(bags[name])
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    listed = {m[0]: int(m[2]) for m in TOPIC_LINE.findall(result.stdout)}
    assert listed == topics
    assert {m[0]: (m[1], int(m[2])) for m in SERVICE_LINE.findall(result.stdout)} == services
    # Messages counts topics only; service events are counted per service, as rosbag2 does.
    assert re.search(rf'^Messages: +{sum(topics.values())}$', result.stdout, re.M)
    assert re.search(rf'^Service: +{len(services)}$', result.stdout, re.M)
    warnings = [line for line in result.stderr.splitlines() if line.startswith('warning: ')]
    assert len(warnings) == len(WARNINGS.get(name, []))
    for expected, line in zip(WARNINGS.get(name, []), warnings):
        assert expected in line
    assert 'Valid: CRCs, chunk index and statistics checked' in result.stdout
    assert '(default mode: warnings pass; --strict counts them as errors)' in result.stdout


@pytest.mark.parametrize('name', sorted(LIKE))
def test_strict_mode_keeps_the_strict_verdict(bags, name):
    result = bag_info('--strict', bags[name])
    if name in WARNINGS:
        assert result.returncode == 1
        assert f'INVALID bag {bags[name]} (strict mode: warnings count as errors): ' \
               f'{len(WARNINGS[name])} problem(s):' in result.stderr
        for expected in WARNINGS[name]:
            assert expected in result.stderr
    else:
        assert result.returncode == 0, result.stderr
        assert '(strict mode: warnings count as errors)' in result.stdout
    assert 'Traceback' not in result.stderr


def test_split_files_and_distro(bags):
    bag = open_bag(bags['wbag'])
    assert [f.rsplit('/', 1)[1] for f in bag.files] == [f'wbag_{i}.mcap' for i in range(5)]
    assert bag.message_count == 6074 and bag.ros_distro == ''
    assert sum(1 for _ in bag.messages()) == 6074
    times = [m.log_time_ns for m in bag.messages()]
    assert times == sorted(times) and times[0] == 1000 and times[-1] == 2998


LATCHED = qos_dict('keep_last', 1, 'reliable', 'transient_local')
SENSOR = qos_dict('keep_last', 5, 'best_effort', 'volatile')


def versioned_bag(tmp_path, version):
    directory = str(tmp_path / f'v{version}')
    topics = [Topic('/rig/rig_info', 'std_msgs/msg/String', [LATCHED]),
              Topic('/rig/note', 'std_msgs/msg/String', [SENSOR])]
    messages = [('/rig/rig_info', 10, string_message('sample_rate: 1000')),
                ('/rig/note', 20, string_message('a')), ('/rig/note', 30, string_message('b'))]
    write_rosbag2(directory, version, topics, messages, ros_distro='jazzy')
    return directory


@pytest.mark.parametrize('version', [4, 5, 6, 7, 8, 9])
def test_metadata_versions_4_to_9(tmp_path, version):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from dualrotor_ros.nodes.bag_ros import publisher_qos
    bag = open_bag(versioned_bag(tmp_path, version))
    assert bag.metadata_version == version
    topics = bag.topics()
    assert {n: t.message_count for n, t in topics.items()} == {'/rig/rig_info': 1, '/rig/note': 2}
    assert bag.ros_distro == ('jazzy' if version >= 8 else '')
    # integer enums (v4-v8) and strings (v9) give the same playback QoS
    latched = publisher_qos(topics['/rig/rig_info'].offered_qos_profiles, 10)
    sensor = publisher_qos(topics['/rig/note'].offered_qos_profiles, 10)
    assert (latched.reliability, latched.durability) == \
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert (sensor.reliability, sensor.durability) == \
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    notes = [m.data for m in bag.messages('/rig/note')]
    assert notes == [string_message('a'), string_message('b')]


def test_newer_metadata_version_is_a_clear_error(tmp_path):
    directory = versioned_bag(tmp_path, 9)
    meta = f'{directory}/metadata.yaml'
    text = open(meta).read()
    open(meta, 'w').write(text.replace('version: 9', 'version: 10', 1))
    with pytest.raises(BagError, match=r'metadata version 10 is newer than this reader knows '
                                       r'\(rosbag2 metadata versions 4-9\)'):
        open_bag(directory)
    result = bag_info(directory)
    assert result.returncode == 1 and 'Traceback' not in result.stderr
    assert result.stderr.count('\n') == 1 and 'metadata version 10 is newer' in result.stderr


def test_foxy_infinite_durations_play_back_as_infinite():
    from dualrotor_ros.nodes.bag_ros import publisher_qos
    infinite = publisher_qos([qos_dict()], 10).deadline.nanoseconds
    for sec, nsec in ((2147483647, 4294967295), (2147483647, 2147483647),
                      (9223372036, 854775807)):
        qos = qos_dict(deadline={'sec': sec, 'nsec': nsec}, lifespan={'sec': sec, 'nsec': nsec})
        played = publisher_qos(qos_for_version([qos], 4), 10)
        assert played.deadline.nanoseconds == played.lifespan.nanoseconds == infinite
    lifespan = qos_dict(lifespan={'sec': 10, 'nsec': 0})
    assert publisher_qos([lifespan], 10).lifespan.nanoseconds == 10 * 10**9
