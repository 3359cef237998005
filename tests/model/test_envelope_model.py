"""The issue's defect known answers, through the model and the envelope analysis: at S1
(100/120 r/min) a local defect adds an envelope line at its kinematic frequency in the pedestal
accelerations, computed here from the geometry (not by the code under test), absent without it.

bearing 1 inner race: BPF_i = N_b r_o / (r_i + r_o) f_I = 8 * 0.6 * 5/3 = 8.0 Hz
bearing 3 (inner ring on rotor I, outer ring in rotor II, f_c = (0.02 f_I + 0.03 f_II) / 0.05
= 1.8667 Hz): inner race N_b |f_I - f_c| = 2.0 Hz, outer race N_b |f_II - f_c| = 1.333 Hz
"""
import numpy as np
import pytest

from dualrotor_ros.analysis.envelope import Marker, envelope_spectrum
from dualrotor_ros.model import Simulator, load_parameters

pytestmark = pytest.mark.slow    # a rig start or tens of simulated seconds

DURATION_S = 20.0
F_I, F_II = 100 / 60, 120 / 60
F_CAGE_3 = (0.02 * F_I + 0.03 * F_II) / 0.05
KNOWN = {
    'bearing_1.inner_race': 8 * 0.6 * F_I,
    'bearing_3.inner_race': 10 * abs(F_I - F_CAGE_3),
    'bearing_3.outer_race': 10 * abs(F_II - F_CAGE_3),
}


def accelerations(defect=None):
    over = {}
    if defect:
        over = {f'{defect}_defect_depth': 5e-6, f'{defect}_defect_width': 0.1}
    sim = Simulator(load_parameters('S1', over))
    names = sim.accelerometer_names
    blocks = [sim.advance(2000).acceleration.copy() for _ in range(int(DURATION_S / 0.2))]
    return dict(zip(names, np.concatenate(blocks).T)), sim.params['simulation.sample_rate']


@pytest.fixture(scope='module')
def clean():
    return accelerations()


@pytest.mark.parametrize('defect', sorted(KNOWN))
def test_a_defect_adds_its_envelope_line_absent_without_it(clean, defect):
    f_known = KNOWN[defect]
    assert f_known == pytest.approx({'bearing_1.inner_race': 8.0, 'bearing_3.inner_race': 2.0,
                                     'bearing_3.outer_race': 4 / 3}[defect])
    faulty, fs = accelerations(defect)
    base, _ = clean
    channel = 'pedestal_1_y' if defect.startswith('bearing_1') else 'pedestal_4_y'
    with_defect = envelope_spectrum(faulty[channel], fs, markers=[Marker(1, 'bpfi', f_known)])
    without = envelope_spectrum(base[channel], fs, markers=[Marker(1, 'bpfi', f_known)])
    m, m0 = with_defect.markers[0], without.markers[0]
    # the line is found within the resolution (0.05 Hz) and stands out of the envelope
    assert abs(m.found_hz - f_known) <= with_defect.resolution_hz
    assert m.present and m.prominence > 10
    # ... and without the defect there is (almost) nothing there
    assert m.amplitude > 100 * m0.amplitude
