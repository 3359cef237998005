"""The compiled model kernel (C sources in ``csrc/``), loaded through ctypes.

The right-hand side of docs/model.md §5 and the fixed-step RK4 block are C, built once by
setuptools when the package is installed (``setup.py``, ``kernel_build.py``), so a first start
on a new machine, a new venv or a Dask worker loads a ready library in milliseconds instead of
compiling anything. The C sources are split by responsibility: ``contact.h`` (the ball and
roller laws, one bearing's force, race defects), ``forces.h`` (rubs and the generalised
forces), ``drive.h`` (the speed drive and the forcing-angle rotations) and ``kernel.c`` (the
block stepping, probes, keyphasor events, the exported API). Nothing allocates in the hot path:
``BlockKernel`` describes a simulator's arrays to the library once, and every block is a single
foreign call that releases the GIL (ctypes does), so the ROS node's threads run meanwhile.
"""
from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import layout as L
from . import kernel_build
from .bearing import ROLLER_POINT_DEFLECTION


class KernelLoadError(RuntimeError):
    """The compiled kernel is missing, stale or does not match layout.py; the message says how
    to rebuild it."""


_REBUILD = ('rebuild it with `bash scripts/setup.sh` (or `pip install -e .` / `colcon build` '
            'in the package folder)')


def load_library(path: str, sources: str | None = None) -> ctypes.CDLL:
    """The kernel library at ``path``, its signatures declared; with ``sources`` (a model
    folder holding csrc/) it must have been built from exactly those sources."""
    if not os.path.isfile(path):
        raise KernelLoadError(f'the compiled model kernel {path} is missing: {_REBUILD}')
    try:
        lib = ctypes.CDLL(path)
    except OSError as exc:
        raise KernelLoadError(f'cannot load the model kernel {path}: {exc}; {_REBUILD}')
    dbl, i64, ptr = ctypes.c_double, ctypes.c_int64, ctypes.c_void_p
    for name in ('dr_advance_block', 'dr_advance_block_faults'):
        fn = getattr(lib, name)
        fn.argtypes = (ptr, i64)
        fn.restype = i64
    lib.dr_generalized_forces.argtypes = (ptr, ptr, ptr, ptr, dbl, dbl, dbl, dbl, ptr, ptr,
                                          i64, ptr, ptr)
    lib.dr_generalized_forces.restype = None
    lib.dr_bearing_force.argtypes = (dbl, dbl, dbl, dbl, ptr, ptr)
    lib.dr_bearing_force.restype = None
    lib.dr_layout.argtypes = (ptr, i64)
    lib.dr_layout.restype = i64
    lib.dr_constants.argtypes = (ptr,)
    lib.dr_constants.restype = None
    lib.dr_source_hash.argtypes = ()
    lib.dr_source_hash.restype = ctypes.c_char_p
    if sources is not None and lib.dr_source_hash().decode() != kernel_build.source_hash(sources):
        raise KernelLoadError(f'the compiled model kernel {path} was built from other sources '
                              f'than {os.path.join(sources, "csrc")}: {_REBUILD}')
    return lib


def _load():
    here = os.path.dirname(os.path.abspath(__file__))
    # In a source tree (an editable install, a colcon symlink install) the sources sit beside
    # the library: a library older than them would run a model other than the one in the code.
    sources = here if os.path.isdir(os.path.join(here, 'csrc')) else None
    return load_library(os.path.join(here, kernel_build.library_name()), sources)


_LIB = _load()


class _Block(ctypes.Structure):
    """csrc/kernel.c's dr_block: a simulator's arrays, described once."""

    _fields_ = [(name, ctypes.c_void_p) for name in (
        'z', 'ang', 'drive', 'P', 'B', 'inv_mass', 'periods', 'limits', 'W')] + [
        ('n_probe', ctypes.c_int64), ('steps_per_sample', ctypes.c_int64),
        ('dt', ctypes.c_double)] + [(name, ctypes.c_void_p) for name in (
            'out_probe', 'out_q', 'out_speed', 'out_angle', 'out_load', 'out_accel',
            'kp_times')] + [
        ('kp_capacity', ctypes.c_int64), ('kp_count', ctypes.c_void_p),
        ('status', ctypes.c_void_p)]


