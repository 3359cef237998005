"""Derived checks of docs/model.md §8.1 and §8.3 computed independently of the code under test.

* The static equilibrium's variation with the cage angle: the bearing loads are statically
  determinate, so each bearing's 2-D deflection follows from its own force law and its own
  cage angle alone (solved here with a separate NumPy force law) and the rotor positions from
  the geometry, linearly. The spread over all combinations of the four cage angles is then the
  sum of the four bearings' own spreads; 800 random sets of the solver stay inside it.
* The frequency table: the varying-compliance and ball-pass lines, from the rolling law,
  found in the model's own output (ball loads at S2).
"""
import math

import numpy as np
import pytest
from scipy import optimize

from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.model.statics import static_equilibrium

UM = 1e-6


def bearing_force(p, b, delta, cage):
    """Force (x, y) on the inner-ring body: -C sum [d_j]_+^n (cos, sin)(theta_j)."""
    nb = p[f'bearing_{b}.n_balls']
    th = cage + 2 * np.pi * np.arange(nb) / nb
    d = np.maximum(delta[0] * np.cos(th) + delta[1] * np.sin(th)
                   - p[f'bearing_{b}.clearance'], 0.0)
    f = p[f'bearing_{b}.contact_stiffness'] * d ** 1.5
    return -np.array([np.sum(f * np.cos(th)), np.sum(f * np.sin(th))])


def independent_equilibrium(p, cage_fraction):
    """cage_fraction: of a ball pitch, one for all bearings or one per bearing (1..4)."""
    fractions = np.broadcast_to(np.asarray(cage_fraction, dtype=float), (4,))
    g = p['gravity']
    l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
    w2 = p['rotor_outer.mass'] * g
    r3, r4 = w2 * l4 / (l4 + l5), w2 * l5 / (l4 + l5)
    w1 = p['rotor_inner.mass'] * g + r3
    r2 = (l1 * w1 - l3 * r3) / (l1 + l2)
    r1 = w1 - r2
    loads = {1: r1, 2: r2, 3: -r3, 4: r4}           # on the inner-ring bodies, +y
    delta = {}
    for b, load in loads.items():
        cage = fractions[b - 1] * 2 * np.pi / p[f'bearing_{b}.n_balls']
        sol = optimize.fsolve(lambda d: (bearing_force(p, b, d, cage) - [0.0, load]) / 100.0,
                              [0.0, -np.sign(load) * 4 * UM], xtol=1e-12)
        delta[b] = sol
    sag = {}
    for ped, load in ((1, r1), (2, r2), (4, r4)):
        k, a = p[f'pedestal_{ped}.stiffness'], p[f'pedestal_{ped}.cubic_stiffness']
        f_down = load + p[f'pedestal_{ped}.mass'] * g
        sag[ped] = optimize.brentq(lambda y: k * y + a * y ** 3 + f_down, -1e-3, 0.0,
                                   xtol=1e-18)
    # Rotor I through its journals at a = -l1 (bearing 1) and +l2 (bearing 2).
    j1 = np.array([0.0, sag[1]]) + delta[1]
    j2 = np.array([0.0, sag[2]]) + delta[2]
    thy_i = (j2[0] - j1[0]) / (l1 + l2)             # u_x = x + a thy
    x_i = j1[0] + l1 * thy_i
    thx_i = -(j2[1] - j1[1]) / (l1 + l2)            # u_y = y - a thx
    y_i = j1[1] - l1 * thx_i
    # Rotor II through bearing 4 (a = -l4) and bearing 3 (a = +l5, below rotor I's station).
    j3 = np.array([x_i - l3 * thy_i, y_i + l3 * thx_i]) - delta[3]
    j4 = np.array([0.0, sag[4]]) + delta[4]
    thy_ii = (j3[0] - j4[0]) / (l4 + l5)
    x_ii = j4[0] + l4 * thy_ii
    thx_ii = -(j3[1] - j4[1]) / (l4 + l5)
    y_ii = j4[1] - l4 * thx_ii
    return np.array([x_i, y_i, thx_i, thy_i, x_ii, y_ii, thx_ii, thy_ii,
                     0.0, sag[1], 0.0, sag[2], 0.0, sag[4]])


def with_cages(p0, fractions):
    return p0.replace({f'bearing_{b}.cage_phase': fractions[b - 1] * 2 * math.pi
                       / p0[f'bearing_{b}.n_balls'] for b in (1, 2, 3, 4)})


