"""Are a campaign's labels learnable? Order-normalised condition-monitoring features from its
bags, a small classifier trained on some run seeds and tested on the others, the confusion
matrix.

    python -m dualrotor_ros.studies.campaign_features campaigns/example [--level fault label]

Features per run, with the project's analysis (``dualrotor_ros.analysis``) over the window after
``--settle`` s (past the start transient and every onset of the example), every spectrum in
shaft orders (resampled to the inner rotor's angle from its keyphasor, so ramps stay sharp):
  * per bearing, race and pedestal: the envelope order spectrum (band ``ENVELOPE_BAND_HZ``) of
    the pedestal's accelerometers at the bearing's defect order (BPFI or BPFO over the inner
    rotor's speed, ``model.bearing`` with both rings turning), 1x to 3x, against the local
    background (log10 of the summed prominence, the larger of X and Y); the same in the plain
    order spectra of the pedestal's accelerometers, and of the four rotor probes (the largest);
  * per pedestal: rms acceleration, the share of it in the envelope band, and the kurtosis of
    the band-passed signal (impacts);
  * at the inner disk and the outer rotor (each in its own rotor's orders): 0.5X, 2X and 3X
    against 1X, the sub-synchronous share (orders 0.05-0.95), the backward 1X against the
    forward one, and the orbit's rms;
  * per pedestal probe: the mean position, |X| and Y (µm): a moved support shifts it.
The classifier is a multinomial logistic regression (L2, numpy + scipy) on features scaled by
the training set; the plain nearest centroid is reported beside it. The evaluation is a 4-fold
cross-validation by run seed (seed mod 4): every run is predicted by a model that never saw its
seed, so its speed, size, place on the race and instrument noise are new to it.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dualrotor_ros.analysis.orders import OrderSpectrum
from dualrotor_ros.contract.units import RAD_PER_TURN, UM_PER_M

FOLDS = 4
ENVELOPE_BAND_HZ = (2000.0, 4500.0)   # where defects most exceed the healthy rig; < 0.45 fs
HARMONICS = (1, 2, 3)                 # defect-order harmonics summed in a prominence
FLOOR_HALF_ORDERS = 0.5               # the local background: +- this many orders around a line
SAMPLES_PER_REV = 64
PEDESTALS = (1, 2, 4)
ROTORS = (('inner_disk', 'inner'), ('outer_rotor', 'outer'))
RACES = (('inner_race', 'bpfi'), ('outer_race', 'bpfo'))
L2 = 1.0                              # logistic regression: penalty on the scaled weights


def defect_orders(params: Mapping[str, float], inner_speed_rad_s: float,
                  outer_speed_rad_s: float) -> dict[tuple[int, str], float]:
    """{(bearing, 'bpfi'|'bpfo'): order of the inner rotor} at the given speeds."""
    from dualrotor_ros.model.bearing import all_bearing_frequencies
    f_inner = inner_speed_rad_s / RAD_PER_TURN
    freqs = all_bearing_frequencies(params, inner_speed_rad_s, outer_speed_rad_s)
    return {(b, line): freqs[b].lines()[line] / f_inner for b in freqs for _, line in RACES}


def harmonic_prominence(spec: OrderSpectrum, order: float, harmonics: Sequence[int] = HARMONICS,
                        half_width: float = FLOOR_HALF_ORDERS) -> float:
    """Sum over the harmonics of line / local floor in an OrderSpectrum (the number of
    harmonics when no line stands out)."""
    total = 0.0
    for k in harmonics:
        if k * order + half_width < spec.order[-1]:
            total += spec.prominence(k * order, half_width)
    return total


def _kurtosis(x):
    x = x - np.mean(x)
    return float(np.mean(x**4) / np.mean(x**2) ** 2)


def features(bag: str | os.PathLike, settle_s: float = 0.5) -> tuple[list[str], np.ndarray]:
    """(names, values) of one bag (see the module docstring)."""
    from dualrotor_ros.analysis.envelope import recording_speeds
    from dualrotor_ros.analysis.envelope import band_pass, envelope
    from dualrotor_ros.analysis.orders import order_spectrum, shaft_angle
    from dualrotor_ros.analysis.recording import load_recording
    rec = load_recording(bag)
    rec = rec.window(rec.t_start + settle_s, None)
    params = rec.rig_info['parameters']
    orders = defect_orders(params, *recording_speeds(rec))
    t_acc, fs_acc = rec.acceleration_time(), rec.acceleration_fs
    angle_acc = shaft_angle(t_acc, rec.keyphasor('inner', minimum=4))
    names, values = [], []
    env_spec, acc_spec, accel = {}, {}, {}
    for p in PEDESTALS:
        for axis in 'xy':
            x = rec.accelerometer(f'pedestal_{p}_{axis}')
            accel[p, axis] = x
            env_spec[p, axis] = order_spectrum(envelope(x, fs_acc, ENVELOPE_BAND_HZ), t_acc,
                                               angle_acc, SAMPLES_PER_REV)
            acc_spec[p, axis] = order_spectrum(x, t_acc, angle_acc, SAMPLES_PER_REV)
    t = rec.time()
    rotor_spec = [order_spectrum(rec.probe(f'{probe}_{a}'), t, shaft_angle(t, rec.keyphasor(
        'inner', minimum=4)), SAMPLES_PER_REV) for probe, _ in ROTORS for a in 'xy']
    for b in (1, 2, 3, 4):
        for race, line in RACES:
            o = orders[b, line]
            for p in PEDESTALS:
                names += [f'env_b{b}_{line}_p{p}', f'spec_b{b}_{line}_p{p}']
                values += [math.log10(max(harmonic_prominence(env_spec[p, a], o) for a in 'xy')),
                           math.log10(max(harmonic_prominence(acc_spec[p, a], o) for a in 'xy'))]
            names.append(f'spec_b{b}_{line}_rotors')
            values.append(math.log10(max(harmonic_prominence(s, o) for s in rotor_spec)))
    for p in PEDESTALS:
        rms, share, kurt = [], [], []
        for axis in 'xy':
            x = accel[p, axis] - np.mean(accel[p, axis])
            xb = band_pass(x, fs_acc, ENVELOPE_BAND_HZ)
            rms.append(np.std(x))
            share.append(np.std(xb) / np.std(x))
            kurt.append(_kurtosis(xb))
        names += [f'rms_p{p}', f'band_share_p{p}', f'band_kurtosis_p{p}']
        values += [math.log10(np.mean(rms)), math.log10(np.mean(share)),
                   math.log10(np.mean(kurt))]
    for probe, rotor in ROTORS:
        angle = shaft_angle(t, rec.keyphasor(rotor, minimum=4))
        x, y = rec.probe(f'{probe}_x'), rec.probe(f'{probe}_y')
        spec = order_spectrum(x, t, angle, SAMPLES_PER_REV)
        one = spec.line(1.0)
        names += [f'{rotor}_0.5x', f'{rotor}_2x', f'{rotor}_3x', f'{rotor}_subsync',
                  f'{rotor}_backward_1x', f'{rotor}_rms_um']
        values += [math.log10(spec.line(k) / one) for k in (0.5, 2.0, 3.0)]
        values.append(math.log10(spec.band_energy(0.05, 0.95) / spec.band_energy(0.05, 10.0)))
        full = order_spectrum(x + 1j * y, t, angle, SAMPLES_PER_REV)   # -1: backward 1X
        values.append(math.log10(full.line(-1.0) / full.line(1.0)))
        values.append(math.log10(np.std(x) * UM_PER_M))
    for p in PEDESTALS:
        mx = float(np.mean(rec.probe(f'pedestal_{p}_x'))) * UM_PER_M
        my = float(np.mean(rec.probe(f'pedestal_{p}_y'))) * UM_PER_M
        names += [f'mean_abs_x_um_p{p}', f'mean_y_um_p{p}']
        values += [math.log10(abs(mx) + 1.0), my]
    return names, np.array(values)


def read_campaign(directory: str | os.PathLike,
                  settle_s: float = 0.5) -> tuple[list[dict], list[str], np.ndarray]:
    """(rows, names, X) of the campaign's ok runs, in run order."""
    directory = Path(directory)
    with open(directory / 'index.csv', newline='') as f:
        rows = [r for r in csv.DictReader(f) if r['status'] == 'ok']
    X, names = [], []
    for r in rows:
        names, v = features(directory / r['bag'], settle_s)
        X.append(v)
    return rows, names, np.array(X)


