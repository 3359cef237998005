"""2-D class map through `dualrotor sweep`: tidy CSV, whole-ns steps with T_eq on whole steps."""
import math

import pytest

from dualrotor_ros.model import load_parameters
from dualrotor_ros.studies import sweep
from dualrotor_ros.studies.sweep import forcing_commensurate, read_rows, section_steps

RPM = 2 * math.pi / 60


def test_forcing_is_commensurate_for_the_default_races_only():
    # Default cage factors 0.4 / 0.4 / 0.4-0.6 / 0.45: VC lines 16, 16, 56 and 27 f_eq at S2.
    assert forcing_commensurate(load_parameters('S2'))
    assert forcing_commensurate(load_parameters('paper_fit'))
    # SKF 6205 / 6203 races: 17.92, 50.42 and 18.32 f_eq.
    assert not forcing_commensurate(load_parameters('realistic'))


def test_section_steps_put_t_eq_and_each_turn_on_whole_steps():
    dt, n_teq, q = section_steps(load_parameters('S2'), 1e-5)
    assert (dt, n_teq, q) == (pytest.approx(1e-5), 3000, 5)
    p = load_parameters('S2', {'drive.inner_speed': 7000 * RPM, 'drive.outer_speed': 8400 * RPM})
    dt, n_teq, q = section_steps(p, 1e-5)
    assert q == 5 and n_teq % q == 0 and dt <= 1e-5
    assert n_teq * dt == pytest.approx(5 * 60 / 7000, rel=1e-12)


def test_map_cli_writes_one_tidy_row_per_point(tmp_path):
    rc = sweep.main(['--parameter', 'bearing_3.clearance', '--scenario', 'paper_fit',
                     '--start', '1e-6', '--stop', '3e-6', '--step', '2e-6',
                     '--inner-speeds', str(7000 * RPM), str(8000 * RPM), str(1000 * RPM),
                     '--transient-teq', '5', '--points', '20', '--jobs', '2',
                     '--out', str(tmp_path), '--name', 'map', '--quiet'])
    assert rc == 0
    rows = read_rows(tmp_path / 'map.csv')
    assert len(rows) == 4 and (tmp_path / 'map.png').exists()
    assert {round(r['value_display'], 6) for r in rows} == {1.0, 3.0}
    for r in rows:
        # dt is whole nanoseconds; the speed moved onto it by less than 0.5 ns / dt = 5e-5.
        assert r['dt_s'] * 1e9 == pytest.approx(round(r['dt_s'] * 1e9), abs=1e-6)
        assert r['speed_inner_rpm'] == pytest.approx(r['speed'] / RPM, rel=5e-5)
        assert r['speed_outer_rpm'] == pytest.approx(1.2 * r['speed_inner_rpm'], rel=1e-12)
        assert r['status'] == 'ok' and r['kind'] and r['n_points'] == 20


def test_bad_map_arguments_are_refused(capsys):
    assert sweep.main(['--parameter', 'bearing_3.clearance', '--start', '0', '--stop', '1e-6',
                       '--step', '1e-6', '--points', '2', '--quiet']) == 2
    assert '--points' in capsys.readouterr().err
    assert sweep.main(['--parameter', 'bearing_3.clearance', '--start', '0', '--stop', '1e-6',
                       '--step', '1e-6', '--dt', 'nan', '--quiet']) == 2
