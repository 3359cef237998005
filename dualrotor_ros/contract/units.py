"""Unit conversions, in one place. Everything inside the project is SI (REP 103); these factors
exist only for what people read and type: micrometres on plots and dashboards, r/min on command
lines. Pure Python, no ROS: every layer may import it."""
import math

UM_PER_M = 1e6                           # µm in one metre: m * UM_PER_M -> µm
M_PER_UM = 1e-6                          # metres in one µm: value_um * M_PER_UM -> m
RAD_S_PER_RPM = 2.0 * math.pi / 60.0     # rad/s for 1 r/min
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)   # r/min for 1 rad/s
RPM_PER_HZ = 60.0                        # r/min for 1 rev/s: rotation frequency -> speed


def rpm_to_rad_s(rpm):
    return rpm * RAD_S_PER_RPM


def rad_s_to_rpm(rad_s):
    return rad_s * RPM_PER_RAD_S


def rpm_to_hz(rpm):
    """Rotation frequency (rev/s, the 1X line in Hz) of a speed in r/min."""
    return rpm / RPM_PER_HZ


def hz_to_rpm(hz):
    return hz * RPM_PER_HZ


def m_to_um(metres):
    return metres * UM_PER_M


def um_to_m(micrometres):
    return micrometres * M_PER_UM
