"""Unit conversions, in one place. Everything inside the project is SI (REP 103); these factors
exist only for what people read and type, and for ROS stamps: micrometres on plots and
dashboards, r/min on command lines, integer nanoseconds in message stamps. Pure Python, no ROS:
every layer may import it."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

UM_PER_M = 1e6                           # µm in one metre: m * UM_PER_M -> µm
M_PER_UM = 1e-6                          # metres in one µm: value_um * M_PER_UM -> m
RAD_S_PER_RPM = 2.0 * math.pi / 60.0     # rad/s for 1 r/min
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)   # r/min for 1 rad/s
RPM_PER_HZ = 60.0                        # r/min for 1 rev/s: rotation frequency -> speed
RAD_PER_TURN = 2.0 * math.pi             # rad in one turn: Hz * RAD_PER_TURN -> rad/s
NS_PER_S = 1_000_000_000                 # ns in one second (int: stamps stay exact integers)
S_PER_NS = 1e-9                          # seconds in one ns: ns * S_PER_NS -> s
NM_PER_M = 1e9                           # nm in one metre: m * NM_PER_M -> nm
MS_PER_S = 1e3                           # ms in one second: s * MS_PER_S -> ms
S_PER_MIN = 60.0                         # seconds in one minute: s / S_PER_MIN -> min
S_PER_H = 3600.0                         # seconds in one hour: s / S_PER_H -> h


def rpm_to_rad_s(rpm: float | np.ndarray) -> float | np.ndarray:
    return rpm * RAD_S_PER_RPM


def rad_s_to_rpm(rad_s: float | np.ndarray) -> float | np.ndarray:
    return rad_s * RPM_PER_RAD_S


def rpm_to_hz(rpm: float | np.ndarray) -> float | np.ndarray:
    """Rotation frequency (rev/s, the 1X line in Hz) of a speed in r/min."""
    return rpm / RPM_PER_HZ


def hz_to_rpm(hz: float | np.ndarray) -> float | np.ndarray:
    return hz * RPM_PER_HZ


def m_to_um(metres: float | np.ndarray) -> float | np.ndarray:
    return metres * UM_PER_M


def um_to_m(micrometres: float | np.ndarray) -> float | np.ndarray:
    return micrometres * M_PER_UM
