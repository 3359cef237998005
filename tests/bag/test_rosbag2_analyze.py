"""`dualrotor analyze` on a rig recording made by `ros2 bag record`: topics under the rig's
namespace (/rig/displacement, ...), QoS as rosbag2 stores it (metadata v9: string enums and a
list in metadata.yaml; v8 and older: integer enums in a YAML string), receive (wall-clock) log
times. The content comes from the project's synthetic writer, read back with the mcap reader
and rewritten the way rosbag2 writes it; acceleration and faults are added as the rig publishes
them. A bag without the rig's topics gives one line."""
import subprocess
import sys

import numpy as np
import pytest
import yaml
from support.bagtools import REPO
from mcap.reader import make_reader
from support.rosbag2_bags import Topic, build, encode, write_rosbag2

from dualrotor_ros.contract import topics as T
from dualrotor_ros.analysis import AnalysisError, load_recording
from support.synthetic import synthetic_signals, write_bag
from dualrotor_ros.bag.qos import qos_dict

FS = 2000.0
BLOCK = 100
T0_S = 100.0                       # sim time of the first sample
EPOCH_NS = 1_765_000_000_000_000_000   # wall clock of the recording host at sim time 0
NAMESPACE = '/rig/'
ACCELEROMETERS = ('pedestal_1_x', 'pedestal_1_y', 'pedestal_2_x')
QOS = {
    T.DISPLACEMENT: [qos_dict('keep_last', 100, 'reliable', 'volatile')],
    T.RIG_INFO: [qos_dict('keep_last', 1, 'reliable', 'transient_local')],
    T.FAULTS: [qos_dict('keep_last', 1, 'reliable', 'transient_local')],
    T.KEYPHASOR['inner']: [qos_dict('keep_last', 10, 'best_effort', 'volatile')],
    T.KEYPHASOR['outer']: [qos_dict('keep_last', 10, 'best_effort', 'volatile')],
    T.ACCELERATION: [qos_dict('keep_last', 100, 'best_effort', 'volatile')],
}
FAULT_TIMES_S = (0.5, 0.8)   # after the first sample


def accelerations(t):
    return {n: (k + 1) * np.sin(2 * np.pi * 50.0 * t + k) for k, n in enumerate(ACCELEROMETERS)}


def fault_text(k):
    return yaml.safe_dump({'schema': 'dualrotor_ros/faults', 'version': 1,
                           'active': ['bearing_3.outer_race_defect_depth'] if k else [],
                           'state': {'bearing_3.outer_race_defect_depth': 2e-6 * k},
                           'changes': [{'time_s': T0_S + FAULT_TIMES_S[k],
                                        'parameter': 'bearing_3.outer_race_defect_depth',
                                        'previous': 2e-6 * (k - 1) if k else 0.0,
                                        'new': 2e-6 * k}]})


def rig_messages(tmp_path):
    """(topic, log ns, CDR) of a 1 s synthetic rig run plus acceleration and faults, and the
    arrays they hold."""
    t, sig, kps, speeds = synthetic_signals(duration=1.0, fs=FS)
    source = tmp_path / 'project_bag'
    write_bag(source, t, sig, kps, speeds, fs=FS, block=BLOCK, t0_s=T0_S)
    messages = []
    for f in sorted(source.glob('*.mcap')):
        with open(f, 'rb') as stream:
            for _, channel, message in make_reader(stream).iter_messages():
                messages.append((channel.topic, message.log_time, message.data))
    acc = accelerations(t)
    layout = T.PointCloudLayout(ACCELEROMETERS)
    data = np.column_stack([acc[n] for n in ACCELEROMETERS])
    for i0 in range(0, len(t), BLOCK):
        chunk = data[i0:i0 + BLOCK]
        sec, nsec = T.split_stamp(T0_S + t[i0])
        messages.append((T.ACCELERATION, int(round((T0_S + t[i0] + BLOCK / FS) * 1e9)), encode(
            T.TYPES[T.ACCELERATION], {
                'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': 'rig'},
                'height': 1, 'width': len(chunk),
                'fields': [{'name': n, 'offset': o, 'datatype': d, 'count': c}
                           for n, o, d, c in layout.fields()],
                'is_bigendian': False, 'point_step': layout.point_step,
                'row_step': layout.point_step * len(chunk), 'data': layout.pack(chunk),
                'is_dense': True})))
    for k, at in enumerate(FAULT_TIMES_S):
        messages.append((T.FAULTS, int(round((T0_S + at) * 1e9)),
                         encode(T.TYPES[T.FAULTS], {'data': fault_text(k)})))
    messages.sort(key=lambda m: m[1])
    # rosbag2 logs the receive time on the host's wall clock
    return [(NAMESPACE + topic, EPOCH_NS + log, data) for topic, log, data in messages], \
        (t, sig, kps, acc)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('rosbag2_rig')
    messages, arrays = rig_messages(tmp)
    names = sorted({m[0] for m in messages})
    bags = {}
    for version in (5, 8, 9):
        topics = [Topic(n, T.TYPES[n[len(NAMESPACE):]],
                        QOS.get(n[len(NAMESPACE):], [qos_dict('keep_last', 10)])) for n in names]
        bags[version] = str(tmp / f'rig_v{version}')
        write_rosbag2(bags[version], version, topics, messages, files=2 if version == 9 else 1)
    return bags, arrays


