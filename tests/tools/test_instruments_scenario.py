"""Scenario `S2-instruments` through `dualrotor simulate`: the probe noise, quantisation and
runout, the accelerometer noise and the keyphasor jitter seen in the bag are the configured
values (config/scenarios.yaml, docs/instruments.md), measured here from the bag alone.

The instruments leave the model untouched, so an S2 run of the same length is the clean truth
and the difference of the two bags is what the instruments add, sample by sample.
"""
import subprocess
import sys

import numpy as np
import pytest
from support.bagtools import REPO

from dualrotor_ros.analysis import load_recording

DURATION_S = 2.0
FS = 10_000.0
# config/scenarios.yaml, S2-instruments
NOISE_M, QUANTUM_M, RUNOUT_PP_M = 1.0e-7, 3.9e-8, 6.0e-6
ACCEL_NOISE, JITTER_S = 5.0e-3, 1.0e-6
SAMPLES_PER_TURN = {'inner': 60, 'outer': 50}     # 10000 and 12000 r/min at 10 kHz
STATION_ROTOR = {'inner_disk': 'inner', 'outer_rotor': 'outer'}


def simulate(out, scenario):
    result = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'simulate', '--scenario',
                             scenario, '--duration', str(DURATION_S), '--out', str(out),
                             '--quiet'], capture_output=True, text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stderr
    return load_recording(str(out))


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('instruments')
    return simulate(tmp / 'clean', 'S2'), simulate(tmp / 'instruments', 'S2-instruments')


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_same_stream_shape(runs):
    clean, seen = runs
    assert seen.fs == clean.fs == FS and seen.n == clean.n == int(DURATION_S * FS)
    assert seen.probe_names == clean.probe_names
    assert seen.gaps == [] and seen.rig_info['sample_rate'] == FS


def test_probe_readings_are_whole_digitiser_steps(runs):
    _, seen = runs
    for name in seen.probe_names:
        steps = seen.probe(name) / QUANTUM_M
        assert np.max(np.abs(steps - np.round(steps))) < 1e-6, name


def test_pedestal_probe_noise_is_the_configured_rms(runs):
    clean, seen = runs
    # white noise plus the uniform rounding error of the digitiser
    expected = np.sqrt(NOISE_M ** 2 + QUANTUM_M ** 2 / 12)
    pedestals = [n for n in seen.probe_names if n.startswith('pedestal_')]
    assert len(pedestals) == 6
    for name in pedestals:
        added = seen.probe(name) - clean.probe(name)
        n = len(added)
        assert rms(added) == pytest.approx(expected, rel=0.05), name   # sampling error ~0.7 %
        assert abs(np.mean(added)) < 5 * expected / np.sqrt(n), name
        # white: neighbouring samples uncorrelated
        assert abs(np.corrcoef(added[:-1], added[1:])[0, 1]) < 5 / np.sqrt(n), name


def once_per_turn(added, samples_per_turn):
    """The part of a signal that repeats every turn: the mean over whole turns."""
    turns = len(added) // samples_per_turn
    return added[:turns * samples_per_turn].reshape(turns, samples_per_turn).mean(axis=0)


def test_rotor_probe_runout_is_the_configured_peak_to_peak(runs):
    clean, seen = runs
    patterns = {}
    for station, rotor in STATION_ROTOR.items():
        for axis in 'xy':
            name = f'{station}_{axis}'
            added = seen.probe(name) - clean.probe(name)
            pattern = once_per_turn(added, SAMPLES_PER_TURN[rotor])
            patterns[name] = pattern
            # 60 / 50 samples of a 4-harmonic track reach its peak to peak within 2 %
            assert np.ptp(pattern) == pytest.approx(RUNOUT_PP_M, rel=0.02), name
            # what does not repeat is the probe noise (and the rounding)
            rest = added[:len(added) // len(pattern) * len(pattern)] - np.tile(
                pattern, len(added) // len(pattern))
            assert rms(rest) == pytest.approx(np.sqrt(NOISE_M ** 2 + QUANTUM_M ** 2 / 12),
                                              rel=0.05), name
        # X and Y look at the same track, a quarter turn apart
        x, y = patterns[f'{station}_x'], patterns[f'{station}_y']
        lags = [np.max(np.abs(np.roll(x, k) - y)) for k in range(len(x))]
        best = int(np.argmin(lags))
        assert min(best, len(x) - best) == pytest.approx(len(x) / 4, abs=1), (station, best)
        if len(x) % 4 == 0:   # a whole number of samples per quarter turn: the same values
            assert lags[best] < 0.05 * RUNOUT_PP_M, station


def test_accelerometer_noise_is_the_configured_rms(runs):
    clean, seen = runs
    assert seen.accelerometer_names == clean.accelerometer_names
    assert len(seen.accelerometer_names) > 0
    for name in seen.accelerometer_names:
        added = seen.accelerometer(name) - clean.accelerometer(name)
        assert rms(added) == pytest.approx(ACCEL_NOISE, rel=0.05), name
        assert abs(np.mean(added)) < 5 * ACCEL_NOISE / np.sqrt(len(added)), name


def test_keyphasor_jitter_is_the_configured_rms(runs):
    clean, seen = runs
    for rotor in ('inner', 'outer'):
        truth = np.asarray(clean.keyphasors[rotor])
        jittered = np.asarray(seen.keyphasors[rotor])
        assert len(jittered) == len(truth) > 300, rotor
        offsets = jittered - truth
        # 333-400 pulses: the sample rms is within ~12 % of the true one at 3 sigma
        assert rms(offsets) == pytest.approx(JITTER_S, rel=0.15), rotor
        assert abs(np.mean(offsets)) < 5 * JITTER_S / np.sqrt(len(offsets)), rotor