def _check_layout():
    expect = (L.N_DOF, L.N_STATE, L.N_P, L.N_B_COLS, L.N_BEARINGS, L.N_ANGLES, L.N_TRIG,
              L.GRAV, L.DIR_II, L.OY_P4, L.RUB_INNER, L.RUB_OUTER, L.RUB_SHAFTS, L.R_RADIUS,
              L.B_EXP, L.B_CAGE_II, L.B_SPACING, L.B_DEFECT, L.B_DO_ANG0, L.A_CAGE1,
              L.A_ROT_II, L.D_ACCEL, L.STATUS_DIVERGED, ctypes.sizeof(_Block))
    got = np.zeros(len(expect), dtype=np.int64)
    n = _LIB.dr_layout(got.ctypes.data, len(expect))
    if n != len(expect) or tuple(int(v) for v in got) != expect:
        raise KernelLoadError(f'the compiled model kernel disagrees with layout.py about the '
                              f'index layout ({tuple(got)} against {expect}): {_REBUILD}')


_check_layout()


def _check_constants():
    out = np.zeros(2)
    _LIB.dr_constants(out.ctypes.data)
    if out[0] != ROLLER_POINT_DEFLECTION:
        raise KernelLoadError(f'the compiled model kernel has ROLLER_POINT_DEFLECTION = {out[0]!r} '
                              f'm, bearing.py {ROLLER_POINT_DEFLECTION!r} m: {_REBUILD}')
    return float(out[1])


# The rub friction's smoothing speed as the kernel has it (csrc/contact.h), m/s.
RUB_SLIP_SPEED = _check_constants()


def _array(a, dtype, shape, name):
    if (not isinstance(a, np.ndarray) or a.dtype != dtype or not a.flags.c_contiguous
            or not a.flags.writeable or a.shape[:len(shape)] != shape):
        raise ValueError(f'kernel array {name}: expected a writeable C-contiguous {dtype} array '
                         f'of shape {shape}, got {getattr(a, "dtype", type(a))} '
                         f'{getattr(a, "shape", "")}')
    return a.ctypes.data


class BlockKernel:
    """A simulator's arrays described to the C kernel once; ``advance`` steps a block.

    The arrays stay owned by the caller (they are referenced here so that they outlive the
    description); replace the description when an array is replaced, e.g. new P or B.
    """

    def __init__(self, *, z, ang, drive, P, B, inv_mass, periods, limits, W, steps_per_sample,
                 dt, out_probe, out_q, out_speed, out_angle, out_load, out_accel, kp_times,
                 kp_count, status):
        f8, i8 = np.dtype(np.float64), np.dtype(np.int64)
        n_probe = W.shape[0]
        n = out_probe.shape[0]
        self._arrays = (z, ang, drive, P, B, inv_mass, periods, limits, W, out_probe, out_q,
                        out_speed, out_angle, out_load, out_accel, kp_times, kp_count, status)
        self._block = _Block(
            _array(z, f8, (L.N_STATE,), 'z'), _array(ang, f8, (L.N_ANGLES,), 'ang'),
            _array(drive, f8, (2, 3), 'drive'), _array(P, f8, (L.N_P,), 'P'),
            _array(B, f8, (L.N_BEARINGS, L.N_B_COLS), 'B'),
            _array(inv_mass, f8, (inv_mass.shape[0],), 'inv_mass'),
            _array(periods, f8, (L.N_ANGLES,), 'periods'),
            _array(limits, f8, (L.N_STATE,), 'limits'),
            _array(W, f8, (n_probe, L.N_DOF), 'W'), n_probe, int(steps_per_sample), float(dt),
            _array(out_probe, f8, (n, n_probe), 'out_probe'),
            _array(out_q, f8, (out_q.shape[0], L.N_DOF), 'out_q'),
            _array(out_speed, f8, (n, 2), 'out_speed'), _array(out_angle, f8, (n, 2), 'out_angle'),
            _array(out_load, f8, (n, L.N_BEARINGS), 'out_load'),
            _array(out_accel, f8, (n, len(L.ACCELEROMETER_NAMES)), 'out_accel'),
            _array(kp_times, f8, (2,), 'kp_times'), kp_times.shape[1],
            _array(kp_count, i8, (2,), 'kp_count'), _array(status, i8, (3,), 'status'))
        if inv_mass.shape[0] < L.N_DOF or out_q.shape[0] < n:
            raise ValueError('kernel arrays: inv_mass needs 14 values, out_q a row per sample')
        self.max_samples = n
        self._ref = ctypes.byref(self._block)

    def advance(self, n_samples: int, faults: bool) -> int:
        """Step n_samples samples (with the race-defect and rub terms if ``faults``); returns
        the samples completed (fewer after a divergence, see the status array)."""
        if not 0 < n_samples <= self.max_samples:
            raise ValueError(f'n_samples must be in 1..{self.max_samples}, got {n_samples}')
        fn = _LIB.dr_advance_block_faults if faults else _LIB.dr_advance_block
        return fn(self._ref, n_samples)


