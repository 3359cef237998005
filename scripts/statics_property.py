"""Property check of the static solve on random parameter sets inside the declared ranges.

    .venv/bin/python scripts/statics_property.py --count 500 --seed 1 [--law ball|roller|both]

draws seeded random sets (per bearing: ball count, clearance, contact stiffness, cage phase;
per support: linear and cubic stiffness, damping), solves the static equilibrium of each and
checks it against the independent NumPy model (``model/reference.py``): residual force, and a
minimum of the potential (every small move costs work against that model's forces). Prints
every failure and the failure count; exits 1 if there is any. tests/model/test_statics_property.py
runs the same check on a few sets in CI.
"""
import argparse
import math
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from dualrotor_ros.model import PARAMETER_SPECS, load_parameters  # noqa: E402
from dualrotor_ros.model import layout as L  # noqa: E402
from dualrotor_ros.model.reference import ReferenceModel, SpeedProfile  # noqa: E402
from dualrotor_ros.model.statics import StaticSolveError, static_equilibrium  # noqa: E402

BEARINGS = (1, 2, 3, 4)
PEDESTALS = (1, 2, 4)
ROLLER_EXPONENT = 10.0 / 9.0
# Declared ranges (PARAMETER_SPECS) with an open or zero lower end get a floor for log sampling:
# a contact or support softer than this carries the rig's ~100 N with more than the default
# divergence limit (5 mm) of sag, which the solve refuses by design (test_model_statics).
LOG_FLOORS = {'contact_stiffness': 1e7, 'roller_contact_stiffness': 1e6, 'stiffness': 1e5,
              'cubic_stiffness': 1e6, 'damping': 1.0}
RESIDUAL_TOL_N = 1e-6          # the independent model's residual (N, N m)


def _log_uniform(rng, key):
    spec = PARAMETER_SPECS[key]
    low = max(spec.low, LOG_FLOORS[key.split('.')[1]])
    return float(math.exp(rng.uniform(math.log(low), math.log(spec.high))))


def _uniform(rng, key):
    spec = PARAMETER_SPECS[key]
    return float(rng.uniform(spec.low, spec.high))


def random_overrides(rng, law='ball'):
    """One random set (dotted overrides on S2) inside the declared ranges."""
    out = {}
    for b in BEARINGS:
        n_balls = PARAMETER_SPECS[f'bearing_{b}.n_balls']
        out[f'bearing_{b}.n_balls'] = int(rng.integers(n_balls.low, n_balls.high + 1))
        out[f'bearing_{b}.clearance'] = _uniform(rng, f'bearing_{b}.clearance')
        out[f'bearing_{b}.cage_phase'] = _uniform(rng, f'bearing_{b}.cage_phase')
        if law == 'roller':
            out[f'bearing_{b}.contact_exponent'] = ROLLER_EXPONENT
            key = f'bearing_{b}.roller_contact_stiffness'
        else:
            key = f'bearing_{b}.contact_stiffness'
        out[key] = _log_uniform(rng, key)
    for p in PEDESTALS:
        out[f'pedestal_{p}.stiffness'] = _log_uniform(rng, f'pedestal_{p}.stiffness')
        cubic = f'pedestal_{p}.cubic_stiffness'
        out[cubic] = 0.0 if rng.random() < 0.25 else _log_uniform(rng, cubic)
        damping = f'pedestal_{p}.damping'
        out[damping] = 0.0 if rng.random() < 0.1 else _log_uniform(rng, damping)
    return out


def roller_law_available():
    """The roller law has its own stiffness key once the kernel supports line contact."""
    return 'bearing_1.roller_contact_stiffness' in PARAMETER_SPECS


def check(overrides):
    """None if the solve is right for this set, else a one-line reason."""
    try:
        with warnings.catch_warnings():
            # A step-size warning about simulation.dt concerns the dynamics, not the statics.
            warnings.simplefilter('ignore')
            params = load_parameters('S2', overrides=overrides)
        q = static_equilibrium(params)
    except StaticSolveError as exc:
        return f'StaticSolveError: {exc}'
    ref = ReferenceModel(params, speed=SpeedProfile((0.0, 0.0)))    # at rest: no unbalance
    if hasattr(params, 'contact_stiffness'):
        # The reference reads bearing_b.contact_stiffness whatever the law; a roller's own
        # stiffness (roller_contact_stiffness) is the parameter set's, not the kernel's.
        for b, bearing in zip(BEARINGS, ref.bearings):
            bearing['Cb'] = params.contact_stiffness(b)
    zero = np.zeros(L.N_DOF)
    residual = np.max(np.abs(ref.forces(0.0, q, zero)))
    if not residual <= RESIDUAL_TOL_N:
        return f'independent residual {residual:.3g} N'
    # A minimum of the potential: moving away from q costs work against the independent
    # model's forces in every direction (a saddle or a maximum would give some back). The work
    # -integral F . step over the straight path comes from 6-point Gauss-Legendre, so no energy
    # function is needed. Steps of 1e-3 of the clearance scale, tilts by the longest lever.
    scale = 1e-3 * max(max(params[f'bearing_{b}.clearance'] for b in BEARINGS), 1e-6)
    lever = max(params[f'layout.l{i}'] for i in range(1, 6))
    nodes, weights = np.polynomial.legendre.leggauss(6)
    nodes, weights = 0.5 * (nodes + 1.0), 0.5 * weights
    rng = np.random.default_rng(0)
    directions = list(np.eye(L.N_DOF)) + list(rng.normal(size=(6, L.N_DOF)))
    for d in directions:
        step = scale * d / np.linalg.norm(d)
        step[list(L.ROTATIONAL_DOFS)] /= lever
        for sign in (1.0, -1.0):
            work = sum(w * (ref.forces(0.0, q + t * sign * step, zero) @ (sign * step))
                       for t, w in zip(nodes, weights))
            slack = RESIDUAL_TOL_N * np.sum(np.abs(step)) + 1e-18
            if work > slack:
                return f'not a minimum: a perturbation gives back {work:.3g} J'
    return None


def run(count, seed, law):
    """(failures, list of (index, overrides, reason)) over ``count`` sets of one law."""
    rng = np.random.default_rng(seed)
    failed = []
    for i in range(count):
        overrides = random_overrides(rng, law)
        reason = check(overrides)
        if reason is not None:
            failed.append((i, overrides, reason))
    return failed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--count', type=int, default=500, help='parameter sets per law (500)')
    ap.add_argument('--seed', type=int, default=1, help='random seed (1)')
    ap.add_argument('--law', choices=('ball', 'roller', 'both'), default='both')
    args = ap.parse_args(argv)
    laws = ('ball', 'roller') if args.law == 'both' else (args.law,)
    total = 0
    for law in laws:
        if law == 'roller' and not roller_law_available():
            print('roller: no roller contact law in this model (no roller_contact_stiffness)')
            total += 1
            continue
        t0 = time.perf_counter()
        failed = run(args.count, args.seed, law)
        for i, overrides, reason in failed:
            print(f'{law} set {i}: {reason}\n  overrides: {overrides}')
        print(f'{law}: {len(failed)} failures in {args.count} sets '
              f'(seed {args.seed}, {time.perf_counter() - t0:.1f} s)')
        total += len(failed)
    return 1 if total else 0


if __name__ == '__main__':
    sys.exit(main())
