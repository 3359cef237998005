"""`dualrotor identify`: the search space's arithmetic, and a tiny search run end to end with
the reproduction's sweeps and verdict rules (grids cut to three clearances per bearing)."""
import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from dualrotor_ros.studies import identify


def test_a_dimension_maps_the_unit_interval_onto_its_range():
    lin = identify.Dimension('a', ('x',), 0.0, 0.1)
    log = identify.Dimension('b', ('y',), 250.0, 2500.0, log=True)
    assert lin.value(0.0) == 0.0 and lin.value(1.0) == pytest.approx(0.1)
    assert log.value(0.0) == pytest.approx(250.0) and log.value(1.0) == pytest.approx(2500.0)
    # the log midpoint is the geometric mean
    assert log.value(0.5) == pytest.approx(math.sqrt(250.0 * 2500.0))


def test_a_candidate_sets_each_key_and_scales_the_base_where_asked():
    base = identify.base_values()
    point = {d.name: d.value(0.5) for d in identify.SPACE}
    point['unbalance_scale'] = 2.0
    ov = identify.overrides_of(point, base)
    assert ov['rotor_inner.eccentricity'] == pytest.approx(2.0 * 50e-6)
    assert ov['rotor_outer.eccentricity'] == pytest.approx(2.0 * 50e-6)
    assert ov['pedestal_1.damping'] == ov['pedestal_4.damping'] == pytest.approx(
        math.sqrt(250.0 * 2500.0))
    assert ov['rotor_outer.eccentric_angle'] == pytest.approx(math.pi)
    for d in identify.SPACE:
        assert set(d.keys) <= set(ov)


def test_unit_of_inverts_point_at_and_the_local_stage_stays_in_the_cube():
    u = identify.latin_hypercube(8, seed=3)
    for row in u:
        assert np.allclose(identify.unit_of(identify.point_at(row)), row, atol=1e-5)
    near = identify.local_stage([np.zeros(len(identify.SPACE)), np.ones(len(identify.SPACE))],
                                40, seed=4, radius=0.3)
    assert near.shape == (40, len(identify.SPACE))
    assert (near >= 0.0).all() and (near <= 1.0).all()
    # the angle wraps: from 0 some steps go below 0 and come back near 1
    j = [d.name for d in identify.SPACE].index('outer_unbalance_angle_rad')
    assert (near[::2, j] > 0.5).any()


def test_a_tiny_search_scores_every_candidate_and_checks_the_speed(tmp_path, monkeypatch):
    monkeypatch.setattr(identify, 'GRIDS_UM', {b: (0.0, 2.0, 1.0, None, ()) for b in (1, 2, 3, 4)})
    monkeypatch.setattr(identify, 'FULL', dict(identify.FULL, transient_teq=8, points=20))
    w = identify.search(tmp_path, n_global=2, n_local=1, n_robust=1, seed=5, jobs=2,
                        progress=False)
    rows = list(csv.DictReader(open(tmp_path / 'search.csv')))
    assert [r['stage'] for r in rows] == ['global', 'global', 'local', 'robust', 'robust']
    for r in rows:
        # the score is the parts that hold, less one for a contradicted claim
        held = sum(r[f'{c}_parts'].count('y') for c in ('b', 'c', 'd3', 'd4'))
        contradicted = sum(r[f'{c}_verdict'] == 'contradicted' for c in ('b', 'c', 'd3', 'd4'))
        assert float(r['parts_held']) == held - contradicted
        # the route score: each claim's between 0 and its number of parts, summed
        routes = [float(r[f'{c}_route']) for c in ('b', 'c', 'd3', 'd4')]
        for c, v in zip(('b', 'c', 'd3', 'd4'), routes):
            assert 0.0 <= v <= len(r[f'{c}_parts'])
        assert float(r['score']) == pytest.approx(sum(routes), abs=1e-5)
        assert int(r['parts']) == sum(len(r[f'{c}_parts']) for c in ('b', 'c', 'd3', 'd4'))
        assert 0.0 <= float(r['firm_fraction']) <= 1.0
    robust = [r for r in rows if r['stage'] == 'robust']
    factors = sorted(float(r['speed_factor']) for r in robust)
    assert factors == pytest.approx([0.97, 1.03], abs=1e-3)
    # an inner turn on whole 10 µs steps at the changed speeds
    for f in factors:
        steps = 60.0 / (10000.0 * f) / 1e-5
        assert steps == pytest.approx(round(steps), abs=1e-6)
    # the speed change reaches the model: the robust runs' drive speeds are 3 % off 10000 r/min
    for r in robust:
        table = list(csv.DictReader(open(tmp_path / 'runs' / f'{r["candidate"]}_b1.csv')))
        assert {round(float(t['speed_inner_rpm'])) for t in table} == {
            round(10000 * float(r['speed_factor']))}
    assert w['worst_score'] <= w['score']
    assert w['candidate'] in {r['candidate'] for r in rows if r['stage'] != 'robust'}


@pytest.mark.parametrize('args', [['--global', '0'], ['--jobs', '0'], ['--robust', '-1'],
                                  ['--global', '1000000'], ['--jobs', '99999']])
def test_bad_counts_are_one_line_errors(args, tmp_path):
    p = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'identify', '--out',
                        str(tmp_path), *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert 'Traceback' not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def _sweep(classes):
    """Rows 0-10 µm in 0.5 µm steps with verdict classes from [(upto_um, vclass), ...]."""
    rows = []
    for i in range(21):
        v = 0.5 * i
        rows.append({'value_display': v, 'vclass': next(c for up, c in classes if v <= up)})
    return rows


def test_the_route_score_rewards_a_route_not_one_class_everywhere():
    parts = [('', False, False)] * 3
    route = _sweep([(2.0, 'P1'), (10.0, 'C')])          # P1 to 2 µm, chaos after: the paper's
    chaos = _sweep([(10.0, 'C')])
    torus = _sweep([(10.0, 'P1')])
    via_qp = _sweep([(2.0, 'P1'), (3.5, 'QP'), (10.0, 'C')])
    assert identify.route_score('d3', route, parts) == pytest.approx(3.0)
    # everywhere chaotic: chaos above 3.5 µm holds, "directly" is no route
    assert identify.route_score('d3', chaos, parts) == pytest.approx(1.0)
    # everywhere periodic: P1 up to 2 µm holds, nothing else
    assert identify.route_score('d3', torus, parts) == pytest.approx(1.0)
    # through QP from 2 to 3.5 µm: the three QP points of 2.5-3.5 µm take "directly" away
    assert identify.route_score('d3', via_qp, parts) == pytest.approx(2.0)


def test_the_identified_scenario_is_the_committed_search_winner():
    import os
    import re
    from dualrotor_ros.model import load_parameters
    here = os.path.join(os.path.dirname(__file__), '..', '..', 'docs', 'identification')
    winner = re.search(r'Winner \*\*(\w+)\*\*', open(os.path.join(here, 'summary.md')).read())[1]
    row = next(r for r in identify.read_search(os.path.join(here, 'search.csv'))
               if r['candidate'] == winner)
    ov = identify.overrides_of({d.name: row[d.name] for d in identify.SPACE},
                               identify.base_values())
    want = load_parameters('realistic', ov).as_dict()
    got = load_parameters('identified').as_dict()
    assert {k for k in want if want[k] != pytest.approx(got[k], rel=1e-5)} == set()
