"""`dualrotor analyze` end to end on a small synthetic bag."""
import json

import numpy as np
import pytest
import yaml

from dualrotor_ros.contract import topics as T
from dualrotor_ros.analysis.cli import main
from support.synthetic import write_synthetic_bag


@pytest.fixture(scope='module')
def steady_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('cli') / 'steady'
    write_synthetic_bag(path, duration=3.0, fs=2000.0, block=200, rpm_inner=3000.0)
    return path


def test_analyze_writes_figures_numbers_and_summary(steady_bag, tmp_path, capsys):
    out = tmp_path / 'out'
    rc = main([str(steady_bag), '--probe', 'inner_disk_x', 'inner_disk_y', '--start', '0.2',
               '--what', 'orbit,spectrum,full-spectrum,bode,poincare,chaos',
               '--out', str(out), '--svg', '--resolution', '1'])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert 'inner_disk_x: 1X 40 µm pp ∠60°' in text
    assert 'inner_disk_y: 1X 40 µm pp ∠150°' in text
    assert 'forward' in text and 'P1 (periodic)' in text
    for name in ('orbit_inner_disk_unfiltered', 'orbit_inner_disk_1x', 'spectrum_inner_disk_x',
                 'full_spectrum_inner_disk', 'bode_inner_disk_x', 'polar_inner_disk_y',
                 'poincare'):
        assert (out / f'{name}.png').stat().st_size > 1000
        assert (out / f'{name}.svg').exists()
    assert (out / 'vectors_inner_disk_x.csv').read_text().startswith(
        't_s,speed_rpm,amplitude_um_pp,phase_lag_deg')
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['fs_hz'] == 2000.0 and summary['window_s'][0] == pytest.approx(0.2)
    peaks = summary['results']['spectrum']['inner_disk_x']['peaks']
    assert peaks[0]['freq_hz'] == pytest.approx(50.0)
    assert peaks[0]['amplitude_um_pp'] == pytest.approx(40.0, rel=0.01)
    assert summary['results']['spectrum']['inner_disk_x']['resolution_hz'] == 1.0
    lines = summary['results']['full-spectrum']['inner_disk']['lines']
    assert lines[0]['direction'] == 'forward' and lines[0]['freq_hz'] == pytest.approx(50.0)
    cls = summary['results']['poincare']['classification']
    assert cls['label'] == 'P1' and summary['results']['poincare']['at'] == 'teq'
    assert summary['failed'] == {}


def test_analyze_missing_keyphasor_asked_explicitly_fails_clearly(tmp_path, capsys):
    bag = tmp_path / 'nokp'
    write_synthetic_bag(bag, duration=1.0, fs=2000.0, omit=tuple(T.KEYPHASOR.values()))
    rc = main([str(bag), '--what', 'spectrum,bode', '--out', str(tmp_path / 'o')])
    err = capsys.readouterr().err
    assert rc == 1
    assert "bode: FAILED" in err and "'inner/keyphasor'" in err
    assert (tmp_path / 'o' / 'spectrum_inner_disk_x.png').exists()


def test_analyze_bad_inputs_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / 'nothing.mcap')]) == 2
    assert 'cannot read' in capsys.readouterr().err
    bag = tmp_path / 'b'
    write_synthetic_bag(bag, duration=0.5, fs=2000.0)
    assert main([str(bag), '--what', 'orbits']) == 2
    assert 'unknown --what orbits' in capsys.readouterr().err


def test_top_level_dispatch(steady_bag, tmp_path):
    from dualrotor_ros.tools.cli import main as top
    assert top(['analyze', str(steady_bag), '--what', 'spectrum', '--probe', 'outer_rotor_x',
                '--out', str(tmp_path / 'x')]) == 0


def test_timebase_and_no_ros_import(steady_bag, tmp_path):
    import subprocess
    import sys
    code = ('import sys; from dualrotor_ros.analysis.cli import main; '
            f'rc = main([{str(steady_bag)!r}, "--what", "timebase,orbit", '
            f'"--out", {str(tmp_path / "t")!r}]); '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "dualrotor_ros.nodes"))]; '
            'print("BAD", bad); sys.exit(rc or bool(bad))')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'BAD []' in res.stdout and (tmp_path / 't' / 'timebase.png').exists()


# -- fault analysis: envelope with kinematic lines, whirl, vector change, ground truth --------

