"""Proximity probes: what a rig's eddy-current probes see, as linear read-outs of the state.

A probe on a rotor at axial station z reads the displacement of the shaft centre there along
its measuring direction (angle from +x towards +y, so 0 = X horizontal, pi/2 = Y vertical):
u(a) = (x + a thy, y - a thx) with a = z - z_G (docs/model.md §2). A probe on a pedestal reads the
housing displacement. Axial stations are measured from bearing 1 (docs/model.md §1 layout).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import layout as L

BODIES = ('inner', 'outer', 'pedestal_1', 'pedestal_2', 'pedestal_4')


if TYPE_CHECKING:
    from .parameters import ModelParameters


class ProbeError(ValueError):
    pass


@dataclass(frozen=True)
class Probe:
    name: str
    body: str                    # one of BODIES
    angle_rad: float             # measuring direction, from +x towards +y
    axial_position: float = 0.0  # m from bearing 1 (rotors only)


def rotor_centre_stations(params: ModelParameters) -> dict[str, float]:
    """Axial stations (m from bearing 1) of the two rotors' centres of mass."""
    z_gi = params['layout.l1']
    return {'inner': z_gi, 'outer': z_gi - params['layout.l3'] - params['layout.l5']}


def default_probes(params: ModelParameters) -> tuple[Probe, ...]:
    """X and Y probes at the inner-rotor disk, the outer rotor and each pedestal."""
    z = rotor_centre_stations(params)
    x, y = 0.0, math.pi / 2
    return (
        Probe('inner_disk_x', 'inner', x, z['inner']),
        Probe('inner_disk_y', 'inner', y, z['inner']),
        Probe('outer_rotor_x', 'outer', x, z['outer']),
        Probe('outer_rotor_y', 'outer', y, z['outer']),
        Probe('pedestal_1_x', 'pedestal_1', x), Probe('pedestal_1_y', 'pedestal_1', y),
        Probe('pedestal_2_x', 'pedestal_2', x), Probe('pedestal_2_y', 'pedestal_2', y),
        Probe('pedestal_4_x', 'pedestal_4', x), Probe('pedestal_4_y', 'pedestal_4', y),
    )


def readout_matrix(probes: Sequence[Probe], params: ModelParameters) -> np.ndarray:
    """W (n_probes x 14) with probe readings = W @ q."""
    names = [p.name for p in probes]
    if len(set(names)) != len(names):
        raise ProbeError(f'probe names must be unique, got {names}')
    z = rotor_centre_stations(params)
    W = np.zeros((len(probes), L.N_DOF))
    first_dof = {'inner': 0, 'outer': 4, 'pedestal_1': 8, 'pedestal_2': 10, 'pedestal_4': 12}
    for row, p in enumerate(probes):
        if p.body not in BODIES:
            raise ProbeError(f"probe '{p.name}': unknown body '{p.body}'; use one of {BODIES}")
        if not (math.isfinite(p.angle_rad) and math.isfinite(p.axial_position)):
            raise ProbeError(f"probe '{p.name}': angle and axial position must be finite")
        c, s = math.cos(p.angle_rad), math.sin(p.angle_rad)
        i = first_dof[p.body]
        W[row, i] = c
        W[row, i + 1] = s
        if p.body in ('inner', 'outer'):
            a = p.axial_position - z[p.body]
            W[row, i + 3] = c * a     # x + a thy
            W[row, i + 2] = -s * a    # y - a thx
    return W
