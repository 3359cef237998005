"""Loading a bag written with the project's writer: probes, fs, contiguity, bad input."""
import numpy as np
import pytest

from dualrotor_ros.contract import topics as T
from dualrotor_ros.analysis import AnalysisError, load_recording, recording_vectors
from support.synthetic import write_synthetic_bag

FS = 2000.0


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('rec') / 'steady'
    info, t, sig, kps, speeds = write_synthetic_bag(path, duration=2.0, fs=FS, block=100)
    return path, t, sig, kps


def test_probes_fs_and_samples_round_trip(bag):
    path, t, sig, kps = bag
    rec = load_recording(path)
    assert rec.fs == FS and rec.n == len(t) and rec.t_start == 0.0
    assert rec.probe_names == list(sig)
    for name, x in sig.items():
        np.testing.assert_array_equal(rec.probe(name), x)
    np.testing.assert_allclose(rec.keyphasors['inner'], kps['inner'], atol=1e-9)
    assert rec.rig_info['scenario'] == 'synthetic'
    assert rec.probe_info('inner_disk_y')['angle_rad'] == pytest.approx(np.pi / 2)
    assert rec.speed_rpm_at(1.0, 'outer') == pytest.approx(3600.0)
    assert rec.gaps == []


def test_bare_mcap_probe_selection_and_window(bag):
    path = bag[0]
    mcap = next(path.glob('*.mcap'))
    rec = load_recording(mcap, probes=['outer_rotor_y'], start=0.5, end=1.5)
    assert rec.probe_names == ['outer_rotor_y']
    assert rec.t_start == pytest.approx(0.5) and rec.duration == pytest.approx(1.0)
    np.testing.assert_array_equal(rec.probe('outer_rotor_y'), bag[2]['outer_rotor_y'][1000:3000])
    vs = recording_vectors(rec, 'outer_rotor_y', rotor='outer')
    assert vs.amplitude_um_pp == pytest.approx(np.full(len(vs.t_s), 30.0))


def test_unknown_probe_lists_the_present_ones(bag):
    with pytest.raises(AnalysisError, match='probes present: inner_disk_x, inner_disk_y'):
        load_recording(bag[0], probes=['pedestal_9_x'])


def test_gap_is_reported_with_contiguous_spans(tmp_path):
    path = tmp_path / 'gappy'
    write_synthetic_bag(path, duration=2.0, fs=FS, block=100, drop_blocks=(12,))
    with pytest.raises(AnalysisError, match=r'not contiguous.*0-0\.6 s, 0\.65-2 s'):
        load_recording(path)
    rec = load_recording(path, start=0.7, end=1.9)       # inside the second span: fine
    assert rec.duration == pytest.approx(1.2) and len(rec.gaps) == 1
    assert rec.gaps[0][1] == pytest.approx(0.05)


def test_missing_displacement_topic(tmp_path):
    path = tmp_path / 'nodisp'
    write_synthetic_bag(path, duration=0.5, fs=FS, omit=(T.DISPLACEMENT,))
    with pytest.raises(AnalysisError,
                       match="no 'displacement' topic .*PointCloud2.*topics present"):
        load_recording(path)


def test_no_keyphasor_says_what_is_needed(tmp_path):
    path = tmp_path / 'nokp'
    write_synthetic_bag(path, duration=0.5, fs=FS, omit=tuple(T.KEYPHASOR.values()))
    rec = load_recording(path)
    with pytest.raises(AnalysisError, match=r"1X vectors needs .*keyphasor.*'inner/keyphasor'"):
        recording_vectors(rec, 'inner_disk_x')


def test_bad_file_is_an_analysis_error(tmp_path):
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(b'not an mcap file')
    with pytest.raises(AnalysisError, match='cannot read'):
        load_recording(bad)


def test_too_short_for_resolution(bag):
    from dualrotor_ros.analysis import recording_spectrum
    rec = load_recording(bag[0], end=0.5)
    with pytest.raises(AnalysisError, match=r'Δf = 0.1 Hz .*needs 10 s .* holds 0.5 s'):
        recording_spectrum(rec, 'inner_disk_x', resolution_hz=0.1)


def test_namespaced_topics_are_found_and_ambiguity_is_refused():
    from dualrotor_ros.analysis.recording import match_topic
    assert match_topic({'/rig/displacement': 0, '/rig/displacement/preview': 0},
                       'displacement') == '/rig/displacement'
    assert match_topic({'/rig/inner/keyphasor': 0}, 'inner/keyphasor') == '/rig/inner/keyphasor'
    assert match_topic({'/rig/outer/keyphasor': 0}, 'inner/keyphasor') is None
    with pytest.raises(AnalysisError, match="several 'displacement' topics"):
        match_topic({'/a/displacement': 0, '/b/displacement': 0}, 'displacement')


# -- the optional acceleration and faults topics ---------------------------------------------

ACCELS = ('pedestal_1_x', 'pedestal_4_y')


