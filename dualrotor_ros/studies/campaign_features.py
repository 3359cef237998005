"""Are a campaign's labels learnable? Envelope and spectral features from its bags, a nearest-
centroid classifier trained on some run seeds and tested on the others, the confusion matrix.

    python -m dualrotor_ros.studies.campaign_features campaigns/example [--level label|fault]

Features per run, from the project's analysis (``dualrotor_ros.analysis``) over the window after
``--settle`` s (past the start transient and every onset of the example):
  * per bearing and race: the envelope line of its BPFI / BPFO at the run's speeds, as the
    largest prominence (line / local floor) over the pedestal accelerometers, log10;
  * per accelerometer: its share of the summed rms acceleration and its kurtosis (impacts);
  * at the inner disk and the outer rotor: 2X and 3X against 1X, and the backward 1X whirl
    against the forward one (full spectrum);
  * per pedestal probe: the mean position (µm), which a moved support shifts.
The classifier is the plain nearest centroid on features scaled by the training set's spread:
it checks the dataset, not a product. The split is by run seed: runs whose seed is 0 mod 4 are
held out, so their speeds, sizes, locations on the race and instrument noise were never seen.
Only numpy and the project's analysis are needed.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

HOLD_OUT_MOD = 4
PEDESTAL_PROBES = tuple(f'pedestal_{p}_{a}' for p in (1, 2, 4) for a in ('x', 'y'))
ROTOR_PAIRS = (('inner_disk_x', 'inner_disk_y', 'inner'),
               ('outer_rotor_x', 'outer_rotor_y', 'outer'))


def features(bag, settle_s=0.5):
    """(names, values) of one bag (see the module docstring)."""
    from dualrotor_ros.analysis.envelope import recording_envelope, recording_speeds
    from dualrotor_ros.analysis.recording import load_recording
    from dualrotor_ros.analysis.spectra import amplitude_spectrum, full_spectrum
    rec = load_recording(bag)
    rec = rec.window(rec.t_start + settle_s, None)
    names, values = [], []
    best = {}
    accelerometers = tuple(rec.accelerometer_names)
    for ch in accelerometers:
        env = recording_envelope(rec, ch)
        for m in env.markers:
            if m.line in ('bpfi', 'bpfo'):
                p = m.prominence if math.isfinite(m.prominence) else 0.0
                key = f'env_b{m.bearing}_{m.line}'
                best[key] = max(best.get(key, 0.0), p)
    for key in sorted(best):
        names.append(key)
        values.append(math.log10(best[key] + 0.1))
    rms = np.array([np.std(rec.accelerometer(ch)) for ch in accelerometers])
    for ch, r in zip(accelerometers, rms):
        a = rec.accelerometer(ch) - np.mean(rec.accelerometer(ch))
        names += [f'rms_share_{ch}', f'kurtosis_{ch}']
        values += [r / rms.sum(), math.log10(np.mean(a**4) / np.mean(a**2) ** 2)]
    w_i, w_o = recording_speeds(rec)
    for x, y, rotor in ROTOR_PAIRS:
        f = (w_i if rotor == 'inner' else w_o) / (2 * math.pi)
        spec = amplitude_spectrum(rec.probe(x), rec.fs, resolution_hz=2.0)
        one = spec.line(f)[1]
        names += [f'{rotor}_2x_over_1x', f'{rotor}_3x_over_1x', f'{rotor}_backward_1x']
        full = full_spectrum(rec.probe(x), rec.probe(y), rec.fs, resolution_hz=2.0)
        fwd, bwd = full.line(f)[1], full.line(-f)[1]
        values += [math.log10(spec.line(2 * f)[1] / one + 1e-6),
                   math.log10(spec.line(3 * f)[1] / one + 1e-6), math.log10(bwd / fwd + 1e-6)]
    for p in PEDESTAL_PROBES:
        names.append(f'mean_um_{p}')
        values.append(float(np.mean(rec.probe(p))) * 1e6)
    return names, np.array(values)


def read_campaign(directory, settle_s=0.5):
    """(rows, names, X) of the campaign's ok runs, in run order."""
    directory = Path(directory)
    with open(directory / 'index.csv', newline='') as f:
        rows = [r for r in csv.DictReader(f) if r['status'] == 'ok']
    X, names = [], None
    for r in rows:
        names, v = features(directory / r['bag'], settle_s)
        X.append(v)
    return rows, names, np.array(X)


def nearest_centroid(X_train, y_train, X_test):
    """Predicted class of each test row: the nearest class mean, features scaled by the training
    set's per-feature standard deviation."""
    mu, sd = X_train.mean(axis=0), X_train.std(axis=0)
    sd[sd == 0] = 1.0
    A, B = (X_train - mu) / sd, (X_test - mu) / sd
    classes = sorted(set(y_train))
    C = np.array([A[np.array(y_train) == c].mean(axis=0) for c in classes])
    d = ((B[:, None, :] - C[None, :, :]) ** 2).sum(axis=2)
    return [classes[i] for i in np.argmin(d, axis=1)]


def confusion(truth, predicted, classes):
    m = np.zeros((len(classes), len(classes)), dtype=int)
    for t, p in zip(truth, predicted):
        m[classes.index(t), classes.index(p)] += 1
    return m


def markdown(matrix, classes):
    short = [c.replace('bearing_', 'b').replace('.inner_race', ' IR').replace('.outer_race', ' OR')
             for c in classes]
    lines = ['| true \\ predicted | ' + ' | '.join(short) + ' |',
             '|---|' + '---|' * len(classes)]
    for c, row in zip(short, matrix):
        lines.append(f'| {c} | ' + ' | '.join(str(v) if v else '.' for v in row) + ' |')
    return '\n'.join(lines)


def evaluate(rows, X, level='label'):
    """(classes, confusion matrix, accuracy, n_train, n_test) with the seed split."""
    y = [r[level] for r in rows]
    test = np.array([int(r['run_seed']) % HOLD_OUT_MOD == 0 for r in rows])
    y_train = [c for c, t in zip(y, test) if not t]
    y_test = [c for c, t in zip(y, test) if t]
    pred = nearest_centroid(X[~test], y_train, X[test])
    classes = sorted(set(y))
    m = confusion(y_test, pred, classes)
    return classes, m, float(np.trace(m) / max(m.sum(), 1)), int((~test).sum()), int(test.sum())


def main(argv=None):
    ap = argparse.ArgumentParser(prog='campaign_features', description=__doc__.split('\n')[0])
    ap.add_argument('campaign', help='a campaign output directory (index.csv, bags/)')
    ap.add_argument('--level', nargs='+', default=['fault', 'label'], choices=('fault', 'label'),
                    help='class level(s): fault kind, or label (location) (default both)')
    ap.add_argument('--settle', type=float, default=0.5, help='s dropped at the start')
    args = ap.parse_args(argv)
    if not (Path(args.campaign) / 'index.csv').is_file():
        print(f'campaign_features: {args.campaign}: no index.csv', file=sys.stderr)
        return 2
    rows, names, X = read_campaign(args.campaign, args.settle)
    print(f'{len(rows)} runs, {len(names)} features')
    for level in args.level:
        classes, m, acc, n_train, n_test = evaluate(rows, X, level)
        print(f'\n{level}: accuracy {acc:.3f} on {n_test} held-out runs '
              f'(trained on {n_train})\n')
        print(markdown(m, classes))
    return 0


if __name__ == '__main__':
    sys.exit(main())
