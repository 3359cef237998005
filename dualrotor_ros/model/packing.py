"""Packing a parameter set into the compiled kernel's arrays (layout.py order): the scalar
vector P, the bearing table B and the mass vector of the 14 DOF."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import layout as L
from .bearing import cage_fractions, contact_stiffness

if TYPE_CHECKING:
    from .parameters import ModelParameters


def scalar_vector(params: ModelParameters) -> np.ndarray:
    """The kernel's parameter vector P (layout.py order)."""
    v = params
    P = np.zeros(L.N_P)
    P[L.M_I] = v['rotor_inner.mass']
    P[L.JD_I] = v['rotor_inner.diametral_inertia']
    P[L.JP_I] = v['rotor_inner.polar_inertia']
    P[L.M_II] = v['rotor_outer.mass']
    P[L.JD_II] = v['rotor_outer.diametral_inertia']
    P[L.JP_II] = v['rotor_outer.polar_inertia']
    P[L.E_I] = v['rotor_inner.eccentricity']
    P[L.E_II] = v['rotor_outer.eccentricity']
    P[L.PHI_I] = v['rotor_inner.eccentric_angle']
    P[L.PHI_II] = v['rotor_outer.eccentric_angle']
    for i, idx in enumerate((L.L1, L.L2, L.L3, L.L4, L.L5), start=1):
        P[idx] = v[f'layout.l{i}']
    for p, (im, ik, ia, ic) in {1: (L.M_P1, L.K_P1, L.A_P1, L.C_P1),
                                2: (L.M_P2, L.K_P2, L.A_P2, L.C_P2),
                                4: (L.M_P4, L.K_P4, L.A_P4, L.C_P4)}.items():
        P[im] = v[f'pedestal_{p}.mass']
        P[ik] = v[f'pedestal_{p}.stiffness']
        P[ia] = v[f'pedestal_{p}.cubic_stiffness']
        P[ic] = v[f'pedestal_{p}.damping']
    P[L.GRAV] = v['gravity']
    P[L.DIR_II] = v['drive.outer_direction']
    for p, (ix, iy) in {1: (L.OX_P1, L.OY_P1), 2: (L.OX_P2, L.OY_P2),
                        4: (L.OX_P4, L.OY_P4)}.items():
        P[ix] = v[f'pedestal_{p}.offset_x']
        P[iy] = v[f'pedestal_{p}.offset_y']
    for ring, base in (('rub_inner', L.RUB_INNER), ('rub_outer', L.RUB_OUTER),
                       ('rub_shafts', L.RUB_SHAFTS)):
        P[base + L.R_K] = v[f'{ring}.stiffness']
        P[base + L.R_GAP] = v[f'{ring}.clearance']
        P[base + L.R_MU] = v[f'{ring}.friction']
        P[base + L.R_C] = v[f'{ring}.damping']
        P[base + L.R_RADIUS] = v[f'{ring}.radius']
    return P


def bearing_table(params: ModelParameters, freeze_cage: bool = False) -> np.ndarray:
    """The kernel's bearing table B (4 x N_B_COLS).

    Cage speed (r_i w_i + r_o w_o)/(r_i + r_o): bearings 1, 2 have the inner ring on rotor I
    and a fixed outer ring, bearing 4 the inner ring on rotor II, bearing 3 the inner ring on
    rotor I and the outer ring in rotor II (docs/model.md §3). ``freeze_cage`` holds every cage
    at its initial angle (only the energy checks of docs/model.md §8.4 use it).
    """
    B = np.zeros((L.N_BEARINGS, L.N_B_COLS))
    for row, b in enumerate((1, 2, 3, 4)):
        nb = params[f'bearing_{b}.n_balls']
        B[row, L.B_NB] = nb
        B[row, L.B_CB] = contact_stiffness(params, b)
        B[row, L.B_GAMMA] = params[f'bearing_{b}.clearance']
        B[row, L.B_EXP] = params[f'bearing_{b}.contact_exponent']
        B[row, L.B_CAGE0] = params[f'bearing_{b}.cage_phase']
        B[row, L.B_COS_STEP] = math.cos(2 * math.pi / nb)    # ball j+1 from ball j
        B[row, L.B_SIN_STEP] = math.sin(2 * math.pi / nb)
        B[row, L.B_SPACING] = 2 * math.pi / nb
        for race, (depth, half, k, ang0) in (
                ('inner_race', (L.B_DI_DEPTH, L.B_DI_HALF, L.B_DI_K, L.B_DI_ANG0)),
                ('outer_race', (L.B_DO_DEPTH, L.B_DO_HALF, L.B_DO_K, L.B_DO_ANG0))):
            width = params[f'bearing_{b}.{race}_defect_width']
            B[row, depth] = params[f'bearing_{b}.{race}_defect_depth']
            B[row, half] = 0.5 * width
            B[row, k] = math.pi / width
            B[row, ang0] = params[f'bearing_{b}.{race}_defect_angle']
        B[row, L.B_DEFECT] = float(B[row, L.B_DI_DEPTH] > 0.0 or B[row, L.B_DO_DEPTH] > 0.0)
        if freeze_cage:
            continue
        B[row, L.B_CAGE_I], B[row, L.B_CAGE_II] = cage_fractions(params, b)
    return B


def mass_vector(params: ModelParameters) -> np.ndarray:
    v = params
    return np.array([
        v['rotor_inner.mass'], v['rotor_inner.mass'],
        v['rotor_inner.diametral_inertia'], v['rotor_inner.diametral_inertia'],
        v['rotor_outer.mass'], v['rotor_outer.mass'],
        v['rotor_outer.diametral_inertia'], v['rotor_outer.diametral_inertia'],
        v['pedestal_1.mass'], v['pedestal_1.mass'], v['pedestal_2.mass'],
        v['pedestal_2.mass'], v['pedestal_4.mass'], v['pedestal_4.mass']])