def _point_cloud(names, stamp_s, samples):
    layout = T.PointCloudLayout(names)
    sec, nsec = T.split_stamp(stamp_s)
    return {'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': T.PROBE_FRAME},
            'height': 1, 'width': len(samples),
            'fields': [{'name': n, 'offset': o, 'datatype': d, 'count': c}
                       for n, o, d, c in layout.fields()],
            'is_bigendian': False, 'point_step': layout.point_step,
            'row_step': layout.point_step * len(samples), 'data': layout.pack(samples),
            'is_dense': True}


def write_rig_bag(path, n_blocks=20, block=100, accel_block=100, accel_fs=FS,
                  drop_accel=(), faults=(), t0_s=50.0):
    """Displacement (one probe, x = sample index), acceleration (a = index * [1, -1]) and
    faults (text at sim time s) as the rig publishes them, log time = sim time of publishing.
    """
    from dualrotor_ros.bag import cdr
    from dualrotor_ros.bag.writer import BagWriter

    events = []
    for b in range(n_blocks):
        x = np.arange(b * block, (b + 1) * block, dtype=float)[:, None] * 1e-9
        events.append((t0_s + (b + 1) * block / FS, T.DISPLACEMENT,
                       _point_cloud(('inner_disk_x',), t0_s + b * block / FS, x)))
    for b in range(int(n_blocks * block / FS * accel_fs / accel_block)):
        if b in drop_accel:
            continue
        k = np.arange(b * accel_block, (b + 1) * accel_block, dtype=float)[:, None]
        events.append((t0_s + (b + 1) * accel_block / accel_fs, T.ACCELERATION,
                       _point_cloud(ACCELS, t0_s + b * accel_block / accel_fs,
                                    k * np.array([[1.0, -1.0]]))))
    for at, text in faults:
        events.append((t0_s + at, T.FAULTS, {'data': text}))
    events.sort(key=lambda e: e[0])
    with BagWriter(str(path)) as w:
        for topic in sorted({e[1] for e in events}):
            w.add_topic(topic, T.TYPES[topic])
        for ts, topic, msg in events:
            w.write(topic, cdr.encode(T.TYPES[topic], msg), int(round(ts * 1e9)))


def test_recording_without_acceleration_or_faults(bag):
    rec = load_recording(bag[0])
    assert rec.acceleration == {} and rec.accelerometer_names == [] and rec.faults == []
    assert len(rec.acceleration_time()) == 0


def test_acceleration_samples_names_and_window(tmp_path):
    write_rig_bag(tmp_path / 'b', faults=[(0.3, 'schema: dualrotor_ros/faults\nactive: []\n'),
                                          (0.7, 'active: [rub_inner]\n')])
    rec = load_recording(tmp_path / 'b')
    assert rec.accelerometer_names == list(ACCELS) and rec.acceleration_fs == FS
    n = 2000
    np.testing.assert_array_equal(rec.accelerometer('pedestal_1_x'), np.arange(n, dtype=float))
    np.testing.assert_array_equal(rec.accelerometer('pedestal_4_y'), -np.arange(n, dtype=float))
    np.testing.assert_array_equal(rec.acceleration_time(), rec.time())
    assert rec.faults == [(pytest.approx(0.3), {'schema': 'dualrotor_ros/faults', 'active': []}),
                          (pytest.approx(0.7), {'active': ['rub_inner']})]
    win = rec.window(0.2, 0.4)
    np.testing.assert_array_equal(win.accelerometer('pedestal_1_x'), np.arange(400, 800.0))
    assert win.acceleration_t_start == pytest.approx(0.2) and len(win.faults) == 2
    sel = rec.select(['inner_disk_x'])
    assert sel.accelerometer_names == list(ACCELS)


def test_acceleration_at_its_own_rate_and_with_a_gap(tmp_path):
    write_rig_bag(tmp_path / 'half', accel_fs=FS / 2, accel_block=50)
    rec = load_recording(tmp_path / 'half')
    assert rec.acceleration_fs == FS / 2
    np.testing.assert_array_equal(rec.accelerometer('pedestal_1_x'), np.arange(1000.0))
    write_rig_bag(tmp_path / 'gap', drop_accel=(5,))
    rec = load_recording(tmp_path / 'gap')
    # the longer contiguous span (blocks 6-19) is kept, the gap reported
    assert rec.acceleration_t_start == pytest.approx(0.3)
    np.testing.assert_array_equal(rec.accelerometer('pedestal_1_x'), np.arange(600.0, 2000.0))
    assert len(rec.acceleration_gaps) == 1
    assert rec.acceleration_gaps[0] == (pytest.approx(0.25), pytest.approx(0.05))


@pytest.mark.parametrize('text,problem', [('active: [unclosed', 'is not valid YAML'),
                                          ('- a\n- b\n', 'is not a YAML mapping but list')])
def test_bad_faults_message_is_one_line(tmp_path, text, problem):
    write_rig_bag(tmp_path / 'b', faults=[(0.2, text)])
    with pytest.raises(AnalysisError, match=f"a 'faults' message .*{problem}") as info:
        load_recording(tmp_path / 'b')
    assert '\n' not in str(info.value)
