"""Counter-rotating rotor II and the linearised unbalance response (docs/faults.md).

The gyroscopic sign is checked on physics alone (a forward whirl, in the sense of the spin,
stiffens with speed); the nonlinear model's 1X change after an unbalance step is compared with
the linear forced response (K - W^2 M + i W (C + G)) X = F, co- and counter-rotating.
"""
import math

import numpy as np
import pytest

from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.model.linear import RPM, linearise

AT_REST = {'drive.inner_speed': 0.0, 'drive.outer_speed': 0.0, 'rotor_inner.eccentricity': 0.0,
           'rotor_outer.eccentricity': 0.0}


def whirl_modes(lin, omega_outer):
    """(frequency Hz, rotor-II tilt share, whirl sense about +z) of every mode."""
    n = lin.M.shape[0]
    Minv = np.linalg.inv(lin.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-Minv @ lin.K, -Minv @ lin.gyroscopic(0.0, omega_outer)]])
    lam, vec = np.linalg.eig(A)
    out = []
    for k in np.nonzero(lam.imag > 0)[0]:
        v = vec[:n, k]
        energy = np.abs(v) ** 2 * np.diag(lin.M)
        share = (energy[6] + energy[7]) / energy.sum()
        # Tilt as a displacement at a positive lever: (u_x, u_y) ~ (thy, -thx); for
        # q = Re(v e^{i w t}) it turns about +z when Im(conj(u_x) u_y) < 0.
        ux, uy = v[7], -v[6]
        out.append((lam[k].imag / (2 * math.pi), share, -np.sign((np.conj(ux) * uy).imag)))
    return out


@pytest.mark.parametrize('direction', [1, -1])
def test_gyroscopic_sign_forward_whirl_stiffens(direction):
    # A disk-like rotor II (J_p > J_d) spinning alone makes its tilt modes gyroscopic.
    lin = linearise(load_parameters('S0', {'drive.outer_direction': direction,
                                           'rotor_outer.polar_inertia': 0.05}))
    rest = max(f for f, _, _ in whirl_modes(lin, 0.0))
    tilt = sorted(m for m in whirl_modes(lin, 2000.0) if m[1] > 0.25)
    assert len(tilt) >= 2
    (f_low, _, sense_low), (f_high, share, sense_high) = tilt[0], tilt[-1]
    # Forward whirl (in the sense of rotor II's spin about +z or -z) stiffens above every
    # frequency at rest; the backward one softens.
    assert sense_high == direction and f_high > rest and share > 0.5
    assert sense_low == -direction and f_low < 0.95 * 757.1


def test_counter_rotation_moves_the_critical_speeds():
    co = linearise(load_parameters('S0'))
    counter = linearise(load_parameters('S0', {'drive.outer_direction': -1}))
    assert counter.outer_direction == -1
    # At rest the direction cannot matter.
    assert counter.natural_frequencies() == pytest.approx(co.natural_frequencies(), rel=1e-12)
    c_co, c_counter = co.critical_speeds('inner'), counter.critical_speeds('inner')
    assert len(c_co) == len(c_counter) == 6
    assert np.max(np.abs(c_counter / c_co - 1)) > 5e-3
    # With rotor II spinning backwards, G(omega_I, omega_II) of the co-rotating model at
    # -omega_II gives the same frequencies: the only change is the sign of its spin.
    w = 800.0
    flipped = co.natural_frequencies(w, -1.2 * w)
    assert counter.natural_frequencies(w, 1.2 * w) == pytest.approx(flipped, rel=1e-12)


def one_x(params, eccentricity, rpm, settle=0.6, window=0.2):
    """1X vectors (complex, m and rad) of rotor I's q over whole revolutions of both rotors."""
    p = params.replace({'drive.inner_speed': rpm * RPM, 'drive.outer_speed': 1.2 * rpm * RPM,
                        'rotor_inner.eccentricity': eccentricity,
                        'rotor_outer.eccentricity': 0.0})
    sim = Simulator(p)
    sim.run(settle)
    block = sim.run(window, block_samples=int(round(window / sim.sample_period)))
    phase = np.exp(-1j * rpm * RPM * block.times())
    return 2 * (block.q[:, :4] * phase[:, None]).mean(axis=0)


def linear_one_x(params, delta_e, rpm, direction):
    lin = linearise(params.replace(dict(AT_REST, **{'drive.outer_direction': direction})))
    w = rpm * RPM
    force = np.zeros(lin.M.shape[0], complex)
    me = params['rotor_inner.mass'] * delta_e * w * w
    force[0], force[1] = me, -1j * me           # me w^2 (cos, sin)(w t)
    A = lin.K - w * w * lin.M + 1j * w * (lin.C + lin.gyroscopic(w, 1.2 * w))
    return np.linalg.solve(A, force)[:4]


@pytest.mark.parametrize('direction, rpm, tol', [(1, 3000, 0.02), (-1, 3000, 0.02),
                                                 (-1, 8681, 0.03)])
def test_unbalance_step_changes_1x_as_the_linear_response_predicts(direction, rpm, tol):
    base = load_parameters('S2', {'drive.outer_direction': direction})
    step = one_x(base, 10e-6, rpm) - one_x(base, 5e-6, rpm)      # 5 um more on rotor I
    predicted = linear_one_x(base, 5e-6, rpm, direction)
    scale = np.max(np.abs(predicted[:2]))
    assert scale > 1e-6
    assert np.max(np.abs(step[:2] - predicted[:2])) < tol * scale
    if rpm == 8681:   # the co-rotating critical speed: the other direction predicts otherwise
        other = linear_one_x(base, 5e-6, rpm, -direction)
        assert np.max(np.abs(other[:2] - predicted[:2])) > 4 * tol * scale


def test_counter_rotating_outputs_and_keyphasor():
    p = load_parameters('S2', {'drive.outer_direction': -1})
    sim = Simulator(p)
    block = sim.advance(500)                          # 0.05 s
    w = p['drive.outer_speed']
    assert block.speed[:, 1] == pytest.approx(-w, rel=1e-12)
    assert block.speed[:, 0] == pytest.approx(p['drive.inner_speed'], rel=1e-12)
    assert sim.speeds[1] == pytest.approx(w)          # the drive keeps magnitudes
    # The angle about +z runs down: -w t mod 2 pi.
    expect = np.mod(-w * block.times(), 2 * math.pi)
    err = np.angle(np.exp(1j * (block.angle[:, 1] - expect)))
    assert np.max(np.abs(err)) < 1e-9
    # Once per turn either way: the keyphasor times are those of |omega| t = 2 pi k.
    kp = block.keyphasor[1]
    k = np.arange(1, len(kp) + 1)
    assert len(kp) == int(0.05 * w / (2 * math.pi) - 1e-9)
    assert np.max(np.abs(kp - 2 * math.pi * k / w)) < 1e-9