def spreads(runs):
    """(y, x, tilt, pedestal) spans of a set of equilibria (rows of 14)."""
    s = np.max(runs, axis=0) - np.min(runs, axis=0)
    return np.max(s[[1, 5]]), np.max(s[[0, 4]]), np.max(s[[2, 3, 6, 7]]), np.max(s[8:])


# docs/model.md §8.1: over all combinations of the four cage angles, 0.046 µm in y, 0.20 µm
# in x, 1.36 µrad in the tilts.
DOCUMENTED_SPAN = (0.0464 * UM, 0.204 * UM, 1.36e-6)


def test_static_equilibrium_varies_with_the_cage_angle_as_statics_say():
    p0 = load_parameters('S0')
    rng = np.random.default_rng(800)
    random_sets = rng.random((800, 4))
    # the solver against the independent statics: six synchronised and 16 random sets
    for fractions in [np.full(4, f) for f in np.linspace(0.0, 1.0, 6, endpoint=False)] + \
            list(random_sets[::50]):
        q = static_equilibrium(with_cages(p0, fractions))
        expect = independent_equilibrium(p0, fractions)
        assert q == pytest.approx(expect, abs=1e-11), fractions    # 0.01 nm / 0.01 nrad
    # all combinations: each bearing's own span over a ball pitch (64 positions), summed
    base = independent_equilibrium(p0, np.zeros(4))
    own = []
    for b in range(4):
        sweep = [independent_equilibrium(p0, np.eye(4)[b] * k / 64) for k in range(64)]
        own.append(np.array(sweep) - base)
    mixed = random_sets[7]
    by_parts = base + sum(own[b][int(round(mixed[b] * 64)) % 64] for b in range(4))
    assert independent_equilibrium(p0, np.round(mixed * 64) / 64) == \
        pytest.approx(by_parts, abs=1e-15)                  # the superposition is exact
    total = sum(np.max(o, axis=0) - np.min(o, axis=0) for o in own)
    bound = (np.max(total[[1, 5]]), np.max(total[[0, 4]]), np.max(total[[2, 3, 6, 7]]))
    assert bound == pytest.approx(DOCUMENTED_SPAN, rel=0.01)
    assert np.max(total[8:]) == 0.0                         # pedestals fixed
    # 800 random sets of the solver: inside the bound, and near it (the cage does move them)
    runs = np.array([static_equilibrium(with_cages(p0, f)) for f in random_sets])
    y, x, tilt, pedestal = spreads(runs)
    for got, most in zip((y, x, tilt), bound):
        assert 0.8 * most < got <= most + 1e-12
    assert pedestal < 1e-12


def test_frequency_table_lines_in_the_model_output():
    p = load_parameters('S2')
    fi, fo = p['drive.inner_speed'] / (2 * math.pi), p['drive.outer_speed'] / (2 * math.pi)

    def cage(b, f_inner_ring, f_outer_ring):
        ri, ro = p[f'bearing_{b}.inner_race_radius'], p[f'bearing_{b}.outer_race_radius']
        return (ri * f_inner_ring + ro * f_outer_ring) / (ri + ro)

    nb = {b: p[f'bearing_{b}.n_balls'] for b in (1, 2, 3, 4)}
    fc = {1: cage(1, fi, 0.0), 2: cage(2, fi, 0.0), 3: cage(3, fi, fo), 4: cage(4, fo, 0.0)}
    lines = {   # varying compliance (load fixed in space) and ball pass against the unbalance
        1: [nb[1] * fc[1], nb[1] * abs(fc[1] - fi)],
        2: [nb[2] * fc[2], nb[2] * abs(fc[2] - fi)],
        3: [nb[3] * fc[3], nb[3] * abs(fc[3] - fi), nb[3] * abs(fc[3] - fo)],
        4: [nb[4] * fc[4], nb[4] * abs(fc[4] - fo)],
    }
    assert lines[1] == pytest.approx([533.333, 800.0], rel=1e-5)
    assert lines[3] == pytest.approx([1866.667, 200.0, 133.333], rel=1e-5)
    assert lines[4] == pytest.approx([900.0, 1100.0], rel=1e-5)
    sim = Simulator(p, max_block_samples=4800)
    sim.run(0.6)
    loads = sim.advance(4800).contact_load      # 0.48 s = 4 periods of the P4 orbit
    df = 1.0 / (4800 * sim.sample_period)
    for b, freqs in lines.items():
        x = loads[:, b - 1]
        spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(len(x))))
        for f in freqs:
            k = int(round(f / df))
            assert abs(k * df - f) < 1e-6 * f            # on a bin
            around = np.r_[spec[k - 6:k - 1], spec[k + 2:k + 7]]
            assert spec[k] > 4 * np.median(around), (b, f)
