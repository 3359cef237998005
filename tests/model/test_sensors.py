"""The instrument model (dualrotor_ros/model/sensors.py): off is bit for bit, each imperfection
has the statistics and geometry it claims, and runs are reproducible whatever the block cuts."""
import dataclasses
import math

import numpy as np
import pytest

from dualrotor_ros.model import Simulator, default_probes, load_parameters
from dualrotor_ros.model.probes import Probe
from dualrotor_ros.model.sensors import Instruments

PROBES = (Probe('inner_disk_x', 'inner', 0.0, 0.5),
          Probe('inner_disk_y', 'inner', math.pi / 2, 0.5),
          Probe('outer_rotor_x', 'outer', 0.0, 0.1),
          Probe('pedestal_1_x', 'pedestal_1', 0.0),
          Probe('pedestal_1_y', 'pedestal_1', 0.5 * math.pi))
ACCEL = ('pedestal_1_x', 'pedestal_1_y')
FS = 10_000.0


@dataclasses.dataclass
class Samples:
    """The Block attributes the instruments read (simulator Block layout)."""
    t0: float
    sample_period: float
    probe: np.ndarray
    angle: np.ndarray
    acceleration: np.ndarray
    keyphasor: tuple

    @property
    def n(self):
        return self.probe.shape[0]


def synthetic(n, t0=0.0, f_rot=(5.0, -3.0), first=0):
    """n samples: zero motion, rotors turning at f_rot Hz (the outer one backwards)."""
    t = t0 + np.arange(n) / FS
    ang = np.stack([(2 * math.pi * f * t) % (2 * math.pi) for f in f_rot], axis=1)
    kp_inner = np.arange(math.ceil(t0 * f_rot[0]), (t0 + n / FS) * f_rot[0]) / f_rot[0]
    kp_inner = kp_inner[(kp_inner >= t0) & (kp_inner < t0 + n / FS)]
    return Samples(t0, 1 / FS, np.zeros((n, len(PROBES))), ang, np.zeros((n, len(ACCEL))),
                   (kp_inner, np.empty(0)))


def settings(**kw):
    return {f'sensors.{k}': v for k, v in kw.items()}


def run_blocks(inst, total, cuts):
    """Apply to consecutive synthetic blocks of the given sizes; concatenated probe/accel/kp."""
    probe, accel, kp, t0 = [], [], [], 0.0
    for n in cuts:
        out = inst.apply(synthetic(n, t0))
        probe.append(out.probe.copy())
        accel.append(out.acceleration.copy())
        kp.append(out.keyphasor[0].copy())
        t0 += n / FS
    assert sum(cuts) == total
    return np.concatenate(probe), np.concatenate(accel), np.concatenate(kp)


def test_everything_off_returns_the_same_block_from_the_real_simulator():
    params = load_parameters('S1')
    sim = Simulator(params)
    inst = Instruments(params, sim.probes, ACCEL)
    assert not inst.active
    block = sim.advance(100)
    assert inst.apply(block) is block
    inst = Instruments(settings(probe_noise=0.0, keyphasor_jitter=0.0, seed=3), sim.probes)
    assert inst.apply(block) is block


def test_probe_noise_is_white_with_the_requested_rms_and_reproducible_whatever_the_cuts():
    sigma = 0.3e-6
    inst = Instruments(settings(probe_noise=sigma, seed=11), PROBES, ACCEL)
    assert inst.active
    a, acc, _ = run_blocks(inst, 40_000, [40_000])
    inst.reset()
    b, _, _ = run_blocks(inst, 40_000, [1, 999, 7000, 32_000])
    assert np.array_equal(a, b)
    assert np.all(acc == 0.0)                       # accelerometers untouched
    for col in a.T:
        # 40 000 samples: the rms is within 2 % (the standard error is 0.35 %)
        assert np.sqrt(np.mean(col ** 2)) == pytest.approx(sigma, rel=0.02)
        assert abs(np.mean(col)) < 5 * sigma / math.sqrt(len(col))
        lag1 = np.corrcoef(col[:-1], col[1:])[0, 1]
        assert abs(lag1) < 0.03
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.03   # probes independent
    other = Instruments(settings(probe_noise=sigma, seed=12), PROBES, ACCEL)
    c, _, _ = run_blocks(other, 40_000, [40_000])
    assert not np.array_equal(a, c)


def test_quantisation_and_linear_range():
    q, span = 0.05e-6, 20e-6
    inst = Instruments(settings(probe_quantisation=q, probe_range=span), PROBES, ACCEL)
    blk = synthetic(2000)
    true = np.linspace(-30e-6, 30e-6, 2000)
    blk.probe[:] = true[:, None]
    out = inst.apply(blk).probe
    assert np.allclose(out / q, np.rint(out / q), atol=1e-9, rtol=0)
    inside = np.abs(true) < span / 2 - q
    assert np.max(np.abs(out[inside, 0] - true[inside])) <= q / 2 * (1 + 1e-9)
    assert out.max() == pytest.approx(span / 2) and out.min() == pytest.approx(-span / 2)
    assert np.all(blk.probe[:, 0] == true)          # the model's own samples are kept


