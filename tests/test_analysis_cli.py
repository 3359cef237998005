"""`dualrotor analyze` end to end on a small synthetic bag."""
import json

import pytest

from dualrotor_ros import topics as T
from dualrotor_ros.analysis.cli import main
from dualrotor_ros.analysis.synthetic import write_synthetic_bag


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
    from dualrotor_ros.cli import main as top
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
