"""Bearing kinematic frequencies with both rings turning, against hand-computed geometry.

Default geometry (config/model.yaml): bearings 1, 2: 8 balls, r_i 20 mm, r_o 30 mm; bearing 3:
10 balls, 20/30 mm; bearing 4: 10 balls, 45/55 mm. S1: 100 r/min (rotor I), 120 r/min (rotor II),
so f_I = 5/3 Hz, f_II = 2 Hz.
"""
import math
import os

import pytest
import yaml

from dualrotor_ros.model.bearing import all_bearing_frequencies, bearing_frequencies

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RPM = 2 * math.pi / 60


def geometry(direction=None):
    """The bearing geometry straight from config/model.yaml (not through the model code)."""
    with open(os.path.join(ROOT, 'config', 'model.yaml')) as fh:
        tree = yaml.safe_load(fh)
    p = {}
    for b in (1, 2, 3, 4):
        for k in ('n_balls', 'inner_race_radius', 'outer_race_radius'):
            p[f'bearing_{b}.{k}'] = float(tree[f'bearing_{b}'][k])
    if direction is not None:
        p['drive.outer_direction'] = direction
    return p


S1 = (100 * RPM, 120 * RPM)


def test_s1_examples_bearing_1_and_intershaft_bearing_3():
    f = all_bearing_frequencies(geometry(), *S1)
    b1 = f[1]
    # cage = f_I r_i / (r_i + r_o) = (5/3)(0.4) = 2/3 Hz; BPF_i = 8 (5/3 - 2/3) = 8 Hz
    assert b1.cage_hz == pytest.approx(2 / 3, rel=1e-12)
    assert b1.bpfi_hz == pytest.approx(8.0, rel=1e-12)
    assert b1.bpfo_hz == pytest.approx(16 / 3, rel=1e-12)            # 5.33 Hz
    assert b1.vc_hz == pytest.approx(b1.bpfo_hz, rel=1e-12)           # outer ring fixed
    # BSF = (d_m / 2D)(1 - (D/d_m)^2) f_I = 2.5 * 0.96 * 5/3 = 4 Hz
    assert b1.bsf_hz == pytest.approx(4.0, rel=1e-12)
    assert b1.ball_hz == pytest.approx(8.0, rel=1e-12)
    assert f[2].lines() == b1.lines()                                   # same geometry, ring
    b3 = f[3]
    # cage = (0.02 * 5/3 + 0.03 * 2) / 0.05 = 1.8667 Hz
    assert b3.cage_hz == pytest.approx(28 / 15, rel=1e-12)
    assert b3.bpfi_hz == pytest.approx(2.0, rel=1e-12)               # 10 |5/3 - 28/15|
    assert b3.bpfo_hz == pytest.approx(4 / 3, rel=1e-12)             # 10 |2 - 28/15|
    assert b3.bsf_hz == pytest.approx(2.4 * (1 / 3), rel=1e-12)      # 2.4 |f_I - f_II|
    assert b3.vc_hz == pytest.approx(10 * 28 / 15, rel=1e-12)
    assert b3.modulation_hz('bpfi') == pytest.approx(5 / 3)
    assert b3.modulation_hz('bpfo') == pytest.approx(2.0)


def test_bearing_4_on_rotor_ii_and_s2_scales_by_100():
    f = all_bearing_frequencies(geometry(), *S1)[4]
    # cage = 2 * 0.045 / 0.1 = 0.9 Hz; BPF_i = 10 * 1.1; BPF_o = 10 * 0.9; BSF = 5 * 0.99 * 2
    assert (f.cage_hz, f.bpfi_hz, f.bpfo_hz, f.bsf_hz) == pytest.approx((0.9, 11.0, 9.0, 9.9))
    s2 = all_bearing_frequencies(geometry(), 100 * S1[0], 100 * S1[1])
    s1 = all_bearing_frequencies(geometry(), *S1)
    for b in (1, 2, 3, 4):
        for name, hz in s2[b].lines().items():
            assert hz == pytest.approx(100 * s1[b].lines()[name], rel=1e-12), (b, name)


def test_counter_rotation_changes_the_intershaft_bearing_only_in_magnitude_elsewhere():
    co = all_bearing_frequencies(geometry(+1), *S1)
    counter = all_bearing_frequencies(geometry(-1), *S1)
    b3 = counter[3]
    assert b3.outer_ring_hz == pytest.approx(-2.0)
    # cage = (0.02 * 5/3 - 0.03 * 2) / 0.05 = -0.5333 Hz (turns with the outer ring)
    assert b3.cage_hz == pytest.approx(-8 / 15, rel=1e-12)
    assert b3.bpfi_hz == pytest.approx(22.0, rel=1e-12)              # 10 |5/3 + 8/15|
    assert b3.bpfo_hz == pytest.approx(44 / 3, rel=1e-12)            # 10 |-2 + 8/15|
    assert b3.bsf_hz == pytest.approx(2.4 * 11 / 3, rel=1e-12)       # 2.4 |5/3 + 2|
    for b in (1, 2, 4):
        assert counter[b].lines() == pytest.approx(co[b].lines(), rel=1e-12)
    assert counter[4].cage_hz == pytest.approx(-0.9)
    # Without a direction parameter the rotors co-rotate.
    assert all_bearing_frequencies(geometry(), *S1)[3].lines() == co[3].lines()


@pytest.mark.parametrize('direction', [+1, -1])
def test_the_two_race_passing_frequencies_add_up_to_the_relative_ring_speed(direction):
    # The cage lies between the rings: N_b |f_i - f_c| + N_b |f_o - f_c| = N_b |f_i - f_o|.
    p = geometry(direction)
    for w_i, w_o in ((S1[0], S1[1]), (1047.2, 1256.6), (300.0, 0.0), (0.0, 500.0)):
        for b in (1, 2, 3, 4):
            f = bearing_frequencies(p, b, w_i, w_o)
            nb = p[f'bearing_{b}.n_balls']
            assert f.bpfi_hz + f.bpfo_hz == pytest.approx(
                nb * abs(f.inner_ring_hz - f.outer_ring_hz), rel=1e-12, abs=1e-12)


def test_unknown_bearing_refused():
    with pytest.raises(ValueError, match='bearing must be one of'):
        bearing_frequencies(geometry(), 5, 1.0, 1.0)