def distinct_columns(X: np.ndarray) -> np.ndarray:
    """Indexes of the columns that are not a copy of an earlier one (bearings 1 and 2 have the
    same kinematics, so their defect-order features coincide)."""
    keep = []
    for j in range(X.shape[1]):
        if not any(np.array_equal(X[:, j], X[:, k]) for k in keep):
            keep.append(j)
    return np.array(keep, dtype=int)


def _scaled(X_train, X_test):
    mu, sd = X_train.mean(axis=0), X_train.std(axis=0)
    sd[sd == 0] = 1.0
    return (X_train - mu) / sd, (X_test - mu) / sd


def nearest_centroid(X_train: np.ndarray, y_train: Sequence[str],
                     X_test: np.ndarray) -> list[str]:
    """Predicted class of each test row: the nearest class mean, features scaled by the training
    set's per-feature standard deviation."""
    A, B = _scaled(X_train, X_test)
    y = np.array(y_train)
    classes = sorted(set(y_train))
    C = np.array([A[y == c].mean(axis=0) for c in classes])
    d = ((B[:, None, :] - C[None, :, :]) ** 2).sum(axis=2)
    return [classes[i] for i in np.argmin(d, axis=1)]


def logistic_regression(X_train: np.ndarray, y_train: Sequence[str], X_test: np.ndarray,
                        l2: float = L2) -> list[str]:
    """Predicted class of each test row: multinomial logistic regression on the scaled
    features, an L2 penalty ``l2`` on the weights (not the intercepts), fitted by L-BFGS."""
    from scipy.optimize import minimize
    A, B = _scaled(X_train, X_test)
    classes = sorted(set(y_train))
    Y = (np.array(y_train)[:, None] == np.array(classes)[None, :]).astype(float)
    A1, B1 = np.c_[A, np.ones(len(A))], np.c_[B, np.ones(len(B))]
    shape = (A1.shape[1], len(classes))

    def loss(w):
        W = w.reshape(shape)
        s = A1 @ W
        s -= s.max(axis=1, keepdims=True)
        logp = s - np.log(np.exp(s).sum(axis=1, keepdims=True))
        grad = A1.T @ (np.exp(logp) - Y)
        grad[:-1] += l2 * W[:-1]
        return -(Y * logp).sum() + 0.5 * l2 * (W[:-1] ** 2).sum(), grad.ravel()

    w = minimize(loss, np.zeros(shape[0] * shape[1]), jac=True, method='L-BFGS-B',
                 options={'maxiter': 2000}).x
    return [classes[i] for i in np.argmax(B1 @ w.reshape(shape), axis=1)]


