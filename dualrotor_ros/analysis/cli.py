"""``dualrotor analyze BAG``: figures, a JSON of the numbers, CSV tables and a short summary.

Example: dualrotor analyze run1/ --probe inner_disk_x inner_disk_y --start 9 --end 15 \
             --what orbit,spectrum,bode --out results/ --svg
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from dualrotor_ros.tools.cliargs import int_in_range, positive_float, writable_dir
from .errors import AnalysisError
from dualrotor_ros.contract.units import M_PER_UM, UM_PER_M

WHAT = ('timebase', 'orbit', 'spectrum', 'full-spectrum', 'waterfall', 'bode', 'poincare', 'chaos',
        'envelope', 'whirl', 'vector-change')
MAX_AUTO_STEPS = 3   # fault change times analysed for a vector change unless --step is given
# Sanity bounds, checked before the recording is read: far beyond any recording (10 kHz
# sampling) or orbit, small enough to keep the arithmetic finite.
MAX_FREQUENCY_HZ = 1e6
MAX_TOL_UM = 1e4
MAX_REVS = 100_000


_frequency = positive_float(MAX_FREQUENCY_HZ, unit='Hz')


def _parser():
    p = argparse.ArgumentParser(
        prog='dualrotor analyze',
        description='Analyse a rig recording (bag directory or .mcap): orbits, spectra, '
                    'cascade, 1X Bode/polar, Poincaré map with motion class, 0-1 test; '
                    'envelope spectra with the bearing defect lines, whirl split, 1X/2X '
                    'vector change across fault steps, beside the recorded ground truth.')
    p.add_argument('bag', help='bag directory or .mcap file')
    p.add_argument('--probe', nargs='+', action='extend', metavar='NAME',
                   help='probes to analyse (default: all); X/Y pairs give orbits and full spectra')
    p.add_argument('--start', type=float, help='window start, s from the first sample')
    p.add_argument('--end', type=float, help='window end, s from the first sample')
    p.add_argument('--what', action='append', metavar='LIST',
                   help=f'comma-separated subset of {",".join(WHAT)} (default: all that the '
                        'recording supports)')
    p.add_argument('--out', type=writable_dir,
                   help='output directory (default: <bag name>-analysis)')
    p.add_argument('--svg', action='store_true', help='also write SVG figures')
    p.add_argument('--rotor', choices=('inner', 'outer'),
                   help='keyphasor reference for all probes (default: the probe\'s own rotor, '
                        'from rig_info; pedestals use the inner rotor)')
    p.add_argument('--resolution', type=_frequency, metavar='HZ',
                   help='spectrum bin spacing (default: the whole window, one average)')
    p.add_argument('--window', default='hann',
                   help='FFT window: hann (default), flattop (amplitude accuracy), boxcar, ...')
    p.add_argument('--fmax', type=_frequency, metavar='HZ', help='upper frequency of the plots')
    p.add_argument('--section', choices=('inner', 'outer', 'teq'),
                   help='Poincaré section: a rotor\'s keyphasor or every T_eq '
                        '(default: teq when both keyphasors exist)')
    p.add_argument('--discard', type=int_in_range(0), default=0, metavar='N',
                   help='Poincaré points dropped from the start (transient)')
    p.add_argument('--tol-um', type=positive_float(MAX_TOL_UM, unit='µm'),
                   default=0.002, metavar='UM',
                   help='Poincaré repeat tolerance for Pk (default 0.002 µm = 2 nm, the model '
                        'recipe; raise it above the noise for measured data)')
    p.add_argument('--orbit-revs', type=int_in_range(1, MAX_REVS), default=10, metavar='N',
                   help='revolutions shown in the orbit plots (default 10, the last ones)')
    p.add_argument('--envelope-band', type=float, nargs=2, metavar=('LOW', 'HIGH'),
                   help='envelope band-pass, Hz (default: from 10x the highest defect line or '
                        'fs/50 up to 0.4 fs)')
    p.add_argument('--envelope-resolution', type=_frequency,
                   metavar='HZ',
                   help='envelope spectrum bin spacing (default: the whole window)')
    p.add_argument('--step', type=float, action='append', metavar='T',
                   help='vector change across a step at T s (recording time; repeatable; '
                        f'default: the first {MAX_AUTO_STEPS} change times of the recorded '
                        'ground truth)')
    p.add_argument('--step-revs', type=int_in_range(1, MAX_REVS), default=8, metavar='N',
                   help='revolutions averaged on each side of a step (default 8; 2 settling '
                        'revolutions after it are left out)')
    return p


def _what(args):
    if not args.what:
        return list(WHAT), False
    items = [w.strip() for chunk in args.what for w in chunk.split(',') if w.strip()]
    bad = [w for w in items if w not in WHAT]
    if bad:
        raise AnalysisError(f"unknown --what {', '.join(bad)}; choose from {', '.join(WHAT)}")
    return list(dict.fromkeys(items)), True


def _pairs(names):
    bases = []
    for n in names:
        if n.endswith('_x') and n[:-2] + '_y' in names:
            bases.append((n, n[:-2] + '_y'))
    return bases


def _rotor_of(rec, probe, forced):
    if forced:
        return forced
    body = str(rec.probe_info(probe).get('body', probe))
    return 'outer' if body.startswith('outer') else 'inner'


def _write_csv(path, header, columns):
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*columns):
            w.writerow([f'{v:.9g}' if isinstance(v, (float, np.floating)) else v for v in row])


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return None if not np.isfinite(obj) else float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


class _Run:
    """Holds the outputs of one analyze call; each task adds figures, numbers and lines."""

    def __init__(self, rec, args, out):
        from .faults_analysis import ground_truth
        self.rec, self.args, self.out = rec, args, out
        self.numbers, self.lines, self.files = {}, [], []
        self.truth = ground_truth(rec)

    def fig(self, name, draw, *a, **kw):
        from . import plots
        fig, numbers = draw(*a, **kw)
        self.files += plots.save(fig, self.out / name, svg=self.args.svg)
        return numbers

    # -- tasks ------------------------------------------------------------------------------
    def timebase(self, probes):
        from . import plots
        rotor = self.args.rotor or 'inner'
        sub = self._last_revs(rotor)
        kp = np.asarray(sub.keyphasors.get(rotor, ()))
        kp = kp[(kp >= sub.t_start) & (kp <= sub.t_end)]
        sig = [(sub.probe(p) - np.mean(sub.probe(p))) * UM_PER_M for p in probes]
        self.fig('timebase', plots.plot_timebase, sub.time(), sig, probes, kp,
                 title=f'Timebase, DC removed (keyphasor marks: {rotor})')
        self.numbers['timebase'] = {'t_s': [sub.t_start, sub.t_end], 'probes': list(probes),
                                    'kp_t_s': kp.tolist(),
                                    'pk_pk_um': {p: float(np.ptp(x)) for p, x in
                                                 zip(probes, sig)}}
        self.lines.append(f'  timebase: {sub.duration:.4g} s, {len(probes)} probe(s)')

    def orbit(self, probes):
        from . import plots
        from .orbit import recording_orbit
        res = {}
        for xn, yn in _pairs(probes):
            rotor = _rotor_of(self.rec, xn, self.args.rotor)
            base = xn[:-2]
            sub = self._last_revs(rotor)
            for order in (None, 1):
                try:
                    orb = recording_orbit(sub, (xn, yn), rotor, order)
                except AnalysisError as exc:
                    if order is None:
                        raise
                    self.lines.append(f'  orbit {base} 1X: skipped ({exc})')
                    continue
                tag = f'{base}_{"1x" if order else "unfiltered"}'
                d = self.fig(f'orbit_{tag}', plots.plot_orbit, orb,
                             title=f'Orbit {base} {orb.filter} (KP {rotor})')
                d.pop('t_s'), d.pop('x_um'), d.pop('y_um')
                res[tag] = d
                xpp, ypp, _ = orb.peak_to_peak_um()
                self.lines.append(f'  orbit {base} {orb.filter}: {xpp:.3g} x {ypp:.3g} µm pp, '
                                  f'{orb.direction()}')
        if not res:
            raise AnalysisError('orbits need X/Y probe pairs (<name>_x and <name>_y); got '
                                f'{", ".join(probes)}')
        self.numbers['orbit'] = res

    def _last_revs(self, rotor):
        kp = np.asarray(self.rec.keyphasors.get(rotor, ()))
        kp = kp[(kp >= self.rec.t_start) & (kp <= self.rec.t_end)]
        n = self.args.orbit_revs
        if len(kp) > n:
            return self.rec.window(kp[-n - 1] - 0.5 / self.rec.fs, kp[-1] + 1.5 / self.rec.fs)
        return self.rec

    def spectrum(self, probes):
        from . import plots
        from .spectra import recording_spectrum
        res = {}
        for p in probes:
            s = recording_spectrum(self.rec, p, window=self.args.window,
                                   resolution_hz=self.args.resolution)
            res[p] = self.fig(f'spectrum_{p}', plots.plot_spectrum, s, f_max_hz=self.args.fmax)
            _write_csv(self.out / f'spectrum_{p}.csv', ['freq_hz', 'amplitude_um_pp'],
                       [s.freq_hz, s.amplitude_um_pp])
            top = ', '.join(f'{f:.4g} Hz {2 * a:.3g}' for f, a in s.peaks(3))
            self.lines.append(f'  spectrum {p} ({s.label()}): {top} µm pp')
        self.numbers['spectrum'] = res

    def full_spectrum(self, probes):
        from . import plots
        from .spectra import recording_full_spectrum
        res = {}
        for xn, yn in _pairs(probes):
            s = recording_full_spectrum(self.rec, xn, yn, window=self.args.window,
                                        resolution_hz=self.args.resolution)
            base = xn[:-2]
            res[base] = d = self.fig(f'full_spectrum_{base}', plots.plot_full_spectrum, s,
                                     f_max_hz=self.args.fmax)
            top = ', '.join(f'{ln["freq_hz"]:+.4g} Hz {ln["amplitude_um_pp"]:.3g}'
                            for ln in d['lines'][:3])
            self.lines.append(f'  full spectrum {base}: {top} µm pp (+ forward)')
        if not res:
            raise AnalysisError('a full spectrum needs an X/Y probe pair')
        self.numbers['full-spectrum'] = res

    def waterfall(self, probes):
        from . import plots
        from .waterfall import recording_waterfall
        res = {}
        for p in probes:
            rotor = _rotor_of(self.rec, p, self.args.rotor)
            wf = recording_waterfall(self.rec, p, rotor, window=self.args.window,
                                     resolution_hz=self.args.resolution)
            res[p] = self.fig(f'waterfall_{p}', plots.plot_waterfall, wf, f_max_hz=self.args.fmax)
            self.lines.append(f'  waterfall {p}: {len(wf.speed_rpm)} spectra, '
                              f'{wf.speed_rpm.min():.0f}-{wf.speed_rpm.max():.0f} r/min')
        self.numbers['waterfall'] = res

    def bode(self, probes):
        from . import plots
        from .vectors import bode_data, recording_vectors
        res = {}
        for p in probes:
            rotor = _rotor_of(self.rec, p, self.args.rotor)
            vs = recording_vectors(self.rec, p, rotor)
            span = np.ptp(vs.speed_rpm)
            b = bode_data(vs, bin_rpm=max(span / 100, 1.0) if span > 1 else None)
            res[p] = {'vector': vs.label(), 'rotor': rotor,
                      'bode': self.fig(f'bode_{p}', plots.plot_bode, b),
                      'polar': self.fig(f'polar_{p}', plots.plot_polar, b)}
            _write_csv(self.out / f'vectors_{p}.csv',
                       ['t_s', 'speed_rpm', 'amplitude_um_pp', 'phase_lag_deg'],
                       [vs.t_s, vs.speed_rpm, vs.amplitude_um_pp, vs.phase_lag_deg])
            self.lines.append(f'  {p}: {vs.label()} (mean over {len(vs.t_s)} turns, KP {rotor})')
        self.numbers['bode'] = res

    def envelope(self, probes):
        from .envelope import recording_envelope
        channels = self.rec.accelerometer_names or list(probes)
        truth = self.truth
        expected = _expected_lines(truth)
        res = {}
        for ch in channels:
            s = recording_envelope(self.rec, ch, band_hz=self.args.envelope_band,
                                   resolution_hz=self.args.envelope_resolution)
            res[ch] = self.fig(f'envelope_{ch}', s.plot, f_max_hz=self.args.fmax)
            top = ', '.join(f'{f:.4g} Hz {s.display(a)}'
                            for f, a in s.peaks(4, f_max_hz=self.args.fmax or s.top_hz))
            self.lines.append(f'  envelope {ch} ({s.label()}): {top}')
            shown = sorted((m for m in s.markers if m.present), key=lambda m: -m.prominence)[:4]
            for m in s.markers:
                if (m.bearing, m.line) in expected and m not in shown:
                    shown.append(m)
            # Lines that coincide within a bin (same geometry, BPF_i = 2 BSF here) print once,
            # the one the ground truth expects first.
            shown.sort(key=lambda m: ((m.bearing, m.line) not in expected, -m.prominence))
            done = set()
            for m in shown:
                if id(m) in done:
                    continue
                same = [o for o in s.markers if o is not m
                        and abs(o.freq_hz - m.freq_hz) <= s.resolution_hz]
                done.update(id(o) for o in same)
                why = ' <- ground truth: ' + expected[(m.bearing, m.line)] \
                    if (m.bearing, m.line) in expected else ''
                self.lines.append(
                    f'    {m.label} {m.freq_hz:.4g} Hz: found {m.found_hz:.4g} Hz '
                    f'{s.display(m.amplitude)}, {m.prominence:.3g}x local floor '
                    f'({"present" if m.present else "absent"}){why}'
                    + (f' [same line: {", ".join(o.label for o in same)}]' if same else ''))
        self.numbers['envelope'] = res

    def whirl(self, probes):
        from .faults_analysis import recording_whirl
        res = {}
        for xn, yn in _pairs(probes):
            rotor = _rotor_of(self.rec, xn, self.args.rotor)
            w = recording_whirl(self.rec, xn, yn, rotor, resolution_hz=self.args.resolution)
            res[xn[:-2]] = self.fig(f'whirl_{xn[:-2]}', w.plot)
            self.lines.append(f'  {w.text()} (KP {rotor})')
        if not res:
            raise AnalysisError('a whirl split needs an X/Y probe pair')
        self.numbers['whirl'] = res

    def vector_change(self, probes):
        from .faults_analysis import recording_vector_change
        truth = self.truth
        if self.args.step:
            steps = [(t, 'given by --step') for t in self.args.step]
        elif truth is not None and truth.steps():
            steps = truth.steps()
        else:
            raise AnalysisError('no step to analyse: the recording has no fault changes '
                                "(topic 'faults') and no --step T was given")
        inside = [(t, why) for t, why in steps if self.rec.t_start < t < self.rec.t_end]
        if not inside:
            raise AnalysisError(f'none of the {len(steps)} step time(s) lies inside the window '
                                f'{self.rec.t_start:.4g}-{self.rec.t_end:.4g} s')
        if not self.args.step and len(inside) > MAX_AUTO_STEPS:
            self.lines.append(f'  vector change: the first {MAX_AUTO_STEPS} of {len(inside)} '
                              'change times (choose others with --step T)')
            inside = inside[:MAX_AUTO_STEPS]
        res = {}
        for t, why in inside:
            for p in probes:
                rotor = _rotor_of(self.rec, p, self.args.rotor)
                try:
                    vc = recording_vector_change(self.rec, p, t, rotor, revs=self.args.step_revs,
                                                 cause=why)
                except AnalysisError as exc:
                    self.lines.append(f'  vector change {p} at {t:.4g} s: skipped ({exc})')
                    continue
                res[f'{p}@{t:.6g}'] = self.fig(f'vector_change_{p}_{t:.4g}s', vc.plot)
                self.lines.append(f'  {vc.text()}')
        if not res:
            raise AnalysisError('no step had enough whole revolutions on both sides')
        self.numbers['vector-change'] = res

    def _section(self, probes):
        from .poincare import recording_poincare
        if self.args.section:
            at = self.args.section
        else:
            both = all(len(self.rec.keyphasors.get(r, ())) >= 3 for r in ('inner', 'outer'))
            at = 'teq' if both else 'inner'
            if at == 'teq':
                try:
                    return recording_poincare(self.rec, probes, 'teq', self.args.discard)
                except AnalysisError as exc:
                    self.lines.append(f'  (T_eq section not possible: {exc}; using inner KP)')
                    at = 'inner'
        return recording_poincare(self.rec, probes, at, self.args.discard)

    def poincare(self, probes):
        from . import plots
        # Orbit pairs first: the closed-curve test looks at the first two coordinates.
        ordered = [p for pair in _pairs(probes) for p in pair]
        ordered += [p for p in probes if p not in ordered]
        pm = self._section(ordered)
        cls = pm.classify(tol_m=self.args.tol_um * M_PER_UM)
        d = self.fig('poincare', plots.plot_poincare, pm, cls)
        _write_csv(self.out / 'poincare.csv', ['t_s'] + [f'{p}_um' for p in pm.probes],
                   [pm.t_s] + [pm.points_um[:, i] for i in range(len(pm.probes))])
        self.numbers['poincare'] = {'at': pm.at, 'revs_per_point': pm.revs_per_point,
                                    'n_points': len(pm.t_s), 'probes': list(pm.probes),
                                    'classification': d['classification']}
        ev = cls.evidence
        rpm = self.rec.speed_rpm_at(pm.t_s, 'inner') if self.rec.keyphasors.get('inner') \
            is not None and len(self.rec.keyphasors['inner']) > 1 else None
        if rpm is not None and np.ptp(rpm) > 0.01 * np.mean(rpm):
            note = (f'speed varies {rpm.min():.0f}-{rpm.max():.0f} r/min over the section; '
                    'the classification assumes steady speed')
            self.numbers['poincare']['warning'] = note
            self.lines.append(f'  warning: {note}')
        extra = [f'curve {ev["curve_fraction"]:.2f}' if 'curve_fraction' in ev else '',
                 f'K {ev["zero_one_K"]:.2f}' if ev.get('zero_one_K') is not None else '']
        self.lines.append(f'  Poincaré ({len(pm.t_s)} points at {pm.at}): {cls} '
                          f'{" ".join(e for e in extra if e)}'.rstrip())
        self._pm = pm

    def chaos(self, probes):
        from . import plots
        from .chaos import zero_one_test
        from .poincare import recording_poincare
        pm = getattr(self, '_pm', None)
        if pm is None:
            pm = self._section(probes)
        if len(pm.t_s) < 100 and not self.args.section and pm.at != 'inner':
            # Once-per-turn samples also qualify (PEERS 4.4) and there are q times more.
            pm = recording_poincare(self.rec, pm.probes, 'inner', self.args.discard)
        res = {}
        for i, p in enumerate(pm.probes):
            r = zero_one_test(pm.points[:, i])
            res[p] = self.fig(f'zero_one_{p}', plots.plot_zero_one, r,
                              title=f'0-1 test {p} at {pm.at}: {r.verdict}')
            self.lines.append(f'  0-1 test {p}: K = {r.K:.3f} ({r.verdict}, {r.n_samples} '
                              f'samples at {pm.at})')
        self.numbers['chaos'] = res


def _expected_lines(truth):
    """{(bearing, line): why} for the defects the ground truth says are there."""
    out = {}
    if truth is None:
        return out
    for b in (1, 2, 3, 4):
        for race, line in (('inner_race', 'bpfi'), ('outer_race', 'bpfo')):
            depth = truth.state.get(f'bearing_{b}.{race}_defect_depth', 0.0) or 0.0
            if depth > 0:
                out[(b, line)] = f'bearing_{b} {race.replace("_", " ")} defect {depth:.3g} m'
    return out


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        from .recording import load_recording
        what, explicit = _what(args)
        rec = load_recording(args.bag, probes=args.probe, start=args.start, end=args.end)
    except AnalysisError as exc:
        print(f'dualrotor analyze: {exc}', file=sys.stderr)
        return 2
    bag = Path(args.bag)
    out = Path(args.out) if args.out else Path(f'{bag.stem if bag.suffix else bag.name}-analysis')
    out.mkdir(parents=True, exist_ok=True)
    try:
        run = _Run(rec, args, out)
    except AnalysisError as exc:
        print(f'dualrotor analyze: {exc}', file=sys.stderr)
        return 2
    print(f'{args.bag}: {len(rec.probe_names)} probe(s) at {rec.fs:g} Hz, window '
          f'{rec.t_start:.4g}-{rec.t_end:.4g} s; keyphasors: '
          + ', '.join(f'{r} {len(v)}' for r, v in rec.keyphasors.items()))
    if run.truth is not None:
        for line in run.truth.lines():
            print(line)
    elif rec.faults == []:
        print("  ground truth: no 'faults' topic in the recording")
    failed, skipped = [], []
    for w in what:
        try:
            getattr(run, w.replace('-', '_'))(rec.probe_names)
        except AnalysisError as exc:
            (failed if explicit else skipped).append((w, str(exc)))
            print(f'  {w}: {"FAILED" if explicit else "skipped"}: {exc}',
                  file=sys.stderr if explicit else sys.stdout)
        else:
            while run.lines:
                print(run.lines.pop(0))
    summary = {'bag': str(args.bag), 'fs_hz': rec.fs, 'window_s': [rec.t_start, rec.t_end],
               'probes': rec.probe_names, 'rig_info': rec.rig_info,
               'keyphasor_counts': {r: len(v) for r, v in rec.keyphasors.items()},
               'ground_truth': run.truth.to_dict() if run.truth is not None else None,
               'results': run.numbers, 'skipped': dict(skipped), 'failed': dict(failed),
               'files': [str(f) for f in run.files]}
    with open(out / 'summary.json', 'w') as fh:
        json.dump(_jsonable(summary), fh, indent=1, ensure_ascii=False)
    print(f'wrote {len(run.files)} figure(s), summary.json and CSV tables to {out}/')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
