"""Bifurcation points with known answers (MODEL-SPEC section 10, PAPER-FIT default_fine)."""
import numpy as np
import pytest

from dualrotor_ros.analysis.lyapunov import TangentPair, separation
from dualrotor_ros.analysis.sweep import SweepSpec, make_tasks, run_point
from dualrotor_ros.model import Simulator, load_parameters

SPEC_XI_UM = (-74.863, -71.466, -70.485, -70.038)


def _point(clearance, **kw):
    spec = SweepSpec('S2', 'bearing_1.clearance', (clearance,), **kw)
    return run_point(make_tasks(spec)[0])


def test_default_s2_point_is_p4_with_the_reference_poincare_values():
    row, point_rows, pts = _point(1e-6)
    assert row['status'] == 'ok' and row['class'] == 'P4' and row['period'] == 4
    assert np.unique(np.round(pts[:, 0] * 1e9)) / 1e3 == pytest.approx(SPEC_XI_UM, abs=0.05)
    assert row['lambda_per_s'] < -0.5
    assert row['lambda_per_s'] == pytest.approx(-8.5, abs=0.5)
    assert row['amplitude_xI_um'] == pytest.approx(89, abs=1.5)
    assert len(point_rows) == 100
    assert point_rows[0]['x_I_um'] == pytest.approx(pts[0, 0] * 1e6, abs=1e-6)


def test_bearing_1_at_7_um_is_chaotic():
    row, _, _ = _point(7e-6, transient_teq=100, points=80)
    assert row['class'] == 'C' and row['lambda_per_s'] > 2.0


def test_tangent_pair_keeps_the_offset_and_shares_the_phases():
    params = load_parameters('S2', {'simulation.dt': 1e-5, 'simulation.sample_rate': 1e5})
    sim = Simulator(params, max_block_samples=3000)
    sim.advance(3000)
    pair = TangentPair(sim, d0=1e-9)
    assert separation(pair.shadow.z, sim.z) == pytest.approx(1e-9)
    assert pair.shadow is not sim and pair.shadow.z is not sim.z
    pair.advance(3000)
    assert separation(pair.shadow.z, sim.z) == pytest.approx(1e-9)
    assert pair.shadow.time == sim.time and pair.intervals == 1