def _cloud(names, stamp_s, samples):
    layout = T.PointCloudLayout(tuple(names))
    sec, nsec = T.split_stamp(stamp_s)
    header = {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': T.PROBE_FRAME}
    return layout.message_dict(header, samples)


def write_fault_bag(path, t0_s=40.0, duration=6.0, fs=10_000.0, block=200, step_s=3.0,
                    edit_truth=None):
    """A rig-like bag at 3000/3600 r/min: inner_disk_x/y with a 1X forward circle whose
    vector changes at step_s (and a backward 1X part), pedestal_1_y acceleration with impacts
    at bearing 1's BPF_i (computed here from the geometry: 8 balls, r_i 20 mm, r_o 30 mm,
    BPF_i = 8 f_I (1 - 0.4) = 240 Hz) ringing a 3.5 kHz resonance and modulated at f_I, and the
    ground truth of the defect and the unbalance step on the faults topic."""
    from dualrotor_ros.bag import cdr
    from dualrotor_ros.bag.writer import BagWriter
    from dualrotor_ros.model.faults import FaultLog
    from dualrotor_ros.model import load_parameters

    f_i, f_o = 50.0, 60.0
    params = load_parameters('S1', {'drive.inner_speed': 2 * np.pi * f_i,
                                    'drive.outer_speed': 2 * np.pi * f_o,
                                    'bearing_1.inner_race_defect_depth': 5e-6,
                                    'bearing_1.inner_race_defect_width': 0.1})
    n = int(duration * fs)
    t = np.arange(n) / fs
    theta = 2 * np.pi * f_i * t
    c = np.where(t < step_s, 20e-6 * np.exp(-0.5j), 30e-6 * np.exp(-1.0j))
    z = c * np.exp(1j * theta) + 4e-6 * np.exp(-1j * theta)     # forward 1X + backward 1X
    probes = np.column_stack([z.real, z.imag])
    bpfi = 8 * f_i * 0.6
    acc = np.zeros(n)
    ring_t = np.arange(60) / fs
    ring = np.exp(-ring_t / 1e-3) * np.sin(2 * np.pi * 3500.0 * ring_t)
    for tk in np.arange(0.0, duration - 0.01, 1 / bpfi):
        i = int(round(tk * fs))
        acc[i:i + 60] += (1 + 0.5 * np.cos(2 * np.pi * f_i * tk)) * ring
    acc += 0.05 * np.random.default_rng(3).standard_normal(n)
    accels = np.column_stack([0.01 * np.random.default_rng(4).standard_normal(n), acc])
    log = FaultLog(params.replace({'bearing_1.inner_race_defect_depth': 0.0}))
    start_text = log.text()
    log.record({'bearing_1.inner_race_defect_depth': 5e-6,
                'bearing_1.inner_race_defect_width': 0.1}, t0_s + 0.5)
    log.record({'rotor_inner.eccentricity': 75e-6}, t0_s + step_s)
    end_text = log.text()
    if edit_truth is not None:      # a damaged ground truth (the reader must refuse it)
        truth = yaml.safe_load(end_text)
        edit_truth(truth)
        end_text = yaml.safe_dump(truth)
    info = {'sample_rate': fs, 'scenario': 'S1',
            'probes': [{'name': 'inner_disk_x', 'body': 'inner', 'angle_rad': 0.0},
                       {'name': 'inner_disk_y', 'body': 'inner', 'angle_rad': np.pi / 2}],
            'parameters': params.as_dict()}
    events = [(t0_s, T.RIG_INFO, {'data': yaml.safe_dump(info)}),
              (t0_s, T.FAULTS, {'data': start_text}),
              (t0_s + step_s + 0.01, T.FAULTS, {'data': end_text})]
    for i0 in range(0, n, block):
        ts = t0_s + i0 / fs
        events.append((ts + block / fs, T.DISPLACEMENT,
                       _cloud(('inner_disk_x', 'inner_disk_y'), ts, probes[i0:i0 + block])))
        events.append((ts + block / fs, T.ACCELERATION,
                       _cloud(('pedestal_1_x', 'pedestal_1_y'), ts, accels[i0:i0 + block])))
    for rotor, f in (('inner', f_i), ('outer', f_o)):
        for k in np.arange(0.0, duration, 1 / f):
            ts = t0_s + k
            sec, nsec = T.split_stamp(ts)
            events.append((ts, T.KEYPHASOR[rotor], {
                'header': {'stamp': {'sec': sec, 'nanosec': nsec},
                           'frame_id': T.KEYPHASOR_FRAME[rotor]},
                'time_ref': {'sec': sec, 'nanosec': nsec}, 'source': T.KEYPHASOR_SOURCE[rotor]}))
    events.sort(key=lambda e: e[0])
    with BagWriter(str(path)) as w:
        for topic in sorted({e[1] for e in events}):
            w.add_topic(topic, T.TYPES[topic])
        for ts, topic, msg in events:
            w.write(topic, cdr.encode(T.TYPES[topic], msg), int(round(ts * 1e9)))
    return bpfi


def test_analyze_fault_recording_prints_findings_beside_the_ground_truth(tmp_path, capsys):
    bag = tmp_path / 'faulty'
    bpfi = write_fault_bag(bag)
    out = tmp_path / 'out'
    rc = main([str(bag), '--what', 'envelope,whirl,vector-change', '--out', str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    # ground truth first, in recording time (sim time 40.5 s = 0.5 s into the recording)
    assert 'ground truth (S1): active: bearing_1 inner race defect 5e-06 m deep' in text
    assert 't = 0.5 s (recording): bearing_1.inner_race_defect_depth 0 -> 5e-06' in text
    assert 't = 3 s (recording): rotor_inner.eccentricity 5e-05 -> 7.5e-05' in text
    # the envelope of pedestal_1_y: bearing 1's BPF_i found and tied to the ground truth
    lines = text.splitlines()
    at = lines.index(next(ln for ln in lines if ln.startswith('  envelope pedestal_1_y')))
    line = lines[at + 1]
    assert line.startswith(f'    bearing_1 BPFI {bpfi:.4g} Hz: found {bpfi:.4g} Hz'), line
    assert '(present) <- ground truth: bearing_1 inner race defect 5e-06 m' in line
    assert 'same line: bearing_1 2 BSF (ball defect), bearing_2 BPFI' in line
    assert (out / 'envelope_pedestal_1_y.png').exists()
    # whirl split: 1X forward 20-30 µm (vector average over the window), backward 4 µm
    assert 'whirl inner_disk:' in text and (out / 'whirl_inner_disk.png').exists()
    # vector change at the recorded step: 40 µm pp -> 60 µm pp at the lag -arg(c)
    vc = next(ln for ln in text.splitlines() if 'vector change inner_disk_x at 3 s' in ln)
    # x = Re((c + b*) e^{j theta}) with the backward part b = 4 µm: 1X of x is c + 4e-6
    for word, cx in (('', 20e-6 * np.exp(-0.5j) + 4e-6), ('-> ', 30e-6 * np.exp(-1.0j) + 4e-6)):
        lag = np.degrees(-np.angle(cx)) % 360
        assert f'{word}{2e6 * abs(cx):.3g} µm pp ∠{lag:.0f}°' in vc, vc
    assert '(rotor_inner.eccentricity 5e-05 -> 7.5e-05)' in vc
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['ground_truth']['active'][0].startswith('bearing_1 inner race defect')
    env = summary['results']['envelope']['pedestal_1_y']
    hit = next(m for m in env['markers'] if m['bearing'] == 1 and m['line'] == 'bpfi')
    assert hit['present'] and abs(hit['found_hz'] - bpfi) <= env['resolution_hz']
    quiet = summary['results']['envelope']['pedestal_1_x']
    miss = next(m for m in quiet['markers'] if m['bearing'] == 1 and m['line'] == 'bpfi')
    assert not miss['present']                       # noise only on that channel
    wh = summary['results']['whirl']['inner_disk']
    assert wh['backward_um'][wh['orders'].index(1.0)] == pytest.approx(4.0, rel=0.02)
    ch = summary['results']['vector-change']['inner_disk_x@3']['orders']['1X']['change']
    expected = 30e-6 * np.exp(-1.0j) - 20e-6 * np.exp(-0.5j)
    assert ch['amplitude_um_pp'] == pytest.approx(2e6 * abs(expected), rel=1e-3)


@pytest.mark.parametrize('key', ['parameter', 'previous', 'new', 'time_s'])
def test_a_faults_change_without_a_field_is_one_line_not_a_traceback(tmp_path, capsys, key):
    bag = tmp_path / 'damaged'
    write_fault_bag(bag, duration=1.0, edit_truth=lambda truth: truth['changes'][1].pop(key))
    rc = main([str(bag), '--what', 'timebase', '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and 'changes[1] lacks ' + key in err[0], err
