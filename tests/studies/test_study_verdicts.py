"""The reproduction's verdict rules on constructed sweep rows: only firm points count, P1 where
the paper says a single Poincaré point, weak points never carry a "yes"; the --from-data path
refuses bad input in one line."""
import numpy as np
import pytest

from dualrotor_ros.studies import reproduce as R


def _rows(spec, step=0.1):
    """Static rows from [(count, class, period, vclass)] in clearance order."""
    rows, v = [], 0.0
    for n, cls, period, vclass in spec:
        for _ in range(n):
            rows.append({'value_display': round(v, 6), 'class': cls, 'period': period,
                         'vclass': vclass, 'status': 'ok'})
            v += step
    return rows


def test_verdict_levels():
    yes, no = ('a', True, False), ('b', False, False)
    assert R.verdict([yes, yes]) == 'reproduced'
    assert R.verdict([yes, no]) == 'partly reproduced'
    assert R.verdict([yes, ('u', None, False)]) == 'partly reproduced'   # undecided: not all
    assert R.verdict([no, ('u', None, False)]) == 'not reproduced'
    assert R.verdict([yes, ('x', False, True)]) == 'contradicted'
    assert R.verdict([yes, ('n', R.NOT_RUN, False)]) == 'untested'


def test_direct_route_needs_firm_points_and_a_firm_qp_stage_contradicts():
    # P1 to 2 µm, then chaos from 2.1 µm: the paper's picture.
    firm = _rows([(21, 'P1', 1, 'P1'), (80, 'C', None, 'C')])
    parts, info = R.claim_d(firm)
    assert [p[1] for p in parts] == [True, True, True] and info['threshold'] == pytest.approx(2.1)
    # The same route with a P2 orbit where the paper says a single point: that part fails.
    p2 = _rows([(21, 'P2', 2, 'Pn'), (80, 'C', None, 'C')])
    parts, _ = R.claim_d(p2)
    assert parts[0][1] is False and 'P2 ×21' in parts[0][0]
    # Weak QP points between 2 µm and the chaos: not a contradiction, but no "yes" either.
    weak_qp = _rows([(21, 'P1', 1, 'P1'), (5, 'QP*', None, 'weak'), (75, 'C', None, 'C')])
    parts, _ = R.claim_d(weak_qp)
    assert parts[2][1] is None and R.verdict(parts) == 'partly reproduced'
    # Firm QP over a stage of three or more points: the paper's "directly" is contradicted.
    firm_qp = _rows([(21, 'P1', 1, 'P1'), (5, 'QP', None, 'QP'), (75, 'C', None, 'C')])
    parts, _ = R.claim_d(firm_qp)
    assert parts[2][1] is False and R.verdict(parts) == 'contradicted'


def test_weak_chaos_and_weak_qp_carry_no_yes_for_bearing_1():
    weak = _rows([(20, 'P1', 1, 'P1'), (30, 'QP*', None, 'weak'), (51, 'C', None, 'weak')])
    parts, info = R.claim_b(weak)
    # The top 20 % are all weak: the chaos part is undecided, never "yes".
    assert parts[0][1] is True and parts[2][1] is False and parts[3][1] is None
    assert info['threshold'] is None
    firm = _rows([(20, 'P1', 1, 'P1'), (30, 'QP', None, 'QP'), (51, 'C', None, 'C')])
    parts, info = R.claim_b(firm)
    assert all(p[1] for p in parts) and info['qp_run'] == 30


def test_verdict_class_from_a_row_and_its_returns():
    p1 = np.tile([[1e-6, 2e-6, 3e-6, 4e-6]], (50, 1))
    row = {'status': 'ok', 'class': 'P1', 'class_first': 'P1', 'period': 1.0}
    assert R.verdict_class(dict(row), p1, two_windows=True) == 'P1'
    assert R.verdict_class(dict(row), p1, two_windows=False) == 'weak'
    p2 = p1.copy()
    p2[::2, 0] = 0.0
    assert R.verdict_class(dict(row, **{'class': 'P2', 'class_first': 'P2', 'period': 2.0}),
                           p2, True) == 'Pn'


