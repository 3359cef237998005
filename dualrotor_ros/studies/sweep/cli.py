"""``dualrotor sweep`` arguments: the parser and the spec they give (a one-line error on bad
input)."""
from __future__ import annotations

import argparse
import math
from dataclasses import replace

from dualrotor_ros.tools.cliargs import finite_float, float_in_range, int_in_range, writable_dir
from dualrotor_ros.model import ParameterError, load_parameters

from .spec import START_NAMES, SweepSpec, grid, spec_from_named


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='dualrotor sweep',
        description='Bifurcation diagrams (any parameter; from each point\'s static '
                    'equilibrium and/or by continuation up and down), 2-D class maps over '
                    'parameter x inner-rotor speed, and resonance curves (a drive speed stepped '
                    'up and down with the state carried forward). Writes <out>/<name>.csv (one '
                    'row per point or speed), <name>_points.csv.gz (Poincaré returns) and '
                    '<name>.png; resumes.')
    p.add_argument('--sweep', help='named sweep of scenarios.yaml (S2-b1..b4, S3-I, S3-O)')
    p.add_argument('--scenario', help='scenario (S2, paper_fit, S3-I, ...); default: the '
                                      "sweep's own, else S2")
    p.add_argument('--parameter', help='dotted parameter, e.g. bearing_1.clearance')
    p.add_argument('--start', type=finite_float, help='first value, SI (m, rad/s, ...)')
    p.add_argument('--stop', type=finite_float, help='last value, SI')
    p.add_argument('--step', type=float_in_range(0.0, low_open=True), help='step, SI')
    p.add_argument('--support-beta', type=float_in_range(0.0, 1.0, high_open=True), nargs='+',
                   metavar='BETA',
                   help='support nonlinearity index values (one sweep each)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='extra parameter override (SI), repeatable')
    p.add_argument('--transient-teq', type=int, default=200,
                   help='equivalent periods discarded per point (default 200)')
    p.add_argument('--points', type=int, default=100,
                   help='Poincaré points per point, one per T_eq (default 100)')
    p.add_argument('--no-lyapunov', action='store_true', help='skip the Lyapunov estimate')
    p.add_argument('--starts', nargs='+', choices=START_NAMES, default=['static'],
                   help='bifurcation: static-equilibrium start per value and/or continuation '
                        'up / down (default static)')
    p.add_argument('--check-transient', action='store_true',
                   help='classify again after twice the transient (and extend lambda near 0)')
    p.add_argument('--continuation-teq', type=int, default=60,
                   help='continuation: equivalent periods dropped at each value (default 60)')
    p.add_argument('--inner-speeds', type=float, nargs=3, metavar=('START', 'STOP', 'STEP'),
                   help='map: inner-rotor speeds in rad/s (outer at --speed-ratio)')
    p.add_argument('--speed-ratio', type=float, default=1.2,
                   help='map: outer / inner speed (default 1.2)')
    p.add_argument('--hold-revs', type=int, default=40,
                   help='resonance: inner-rotor turns held per speed (default 40)')
    p.add_argument('--record-revs', type=int, default=10,
                   help='resonance: last turns recorded per speed (default 10)')
    p.add_argument('--directions', nargs='+', choices=('up', 'down'), default=['up', 'down'])
    p.add_argument('--dt', type=float, default=1e-5, help='RK4 step, s (default 1e-5)')
    p.add_argument('--jobs', type=int_in_range(1, 1024),
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS', help='Dask scheduler address')
    p.add_argument('--name', help='output file stem (default: <sweep or parameter>_<scenario>)')
    p.add_argument('--out', type=writable_dir, default='sweeps',
                   help='output directory (default sweeps/)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def scheduler_address_ok(address: str) -> bool:
    host, sep, port = address.rpartition(':')
    return bool(sep) and port.isdigit() and 0 < int(port) < 65536 and bool(host.split('//')[-1])


def spec_from_args(args: argparse.Namespace) -> SweepSpec:
    explicit = (args.parameter, args.start, args.stop, args.step)
    for name, v in (('--transient-teq', args.transient_teq), ('--points', args.points),
                    ('--hold-revs', args.hold_revs), ('--record-revs', args.record_revs),
                    ('--continuation-teq', args.continuation_teq)):
        if v < 1:
            raise ParameterError(f'{name} must be >= 1, got {v}')
    if not (math.isfinite(args.speed_ratio) and 0 < args.speed_ratio <= 10):
        raise ParameterError(f'--speed-ratio must be in (0, 10], got {args.speed_ratio}')
    if args.inner_speeds and not all(math.isfinite(v) and v > 0 for v in args.inner_speeds):
        raise ParameterError(f'--inner-speeds START STOP STEP must be finite and > 0 rad/s, '
                             f'got {args.inner_speeds}')
    if args.points < 4:
        raise ParameterError(f'--points must be >= 4 (the classifier needs 4), got {args.points}')
    if not (math.isfinite(args.dt) and 0 < args.dt <= 1e-4):
        raise ParameterError(f'--dt must be in (0, 1e-4] s, got {args.dt}')
    settings = {'dt': args.dt, 'transient_teq': args.transient_teq, 'points': args.points,
                'lyapunov': not args.no_lyapunov, 'hold_revs': args.hold_revs,
                'record_revs': args.record_revs, 'directions': tuple(args.directions),
                'starts': tuple(args.starts), 'check_transient': args.check_transient,
                'continuation_teq': args.continuation_teq}
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep:
            raise ParameterError(f"--set expects KEY=VALUE, got '{item}'")
        overrides[key.strip()] = float(value)
    if args.sweep:
        spec = spec_from_named(args.sweep, args.scenario, **settings)
    elif all(v is not None for v in explicit):
        if args.start != args.stop and args.step > abs(args.stop - args.start):
            raise ParameterError(f'--step {args.step:g} is larger than the range '
                                 f'--start {args.start:g} .. --stop {args.stop:g}')
        if abs(args.stop - args.start) / args.step > 1e6:
            raise ParameterError(f'--step {args.step:g} gives more than 1e6 points')
        spec = SweepSpec(args.scenario or 'S2', args.parameter,
                         grid(args.start, args.stop, args.step), **settings)
    else:
        raise ParameterError('give --sweep NAME, or --parameter, --start, --stop and --step')
    if args.scheduler is not None and not scheduler_address_ok(args.scheduler):
        raise ParameterError(f"--scheduler must be a Dask scheduler address such as "
                             f"tcp://127.0.0.1:8786, got '{args.scheduler}'")
    if args.support_beta:
        spec = replace(spec, support_betas=tuple(args.support_beta))
    if args.inner_speeds:
        spec = replace(spec, speeds=grid(*args.inner_speeds), speed_ratio=args.speed_ratio)
    name = args.name or f'{args.sweep or args.parameter}_{spec.scenario}'
    spec = replace(spec, overrides=overrides, name=name)
    for v in (spec.values[0], spec.values[-1]):     # fail early on a bad scenario, key or value
        load_parameters(spec.scenario, {**overrides, spec.parameter: v})
    return spec