def faults_active(P: np.ndarray, B: np.ndarray) -> bool:
    """Whether a race defect or a rub contact is switched on (the fault kernel is needed)."""
    return bool(np.any(B[:, L.B_DEFECT] > 0.0)
                or any(P[base + L.R_K] > 0.0 for base in L.RUB_BASES))


def _f8(a, n):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f'expected {n} values, got shape {a.shape}')
    return a


def _forces(z, cosv, sinv, ga, wI, wII, wdI, wdII, P, B, faults, out, loads):
    z, cosv, sinv, ga = (_f8(z, L.N_STATE), _f8(cosv, L.N_TRIG), _f8(sinv, L.N_TRIG),
                         _f8(ga, L.N_TRIG))
    P = _f8(P, L.N_P)
    B = np.ascontiguousarray(B, dtype=np.float64)
    if B.shape != (L.N_BEARINGS, L.N_B_COLS):
        raise ValueError(f'bearing table: expected shape {(L.N_BEARINGS, L.N_B_COLS)}')
    q = np.empty(L.N_DOF)
    qb = np.empty(L.N_BEARINGS)
    _LIB.dr_generalized_forces(z.ctypes.data, cosv.ctypes.data, sinv.ctypes.data, ga.ctypes.data,
                               float(wI), float(wII), float(wdI), float(wdII), P.ctypes.data,
                               B.ctypes.data, int(bool(faults)), q.ctypes.data, qb.ctypes.data)
    out[:L.N_DOF] = q
    loads[:L.N_BEARINGS] = qb


def generalized_forces(z: ArrayLike, cosv: Sequence[float] | np.ndarray,
                       sinv: Sequence[float] | np.ndarray, wI: float, wII: float, wdI: float,
                       wdII: float, P: ArrayLike, B: ArrayLike, out: np.ndarray,
                       loads: np.ndarray) -> None:
    """Q (into ``out``) and ball loads for Python callers (statics, tests).

    cosv/sinv: of [psi_I, psi_II, cage_1..cage_4]; speeds signed about +z; the rings at their
    t = 0 angle (0), so a race defect sits where its angle parameter puts it.
    """
    if faults_active(P, B):
        ga = [0.0, 0.0] + [math.atan2(sinv[k], cosv[k]) for k in range(2, L.N_TRIG)]
        _forces(z, cosv, sinv, ga, wI, wII, wdI, wdII, P, B, True, out, loads)
    else:
        _forces(z, cosv, sinv, np.zeros(L.N_TRIG), wI, wII, wdI, wdII, P, B, False, out, loads)


def generalized_forces_at(z: ArrayLike, angles: ArrayLike, wI: float, wII: float, wdI: float,
                          wdII: float, P: ArrayLike, B: ArrayLike, out: np.ndarray,
                          loads: np.ndarray) -> None:
    """Q and ball loads at given angles: [psi_I, psi_II, cage_1..cage_4, ring I, ring II].

    All angles and speeds signed about +z (physical), every fault included; for tests.
    """
    angles = np.asarray(angles, dtype=float)
    ga = [angles[6], angles[7], angles[2], angles[3], angles[4], angles[5]]
    _forces(z, np.cos(angles[:6]), np.sin(angles[:6]), ga, wI, wII, wdI, wdII, P, B, True, out,
            loads)


def bearing_force(dx: float, dy: float, cos0: float, sin0: float,
                  row: ArrayLike) -> tuple[float, float, float]:
    """(Fx, Fy, total ball load) of one bearing, ``row`` its line of the bearing table, for
    Delta = (dx, dy) and ball 1 at the cage angle whose cos/sin are given."""
    row = np.ascontiguousarray(row, dtype=np.float64)
    if row.shape != (L.N_B_COLS,):
        raise ValueError(f'bearing row: expected {L.N_B_COLS} values, got shape {row.shape}')
    out = np.empty(3)
    _LIB.dr_bearing_force(float(dx), float(dy), float(cos0), float(sin0), row.ctypes.data,
                          out.ctypes.data)
    return float(out[0]), float(out[1]), float(out[2])