def test_intermittency_onset_is_where_the_periodic_run_through_2_um_ends():
    rows = _rows([(27, 'P2', 2, 'Pn'), (10, 'C', None, 'C')])     # P to 2.6, C from 2.7
    assert R.intermittency_onset(rows) == pytest.approx(2.65)
    assert R.intermittency_onset(_rows([(40, 'C', None, 'C')])) is None


def test_from_data_refuses_bad_arguments(tmp_path, capsys):
    assert R.main(['--from-data', str(tmp_path)]) == 2
    assert 'no data/ directory' in capsys.readouterr().err
    assert R.main(['--from-data', str(tmp_path), '--out', str(tmp_path)]) == 2
    assert R.main(['--out', str(tmp_path), '--record-intermittency']) == 2
    (tmp_path / 'data').mkdir()
    assert R.main(['--from-data', str(tmp_path)]) == 1       # no REPORT.md to carry from
    assert 'REPORT.md is missing' in capsys.readouterr().err


def test_previous_report_gives_what_a_re_derived_report_carried(tmp_path):
    cell = '**partly reproduced**: VC lines: yes'
    row = '| default 100/120 r/min: y_I at 1.667 Hz (µm) | 0.0141 | 0.014 ± 5 % (pass) |'
    first = ('| Figs 4-5 | text | ' + ' | '.join([cell] * len(R.MODELS)) + ' |\n' + row + '\n'
             '## Provenance\n\nHow the tables were made.\n')
    (tmp_path / 'REPORT.md').write_text(first)
    once = R.previous_report(tmp_path / 'REPORT.md')
    again_text = ('| Figs 4-5 | text | '
                  + ' | '.join([cell + R.CARRIED_CELL] * len(R.MODELS)) + ' |\n'
                  + row.rstrip(' |') + R.CARRIED_ROW + '\n## Provenance\n\nRe-derived.\n\n'
                  + R.PREVIOUS_ACCOUNT + '\n\nHow the tables were made.\n')
    (tmp_path / 'REPORT.md').write_text(again_text)
    twice = R.previous_report(tmp_path / 'REPORT.md')
    assert once == twice
    assert once['cells'][('Figs 4-5', 'default')] == cell and once['s1_rows'] == [row]
    assert once['provenance'] == 'How the tables were made.'


def test_a_weak_point_cannot_place_the_loss_of_p1_for_bearing_1():
    # Firm P1 to 1.9 µm, a weak point at 2.0 µm, firm chaos after: the onset at 2 µm would
    # hold only on the weak point's word, so the part is undecided, not "yes".
    rows = _rows([(20, 'P1', 1, 'P1'), (1, 'QP*', None, 'weak'), (80, 'C', None, 'C')])
    parts, _ = R.claim_b(rows)
    assert 'weak' in parts[1][0] and parts[1][1] is None
    # The same with a firm P2 at 1.0 µm before the weak point: firmly too early, "no".
    rows = _rows([(10, 'P1', 1, 'P1'), (1, 'P2', 2, 'Pn'), (9, 'P1', 1, 'P1'),
                  (1, 'QP*', None, 'weak'), (80, 'C', None, 'C')])
    assert R.claim_b(rows)[0][1][1] is False
    # A firm loss of P1 at 2.0 µm: "yes".
    rows = _rows([(20, 'P1', 1, 'P1'), (81, 'C', None, 'C')])
    assert R.claim_b(rows)[0][1][1] is True


def test_the_conclusion_takes_the_direct_route_of_figs_12_14_with_its_undecided():
    # Bearing 3 direct, bearing 4 with weak points between 2 µm and its threshold.
    b3 = _rows([(21, 'P1', 1, 'P1'), (80, 'C', None, 'C')])
    b4 = _rows([(21, 'P1', 1, 'P1'), (5, 'QP*', None, 'weak'), (75, 'C', None, 'C')])
    qp = _rows([(20, 'P1', 1, 'P1'), (30, 'QP', None, 'QP'), (51, 'C', None, 'C')])
    info = {1: R.claim_b(qp)[1], 2: R.claim_b(qp)[1], 3: R.claim_d(b3)[1], 4: R.claim_d(b4)[1]}
    parts = R.claim_routes('x', {'claim_info': info})
    assert parts[0][1] is True                   # bearings 1/2 through a firm QP stage
    assert parts[1][1] is None and 'yes, undecided' in parts[1][0]
    info[4] = R.claim_d(b3)[1]
    assert R.claim_routes('x', {'claim_info': info})[1][1] is True