def test_runout_is_a_once_per_turn_pattern_fixed_to_the_shaft_surface():
    ptp = 6e-6
    inst = Instruments(settings(probe_runout=ptp, seed=5), PROBES, ACCEL)
    f_i = 5.0
    n = int(2 * FS / f_i)                            # two revolutions of the inner rotor
    out = inst.apply(synthetic(n, f_rot=(f_i, -3.0))).probe
    x, y, outer = out[:, 0], out[:, 1], out[:, 2]
    per_rev = int(FS / f_i)
    assert np.allclose(x[:per_rev], x[per_rev:2 * per_rev], atol=1e-12)  # repeats every turn
    assert np.ptp(x) == pytest.approx(ptp, rel=2e-3)    # peak to peak as configured
    assert np.ptp(outer) == pytest.approx(ptp, rel=2e-3)
    # X and Y look at the same track 90 degrees apart: Y now = X a quarter turn earlier.
    quarter = per_rev // 4
    assert np.allclose(y[quarter:per_rev], x[:per_rev - quarter], atol=1e-12)
    assert np.all(out[:, 3:] == 0.0)                  # pedestal probes have no runout
    # 1X dominates (harmonic amplitudes fall like 1/k).
    spec = np.abs(np.fft.rfft(x[:per_rev]))
    assert np.argmax(spec[1:]) == 0
    # The outer rotor turns backwards: its pattern repeats at its own period (0.4 s).
    per_rev_outer = int(FS / 2.5)
    long = inst.apply(synthetic(2 * per_rev_outer, f_rot=(f_i, -2.5))).probe[:, 2]
    assert np.allclose(long[:per_rev_outer], long[per_rev_outer:], atol=1e-12)


def test_runout_follows_the_rotor_angle_of_the_real_simulator():
    params = load_parameters('S1')
    sim = Simulator(params)
    inst = Instruments(settings(probe_runout=4e-6, seed=2), sim.probes, ACCEL)
    block = sim.advance(500)
    clean = block.probe.copy()
    out = inst.apply(block)
    names = sim.probe_names
    i = names.index('inner_disk_x')
    expected = 4e-6 * inst.runout_pattern(0, -block.angle[:, 0])
    assert np.allclose(out.probe[:, i] - clean[:, i], expected, atol=1e-15)
    j = names.index('pedestal_1_x')
    assert np.array_equal(out.probe[:, j], clean[:, j])
    assert len(default_probes(params)) == len(names)


def test_accelerometer_noise_and_keyphasor_jitter():
    inst = Instruments(settings(accelerometer_noise=5e-3, keyphasor_jitter=2e-5, seed=9),
                       PROBES, ACCEL)
    _, acc, kp = run_blocks(inst, 100_000, [20_000] * 5)
    for col in acc.T:
        assert np.sqrt(np.mean(col ** 2)) == pytest.approx(5e-3, rel=0.02)
    exact = np.arange(len(kp)) / 5.0                 # 5 Hz inner rotor: one pulse per 0.2 s
    err = kp - exact
    assert len(kp) == 50
    # 50 pulses: the sample rms of N(0, 20 us) lies within 40 % of it with near certainty
    assert np.sqrt(np.mean(err[1:] ** 2)) == pytest.approx(2e-5, rel=0.4)
    assert np.all(kp[1:] > kp[:-1]) and kp[0] >= 0.0
    inst.reset()
    _, _, again = run_blocks(inst, 100_000, [50_000, 50_000])
    assert np.array_equal(kp, again)


def test_update_changes_amplitudes_and_a_new_seed_restarts_the_streams():
    inst = Instruments(settings(probe_noise=1e-7, seed=1), PROBES, ACCEL)
    a = inst.apply(synthetic(100)).probe.copy()
    inst.update(settings(probe_noise=2e-7, seed=1))
    b = inst.apply(synthetic(100)).probe.copy()
    assert not np.array_equal(2 * a, b)             # the stream went on
    inst.update(settings(probe_noise=2e-7, seed=1))
    inst.reset()
    assert np.array_equal(inst.apply(synthetic(100)).probe, 2 * a)
    inst.update(settings(probe_noise=0.0, seed=1))
    blk = synthetic(10)
    assert inst.apply(blk) is blk


def test_the_simulator_reports_through_the_instruments_and_keeps_the_model_state():
    clean = Simulator(load_parameters('S1'))
    noisy = Simulator(load_parameters('S1', settings(probe_noise=0.2e-6, accelerometer_noise=1e-2,
                                                     seed=4)))
    a, b = clean.advance(4000), noisy.advance(4000)
    assert np.array_equal(a.q, b.q)                      # the model itself is untouched
    d = b.probe - a.probe
    assert np.sqrt(np.mean(d ** 2)) == pytest.approx(0.2e-6, rel=0.03)
    e = b.acceleration - a.acceleration
    assert np.sqrt(np.mean(e ** 2)) == pytest.approx(1e-2, rel=0.03)
    first = b.probe.copy()
    noisy.reset()
    again = np.concatenate([noisy.advance(n).probe.copy() for n in (1000, 3000)])
    assert np.array_equal(first, again)                  # reset reproduces, whatever the cuts
    noisy.update_parameters(settings(probe_noise=0.0, accelerometer_noise=0.0))
    clean_next, noisy_next = clean.advance(100), noisy.advance(100)
    assert not noisy.instruments.active
    assert np.array_equal(clean_next.probe, noisy_next.probe)
