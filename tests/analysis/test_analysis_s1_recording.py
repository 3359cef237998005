"""An offline S1 recording, read back through the log reader, shows the docs/model.md §8 VC lines.

Expected amplitudes are the specification's (§8: y_I 0.014 um at 1.667 Hz, 0.0042 um at 2 Hz,
0.024 um at 5.333 Hz, single-sided), accepted within ±5 %; never numbers of a previous run.
"""
import subprocess
import sys

import pytest

from dualrotor_ros.analysis import amplitude_spectrum, load_recording


@pytest.fixture(scope='module')
def s1_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('s1') / 'bag'
    subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'simulate', '--scenario', 'S1',
                    '--duration', '15', '--set', 'simulation.sample_rate=1000', '--out', str(out),
                    '--quiet'], check=True, timeout=300, capture_output=True)
    return out


def test_s1_recording_has_the_varying_compliance_lines(s1_bag):
    # t = 9-15 s: transient gone, every line on an exact 1/6 Hz bin (docs/model.md §9).
    rec = load_recording(s1_bag, probes=['inner_disk_y'], start=9.0, end=15.0)
    assert rec.fs == 1000.0 and rec.duration == pytest.approx(6.0)
    spec = amplitude_spectrum(rec.probe('inner_disk_y'), rec.fs, window='hann')
    for f_hz, amp_um in ((5 / 3, 0.014), (2.0, 0.0042), (16 / 3, 0.024)):
        f, a = spec.line(f_hz, search_hz=0.01)
        assert f == pytest.approx(f_hz, abs=1e-9)
        assert a == pytest.approx(amp_um, rel=0.05), f_hz
