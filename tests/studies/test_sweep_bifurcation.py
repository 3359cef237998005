"""Bifurcation points with known answers (docs/model.md §10: the default S2 orbit is P4 with the
listed Poincaré values and lambda about -8.5 1/s; bearing 1 at 7 um is chaotic)."""
import numpy as np
import pytest

from dualrotor_ros.studies.lyapunov import TangentPair, separation
from dualrotor_ros.studies.sweep import SweepSpec, make_tasks, run_branch, run_point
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
    assert point_rows[0]['x_I_um'] == pytest.approx(pts[0, 0] * 1e6, abs=1e-4)   # 0.1 nm


def test_bearing_1_at_7_um_is_chaotic():
    row, _, _ = _point(7e-6, transient_teq=100, points=80)
    assert row['class'] == 'C' and row['lambda_per_s'] > 2.0
    assert row['lambda_per_s'] - 2 * row['lambda_err_per_s'] > 0     # lambda > 0 beyond 2 sigma


def test_doubled_transient_confirms_the_p4_orbit_and_marks_it_firm():
    row, _, pts = _point(1e-6, transient_teq=60, points=40, check_transient=True)
    assert row['class'] == 'P4' and row['confidence'] == 'firm'
    assert row['class_late'] == 'P4' and len(pts) == 40
    assert row['direction'] == 'static'


def test_continuation_carries_the_state_and_lands_on_the_same_p4_orbit():
    spec = SweepSpec('S2', 'bearing_1.clearance', (0.5e-6, 1e-6), starts=('up',),
                     transient_teq=100, continuation_teq=40, continuation_points=40)
    (task,) = make_tasks(spec)
    rows, point_rows = run_branch(task)
    assert [r['direction'] for r in rows] == ['up', 'up']
    assert [r['class'] for r in rows] == ['P4', 'P4']
    xs = sorted({round(p['x_I_um'], 2) for p in point_rows if p['value'] == 1e-6})
    assert xs == pytest.approx(sorted(SPEC_XI_UM), abs=0.05)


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
