"""contract/units.py against independent definitions: 1 r/min is one turn (2 pi rad) per 60 s,
a rotation frequency in Hz is turns per second, 1 m is 10^6 µm."""
import math

import pytest

from dualrotor_ros.contract import units


def test_speed_conversions():
    assert units.rpm_to_rad_s(60.0) == pytest.approx(2 * math.pi, rel=1e-15)
    assert units.rad_s_to_rpm(math.pi) == pytest.approx(30.0, rel=1e-15)
    assert units.rpm_to_hz(3000.0) == pytest.approx(50.0, rel=1e-15)
    assert units.hz_to_rpm(2.5) == pytest.approx(150.0, rel=1e-15)
    # Hz -> rad/s through r/min is 2 pi f
    assert units.rpm_to_rad_s(units.hz_to_rpm(7.0)) == pytest.approx(14 * math.pi, rel=1e-15)


def test_length_conversions():
    assert units.m_to_um(2.5e-6) == pytest.approx(2.5, rel=1e-15)
    assert units.um_to_m(40.0) == pytest.approx(4e-5, rel=1e-15)
    assert units.UM_PER_M * units.M_PER_UM == pytest.approx(1.0, rel=1e-15)
    assert units.RAD_S_PER_RPM * units.RPM_PER_RAD_S == pytest.approx(1.0, rel=1e-15)


def test_turn_and_time_conversions():
    # one turn is 2 pi rad: 1 Hz = 60 r/min = 2 pi rad/s
    assert units.RAD_PER_TURN == pytest.approx(units.RPM_PER_HZ * units.RAD_S_PER_RPM, rel=1e-15)
    assert 3.0 * units.RAD_PER_TURN == pytest.approx(6 * math.pi, rel=1e-15)
    # 1 s = 10^9 ns, kept an int so that stamp arithmetic (divmod) stays exact
    assert type(units.NS_PER_S) is int and units.NS_PER_S == 10 ** 9
    assert divmod(int(round(1.5 * units.NS_PER_S)), units.NS_PER_S) == (1, 500_000_000)
    assert units.S_PER_NS * units.NS_PER_S == pytest.approx(1.0, rel=1e-15)
    # 1 s = 1000 ms; a 250 µs jump is 0.25 ms
    assert units.MS_PER_S == 1000.0
    # 1 min = 60 s: 5400 s is an hour and a half
    assert units.S_PER_MIN == 60.0
    assert 5400.0 / units.S_PER_MIN == 90.0
    # 1 h = 60 min: 5400 s is 1.5 h
    assert units.S_PER_H == 60 * units.S_PER_MIN and 5400.0 / units.S_PER_H == 1.5
    assert 250_000 * units.S_PER_NS * units.MS_PER_S == pytest.approx(0.25, rel=1e-15)
    # 1 µm = 1000 nm
    assert units.NM_PER_M == pytest.approx(1000.0 * units.UM_PER_M, rel=1e-15)