def _jt(first_zone_betas, betas=(0.02, 0.05, 0.1)):
    """A jump table: every β jumps at 9000 r/min (second zone), the given ones also at 5000."""
    jt = {}
    for b in betas:
        chains = [([9000.0, 9060.0], [10.0, 30.0], True)]
        if b in first_zone_betas:
            chains.insert(0, ([5000.0, 5060.0], [5.0, 12.0], True))
        jt[(b, 'up')] = {'chains': chains}
        jt[(b, 'down')] = {'chains': []}
    return jt


def test_fig_18_holds_where_some_beta_jumps_in_the_second_zone_only():
    peaks0 = [4000.0, 8000.0]                    # zone boundary 6000 r/min
    parts, boundary = R.claim_e18(_jt(()), peaks0)
    assert boundary == 6000.0 and R.verdict(parts) == 'reproduced'
    parts, _ = R.claim_e18(_jt((0.1,)), peaks0)   # the paper's picture at β 0.02-0.05 only
    assert [p[1] for p in parts] == [True, True, False]
    assert R.verdict(parts) == 'partly reproduced' and 'at β 0.02, 0.05 (of' in parts[1][0]
    parts, _ = R.claim_e18(_jt((0.02, 0.05, 0.1)), peaks0)   # first-zone jumps at every β
    assert R.verdict(parts) == 'contradicted'


def test_a_weak_periodic_point_does_not_extend_the_periodic_run_of_the_onset():
    rows = _rows([(21, 'P2', 2, 'Pn'), (3, 'P2', 2, 'weak'), (10, 'C', None, 'C')])
    assert R.intermittency_onset(rows) == pytest.approx(2.05)     # after the firm P2 at 2.0


def test_a_fraction_the_weak_points_could_make_is_undecided_and_one_they_cannot_is_no():
    # Below 2 µm: 17 firm P1 and 3 weak of 20. 85 % firm, 100 % with the weak: undecided.
    rows = _rows([(17, 'P1', 1, 'P1'), (3, 'QP*', None, 'weak'), (81, 'C', None, 'C')])
    assert R.claim_b(rows)[0][0][1] is None
    # 17 firm P1, 1 weak, 2 firm P2: 18 of 20 = 90 % with the weak one: undecided.
    rows = _rows([(17, 'P1', 1, 'P1'), (1, 'QP*', None, 'weak'), (2, 'P2', 2, 'Pn'),
                  (81, 'C', None, 'C')])
    assert R.claim_b(rows)[0][0][1] is None
    # 16 firm P1, 1 weak, 3 firm P2: at most 17 of 20 = 85 %: "no" on firm points alone.
    rows = _rows([(16, 'P1', 1, 'P1'), (1, 'QP*', None, 'weak'), (3, 'P2', 2, 'Pn'),
                  (81, 'C', None, 'C')])
    assert R.claim_b(rows)[0][0][1] is False


def test_intermittency_without_series_past_the_onset_is_undecided_not_no():
    from dualrotor_ros.studies.reproduce.claims import intermittency_part, intermittency_result
    series = {c: np.zeros((50, 2)) for c in (2.0, 2.5, 3.0, 3.5)}
    # the series end at 3.5 µm, the onset is at 3.85 µm: nothing to test, so undecided
    text, ok, exclusive = intermittency_part(intermittency_result(series, 3.85))
    assert ok is None and not exclusive and 'they end at 3.5 µm' in text
    # no loss of periodic motion at all: the route is not there, so "no"
    assert intermittency_part(intermittency_result(series, None))[1] is False
