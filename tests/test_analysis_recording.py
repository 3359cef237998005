"""Loading a bag written with the project's writer: probes, fs, contiguity, bad input."""
import numpy as np
import pytest

from dualrotor_ros import topics as T
from dualrotor_ros.analysis import AnalysisError, load_recording, recording_vectors
from dualrotor_ros.analysis.synthetic import write_synthetic_bag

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
    from dualrotor_ros.analysis.recording import _match_topic
    assert _match_topic({'/rig/displacement': 0, '/rig/displacement/preview': 0},
                        'displacement') == '/rig/displacement'
    assert _match_topic({'/rig/inner/keyphasor': 0}, 'inner/keyphasor') == '/rig/inner/keyphasor'
    assert _match_topic({'/rig/outer/keyphasor': 0}, 'inner/keyphasor') is None
    with pytest.raises(AnalysisError, match="several 'displacement' topics"):
        _match_topic({'/a/displacement': 0, '/b/displacement': 0}, 'displacement')
