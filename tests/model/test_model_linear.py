"""Linearisation, natural frequencies and critical speeds against docs/model.md §8.2."""
import numpy as np
import pytest

from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.linear import RPM, linearise


@pytest.fixture(scope='module')
def lin():
    return linearise(load_parameters('S0'))


def test_tangent_stiffnesses(lin):
    expect = [(1.902e7, 4.324e7), (2.383e7, 4.988e7), (1.282e7, 3.783e7), (1.282e7, 3.783e7)]
    for K, (kxx, kyy) in zip(lin.bearing_stiffness, expect):
        assert (K[0, 0], K[1, 1]) == pytest.approx((kxx, kyy), rel=1e-3)
    assert np.ravel(lin.support_stiffness) == pytest.approx(
        [2.619e6, 2.858e6, 2.717e6, 3.152e6, 2.550e6, 2.649e6], rel=1e-3)


def test_natural_frequencies_at_rest(lin):
    expect = [77.4, 84.2, 120.3, 124.9, 147.7, 156.1, 424.3, 622.7, 710.8, 757.1, 895.7, 905.9,
              1267.2, 1359.7]
    # Contact modes shift by ~0.1 Hz with the cage averaging (docs/model.md §8.2: about +-1 %).
    assert lin.natural_frequencies() == pytest.approx(expect, rel=3e-4, abs=0.06)


def test_critical_speeds_within_one_percent(lin):
    inner = lin.critical_speeds('inner') / RPM
    outer = lin.critical_speeds('outer') / RPM
    assert inner == pytest.approx([4644, 5051, 7076, 7659, 8681, 9597], rel=0.01)
    assert outer == pytest.approx([4644, 5051, 7110, 7618, 8725, 9537], rel=0.01)


def test_damped_modes_at_operating_speed(lin):
    freq, decay, zeta = lin.damped_modes(10000 * RPM, 12000 * RPM)
    assert decay.min() == pytest.approx(20.2, abs=0.1)
    assert freq[np.argmin(decay)] == pytest.approx(77, abs=1)
    rotor = zeta[freq < 200]
    assert rotor.min() > 0.035 and rotor.max() < 0.095