@pytest.mark.parametrize('version', [5, 8, 9])
def test_rig_topics_found_under_the_namespace(recorded, version):
    bags, (t, sig, kps, acc) = recorded
    rec = load_recording(bags[version])
    assert rec.fs == FS and rec.n == len(t) and rec.gaps == []
    assert rec.probe_names == list(sig)
    for name, x in sig.items():
        np.testing.assert_array_equal(rec.probe(name), x)
    np.testing.assert_allclose(rec.keyphasors['inner'], kps['inner'], atol=1e-9)
    assert rec.rig_info['sample_rate'] == FS
    # acceleration: the same contiguous samples, named by their fields
    assert rec.accelerometer_names == list(ACCELEROMETERS)
    assert rec.acceleration_fs == FS and rec.acceleration_t_start == 0.0
    for name, a in acc.items():
        np.testing.assert_array_equal(rec.accelerometer(name), a)
    # faults: wall-clock log times mapped onto the stamps' timebase
    assert [round(ts, 9) for ts, _ in rec.faults] == list(FAULT_TIMES_S)
    assert [d['state']['bearing_3.outer_race_defect_depth'] for _, d in rec.faults] == \
        [0.0, 2e-6]


def test_analyze_cli_on_the_rosbag2_recording(recorded, tmp_path):
    bags, _ = recorded
    out = tmp_path / 'analysis'
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'analyze', bags[8],
                             '--what', 'timebase,orbit,spectrum', '--out', str(out)],
                            capture_output=True, text=True, timeout=300, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert f'{len(recorded[1][1])} probe(s) at 2000 Hz' in result.stdout
    assert (out / 'timebase.png').exists() and (out / 'summary.json').exists()


def test_window_cuts_acceleration_alike(recorded):
    bags, (t, _, _, acc) = recorded
    rec = load_recording(bags[9], start=0.25, end=0.75)
    assert rec.acceleration_t_start == pytest.approx(0.25)
    np.testing.assert_array_equal(rec.accelerometer('pedestal_1_y'), acc['pedestal_1_y'][500:1500])
    assert len(rec.faults) == 2   # the ground truth is kept whole
    with pytest.raises(AnalysisError, match="no accelerometer 'pedestal_4_x'.*pedestal_1_x"):
        rec.accelerometer('pedestal_4_x')


def test_bag_without_rig_topics_one_line(tmp_path):
    bag = build('talker', tmp_path)
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'analyze', bag,
                             '--out', str(tmp_path / 'out')],
                            capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2
    assert 'Traceback' not in result.stderr and result.stderr.count('\n') == 1, result.stderr
    assert "no 'displacement' topic (sensor_msgs/msg/PointCloud2)" in result.stderr
    assert '/topic (std_msgs/msg/String)' in result.stderr


def test_same_name_of_another_type_is_not_the_rigs(tmp_path):
    directory = str(tmp_path / 'imu')
    write_rosbag2(directory, 9, [Topic('/imu/acceleration', 'std_msgs/msg/String'),
                                 Topic('/robot/displacement', 'std_msgs/msg/String')],
                  [('/imu/acceleration', 1, encode('std_msgs/msg/String', {'data': 'a'}))])
    with pytest.raises(AnalysisError, match=r"no 'displacement' topic .* topics present: "
                                            r'.*/robot/displacement \(std_msgs/msg/String\)'):
        load_recording(directory)
