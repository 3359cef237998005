"""The reproduction's second pass on constructed rows: which static starts run again longer,
how second-pass rows replace first-pass ones, and when a coexisting pair has two firm members."""
import numpy as np

from dualrotor_ros.contract.units import M_PER_UM, UM_PER_M

from dualrotor_ros.studies.reproduce.passes import firm_pairs, merge, unsettled


def _row(direction, value_um, cls, confidence='weak', **kw):
    return {'scenario': 'S2', 'parameter': 'bearing_3.clearance', 'support_beta': None,
            'direction': direction, 'value': value_um * M_PER_UM, 'value_display': value_um,
            'speed': None, 'status': 'ok', 'class': cls, 'confidence': confidence, **kw}


def _points(row, xs):
    """Point rows of a row from x_I returns in m (the tables hold µm)."""
    return [dict({k: row[k] for k in ('scenario', 'parameter', 'support_beta', 'direction',
                                      'value', 'speed')}, index=i, x_I_um=x * UM_PER_M, y_I_um=0.0,
                 x_II_um=0.0, y_II_um=0.0) for i, x in enumerate(xs)]


P2 = np.resize([0.0, 1e-6], 50)
CONVERGING = P2 + 1e-7 * 0.99 ** np.arange(50)      # base difference falls to 0.78 in 25


def test_unsettled_takes_the_converging_non_periodic_starts_only():
    rows = [_row('static', 1.0, 'QP*'), _row('static', 2.0, 'QP*'),
            _row('static', 3.0, 'C', 'firm'), _row('static', 4.0, 'P2', 'firm'),
            _row('up', 5.0, 'QP*')]
    series = [CONVERGING, P2 + 1e-7 * np.cos(2.4 * np.arange(50)), CONVERGING, P2,
              CONVERGING]
    pts = [p for r, x in zip(rows, series) for p in _points(r, x)]
    # 2.0: a level torus on the orbit; 3.0 firm chaos; 4.0 periodic; 5.0 not a static start.
    assert unsettled(rows, pts, 0.85) == [M_PER_UM]


def test_a_second_pass_row_replaces_the_first_of_its_key():
    first = [_row('static', 1.0, 'QP*'), _row('static', 2.0, 'P1', 'firm')]
    pts = _points(first[0], CONVERGING) + _points(first[1], np.zeros(50))
    again = _row('static', 1.0, 'P2', 'firm')
    rows, merged_pts = merge(first, pts, [('settle', [again], _points(again, P2))])
    assert sorted((r['value_display'], r['class'], r.get('source')) for r in rows) == [
        (1.0, 'P2', 'settle'), (2.0, 'P1', None)]
    at_1 = [p['x_I_um'] for p in merged_pts if p['value'] == M_PER_UM]
    assert np.allclose(at_1, P2 * UM_PER_M) and len(merged_pts) == 100


def test_a_coexisting_pair_is_firm_only_with_a_firm_long_branch_member():
    static = dict(_row('static', 1.0, 'P1', 'firm'), vclass='P1')
    p2 = np.resize([0.0, 1e-6], 80)
    up = _row('up', 1.0, 'P2', period=2.0, lambda_per_s=-20.0, lambda_err_per_s=1.0)
    coexist = {1.0: [['static'], ['up']]}
    pts = _points(up, p2)
    assert firm_pairs([static, dict(up, source='branch')], pts, coexist) == [1.0]
    # The same continuation row from the short first pass (no source: not re-assessed).
    assert firm_pairs([static, up], pts, coexist) == []
    # A weak static partner leaves the pair with one firm member.
    assert firm_pairs([dict(static, vclass='weak'), dict(up, source='branch')], pts,
                      coexist) == []