CLASSIFIERS = {'logistic': logistic_regression, 'centroid': nearest_centroid}


def confusion(truth: Sequence[str], predicted: Sequence[str],
              classes: Sequence[str]) -> np.ndarray:
    m = np.zeros((len(classes), len(classes)), dtype=int)
    for t, p in zip(truth, predicted):
        m[classes.index(t), classes.index(p)] += 1
    return m


def _short(c):
    return c.replace('bearing_', 'b').replace('.inner_race', ' IR').replace('.outer_race', ' OR')


def markdown(matrix: np.ndarray, classes: Sequence[str]) -> str:
    """The confusion matrix with each class's recall, as a Markdown table."""
    short = [_short(c) for c in classes]
    lines = ['| true \\ predicted | ' + ' | '.join(short) + ' | recall |',
             '|---|' + '---|' * (len(classes) + 1)]
    for c, row in zip(short, matrix):
        n = int(row.sum())
        recall = f'{row[short.index(c)]}/{n}' if n else '-'
        lines.append(f'| {c} | ' + ' | '.join(str(v) if v else '.' for v in row)
                     + f' | {recall} |')
    return '\n'.join(lines)


def seed_folds(rows: Sequence[dict]) -> np.ndarray:
    """Each run's fold: its run seed mod FOLDS."""
    return np.array([int(r['run_seed']) % FOLDS for r in rows])


def evaluate(rows: Sequence[dict], X: np.ndarray, level: str = 'label',
             classifier: str = 'logistic') -> tuple[list[str], np.ndarray, float]:
    """(classes, confusion matrix, accuracy) of a cross-validation by run seed: each fold
    (seed mod FOLDS) is predicted by a classifier trained on the other folds, so every
    run is tested once, on a model that never saw its seed."""
    y = np.array([r[level] for r in rows])
    folds = seed_folds(rows)
    X = X[:, distinct_columns(X)]
    pred = np.empty(len(y), dtype=object)
    for k in range(FOLDS):
        test = folds == k
        if test.any():
            pred[test] = CLASSIFIERS[classifier](X[~test], list(y[~test]), X[test])
    classes = sorted(set(y))
    m = confusion(list(y), list(pred), classes)
    return classes, m, float(np.trace(m) / max(m.sum(), 1))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='campaign_features', description=__doc__.split('\n')[0])
    ap.add_argument('campaign', help='a campaign output directory (index.csv, bags/)')
    ap.add_argument('--level', nargs='+', default=['fault', 'label'], choices=('fault', 'label'),
                    help='class level(s): fault kind, or label (location) (default both)')
    ap.add_argument('--classifier', nargs='+', default=['logistic', 'centroid'],
                    choices=tuple(CLASSIFIERS), help='classifier(s) (default both)')
    ap.add_argument('--settle', type=float, default=0.5, help='s dropped at the start')
    args = ap.parse_args(argv)
    if not (Path(args.campaign) / 'index.csv').is_file():
        print(f'campaign_features: {args.campaign}: no index.csv', file=sys.stderr)
        return 2
    if not (math.isfinite(args.settle) and args.settle >= 0):
        print(f'campaign_features: --settle must be a finite number of s >= 0, got '
              f'{args.settle:g}', file=sys.stderr)
        return 2
    from dualrotor_ros.analysis.errors import AnalysisError
    try:
        rows, names, X = read_campaign(args.campaign, args.settle)
    except AnalysisError as exc:
        print(f'campaign_features: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    print(f'{len(rows)} runs, {len(distinct_columns(X))} distinct features of {len(names)}')
    for level in args.level:
        for clf in args.classifier:
            classes, m, acc = evaluate(rows, X, level, clf)
            majority = max(m.sum(axis=1)) / max(m.sum(), 1)
            print(f'\n{level}, {clf}: accuracy {acc:.3f} ({np.trace(m)} of {m.sum()} runs, '
                  f'{FOLDS}-fold by run seed; the majority class alone: {majority:.3f})\n')
            print(markdown(m, classes))
    return 0


if __name__ == '__main__':
    sys.exit(main())
