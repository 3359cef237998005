"""Fault parameter set, ground-truth log and YAML fault schedules (model/faults.py)."""
import math
import os

import pytest
import yaml

from dualrotor_ros.model import faults as F
from dualrotor_ros.model import load_parameters

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(ROOT, 'config', 'faults')


def _write(tmp_path, text, name='s.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- the parameter set ---------------------------------------------------------------------------

def test_fault_parameter_set_names_every_fault_of_the_issue():
    names = set(F.FAULT_PARAMETERS)
    assert len(names) == len(F.FAULT_PARAMETERS)            # no duplicates
    for b in (1, 2, 3, 4):
        for race in ('inner', 'outer'):
            for q in ('depth', 'width', 'angle'):
                assert f'bearing_{b}.{race}_race_defect_{q}' in names
        assert f'bearing_{b}.clearance' in names
    for s in ('rub_inner', 'rub_outer', 'rub_shafts'):
        assert {f'{s}.clearance', f'{s}.stiffness', f'{s}.friction', f'{s}.damping',
                f'{s}.radius'} <= names
    for p in (1, 2, 4):
        assert {f'pedestal_{p}.offset_x', f'pedestal_{p}.offset_y'} <= names
    assert 'pedestal_3.offset_x' not in names                 # bearing 3 has no pedestal
    assert {'drive.outer_direction', 'rotor_inner.eccentricity', 'rotor_outer.eccentricity',
            'sensors.probe_noise', 'sensors.probe_quantisation', 'sensors.probe_runout',
            'sensors.probe_range', 'sensors.accelerometer_noise', 'sensors.keyphasor_jitter',
            'sensors.seed'} <= names
    # 24 defect + 15 rub + 6 offset + 1 direction + 4 unbalance + 4 clearance + 7 sensor keys
    assert len(names) == 61


# -- ground truth --------------------------------------------------------------------------------

def test_fault_log_holds_the_complete_state_and_each_change_with_its_time():
    params = load_parameters('S1')
    log = F.FaultLog(params)
    start = yaml.safe_load(log.text())
    assert start['schema'] == 'dualrotor_ros/faults' and start['version'] == 1
    assert start['scenario'] == 'S1'
    assert start['changes'] == [] and start['active'] == []
    assert start['state']['rotor_inner.eccentricity'] == params['rotor_inner.eccentricity']
    assert set(start['state']) == set(F.available_fault_parameters())

    rec = log.record({'rotor_inner.eccentricity': 80e-6, 'bearing_3.clearance': 2e-6,
                      'drive.max_acceleration': 10.0}, 12.5)
    assert [e['parameter'] for e in rec] == ['bearing_3.clearance', 'rotor_inner.eccentricity']
    log.record({'rotor_inner.eccentricity': 80e-6}, 13.0)            # unchanged: not a change
    log.record({'rotor_inner.eccentricity': 20e-6}, 20.0)
    data = F.parse_fault_text(log.text())
    assert data['state']['rotor_inner.eccentricity'] == 20e-6
    assert data['state']['bearing_3.clearance'] == 2e-6
    assert data['initial']['rotor_inner.eccentricity'] == 50e-6
    assert 'drive.max_acceleration' not in data['state']
    assert data['changes'] == [
        {'time_s': 12.5, 'parameter': 'bearing_3.clearance', 'previous': 1e-6, 'new': 2e-6},
        {'time_s': 12.5, 'parameter': 'rotor_inner.eccentricity', 'previous': 50e-6,
         'new': 80e-6},
        {'time_s': 20.0, 'parameter': 'rotor_inner.eccentricity', 'previous': 80e-6,
         'new': 20e-6},
    ]


def test_fault_log_active_list_describes_what_is_not_healthy():
    state = {k: 0.0 for k in F.FAULT_PARAMETERS}
    state['drive.outer_direction'] = 1
    log = F.FaultLog(state, scenario='S2')
    assert log.as_dict()['active'] == []
    log.record({'bearing_1.inner_race_defect_depth': 5e-6,
                'bearing_1.inner_race_defect_width': 0.1, 'rub_outer.stiffness': 1e6,
                'pedestal_2.offset_y': -20e-6, 'drive.outer_direction': -1,
                'sensors.probe_noise': 2e-7, 'sensors.seed': 7}, 3.0)
    active = log.as_dict()['active']
    assert any(a.startswith('bearing_1 inner race defect 5e-06 m') for a in active)
    assert any(a.startswith('rub_outer ring') for a in active)
    assert any(a.startswith('pedestal_2 support offset') for a in active)
    assert 'outer rotor counter-rotating' in active
    assert 'sensors.probe_noise = 2e-07' in active
    assert not any('seed' in a for a in active)
    assert len(log.changes) == 7


def test_fault_log_refuses_a_bad_time_and_parse_refuses_foreign_text():
    log = F.FaultLog({'rotor_inner.eccentricity': 1e-6})
    for t in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            log.record({'rotor_inner.eccentricity': 2e-6}, t)
    assert log.changes == []
    for text in ('a: [', 'just text', 'schema: other\nversion: 1\nstate: {}\nchanges: []',
                 'schema: dualrotor_ros/faults\nversion: 2\nstate: {}\nchanges: []'):
        with pytest.raises(ValueError):
            F.parse_fault_text(text)


# -- schedules -----------------------------------------------------------------------------------

def test_example_schedules_load_and_expand():
    spall = F.load_schedule(os.path.join(EXAMPLES, 'spall_bearing1.yaml'))
    times = [t for t, _ in spall.steps]
    # from 10 s to 190 s every 5 s: 37 times, the first also setting width and angle
    assert len(times) == 37 and times[0] == 10.0 and times[-1] == 190.0
    assert all(abs(b - a - 5.0) < 1e-12 for a, b in zip(times, times[1:]))
    first = spall.steps[0][1]
    assert first['bearing_1.inner_race_defect_width'] == 0.1
    assert first['bearing_1.inner_race_defect_depth'] == 1e-6
    depth = {t: ch['bearing_1.inner_race_defect_depth'] for t, ch in spall.steps}
    assert depth[100.0] == pytest.approx(1e-6 + 9e-6 * 90.0 / 180.0, rel=1e-12)
    assert depth[190.0] == pytest.approx(10e-6, rel=1e-12)
    step = F.load_schedule(os.path.join(EXAMPLES, 'unbalance_step.yaml'))
    assert step.steps == [(30.0, {'rotor_inner.eccentricity': 80e-6})]
    assert F.load_schedule(os.path.join(EXAMPLES, 'spall_bearing1_quick.yaml')).steps[0][0] == 0


def test_due_is_half_open_so_consecutive_windows_see_each_step_once(tmp_path):
    path = _write(tmp_path, '''
every: 0.5
faults:
  - {at: 0.0, set: {rotor_inner.eccentricity: 10.0e-6}}
  - {at: 1.0, set: {rotor_outer.eccentricity: 0.0}}
  - {from: 2.0, to: 3.2, ramp: {bearing_1.clearance: [0.0, 1.2e-6]}}
''')
    s = F.load_schedule(path)
    assert [t for t, _ in s.steps] == [0.0, 1.0, 2.0, 2.5, 3.0, 3.2]   # the end is kept exact
    assert s.steps[3][1]['bearing_1.clearance'] == pytest.approx(0.5e-6, rel=1e-12)
    seen = []
    edges = [0.0, 0.02, 1.0, 1.5, 2.5, 3.2, 10.0]
    for a, b in zip(edges, edges[1:]):
        seen += s.due(a, b)
    assert seen == s.steps
    assert s.due(0.01, 0.99) == []
    assert s.end_s == 3.2
    assert s.parameters == ['bearing_1.clearance', 'rotor_inner.eccentricity',
                            'rotor_outer.eccentricity']


BAD = [
    ('faults:\n  - {at: -1.0, set: {rotor_inner.eccentricity: 1.0e-6}}', 'at must be >= 0'),
    ('faults:\n  - {at: .nan, set: {rotor_inner.eccentricity: 1.0e-6}}', 'at must be finite'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.eccentricity: .nan}}', 'must be finite'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.eccentricity: .inf}}', 'must be finite'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.eccentricity: -1.0e-6}}', 'outside the allowed'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.eccentricity: yes}}', 'must be a number'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.eccentricity: "5e-6 m"}}', 'must be a number'),
    ('faults:\n  - {at: 1.0, set: {bearing_9.clearance: 1.0e-6}}', 'not a fault parameter'),
    ('faults:\n  - {at: 1.0, set: {rotor_inner.mass: 1.0}}', 'not a fault parameter'),
    ('faults:\n  - {at: 1.0, sett: {rotor_inner.eccentricity: 1.0e-6}}', 'unknown key(s) sett'),
    ('faults:\n  - {at: 1.0}', 'needs both at'),
    ('faults:\n  - {at: 1.0, set: {}}', 'non-empty mapping'),
    ('faults:\n  - [1, 2]', 'expected a mapping'),
    ('faults:\n  - {when: 1.0}', 'expected a step'),
    ('faults: []', 'non-empty list'),
    ('faultz:\n  - {at: 1.0, set: {rotor_inner.eccentricity: 1.0e-6}}', 'unknown top-level'),
    ('schema: something_else\nfaults:\n  - {at: 1.0, set: {bearing_1.clearance: 0.0}}',
     'expected dualrotor_ros/fault_schedule'),
    ('version: 7\nfaults:\n  - {at: 1.0, set: {bearing_1.clearance: 0.0}}', 'version 7'),
    ('faults:\n  - {from: 5.0, to: 2.0, every: 1.0, ramp: {bearing_1.clearance: [0.0, 1.0e-6]}}',
     'must be after from'),
    ('faults:\n  - {from: 0.0, to: 2.0, ramp: {bearing_1.clearance: [0.0, 1.0e-6]}}',
     'needs every'),
    ('faults:\n  - {from: 0.0, to: 2.0, every: 0.0, ramp: {bearing_1.clearance: [0.0, 1.0e-6]}}',
     'every must be > 0'),
    ('faults:\n  - {from: 0.0, to: 2.0, every: 1.0, ramp: {bearing_1.clearance: 1.0e-6}}',
     'must be [start, end]'),
    ('faults:\n  - {from: 0.0, to: 1.0e6, every: 1.0e-3, ramp: {bearing_1.clearance: [0, 1.0e-6]}}',
     'at most'),
    ('faults:\n  - {at: 1.0, set: {bearing_1.clearance: 1.0e-6}}\n'
     '  - {at: 1.0, set: {bearing_1.clearance: 2.0e-6}}', 'at the same time'),
]


@pytest.mark.parametrize('text, message', BAD)
def test_bad_schedules_are_refused_in_one_line_naming_the_entry(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(F.ScheduleError) as exc:
        F.load_schedule(path)
    msg = str(exc.value)
    assert message in msg and '\n' not in msg and path in msg
    if text.startswith('faults:\n  - {'):
        assert 'faults[' in msg


def test_missing_and_garbage_files_are_refused(tmp_path):
    with pytest.raises(F.ScheduleError, match='cannot read'):
        F.load_schedule(str(tmp_path / 'none.yaml'))
    with pytest.raises(F.ScheduleError, match='not valid YAML'):
        F.load_schedule(_write(tmp_path, 'faults: [ {at: 1'))
    with pytest.raises(F.ScheduleError, match='mapping at the top level'):
        F.load_schedule(_write(tmp_path, '- 1\n- 2\n'))
    binary = tmp_path / 'bin.yaml'
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(F.ScheduleError):
        F.load_schedule(str(binary))


def test_schedule_checked_against_the_model_applies_steps_in_order(tmp_path):
    params = load_parameters('S1')
    ok = _write(tmp_path, 'faults:\n  - {at: 1.0, set: {bearing_2.clearance: 5.0e-6}}')
    assert len(F.load_schedule(ok, params=params)) == 1
    assert len(F.load_schedule(os.path.join(EXAMPLES, 'spall_bearing1.yaml'), params)) == 37
    # Bearing 1 has 8 balls: a defect arc wider than 2 pi / 8 = 0.785 rad is refused, and with
    # the model's reason, before anything runs.
    wide = _write(tmp_path, 'faults:\n  - {at: 0.0, set: {bearing_1.inner_race_defect_depth: '
                  '1.0e-6}}\n  - {from: 5.0, to: 10.0, every: 1.0, ramp: '
                  '{bearing_1.inner_race_defect_width: [0.5, 1.0]}}', 'wide.yaml')
    with pytest.raises(F.ScheduleError, match=r'ball spacing') as exc:
        F.load_schedule(wide, params)
    assert 'faults[1]' in str(exc.value) and 'at 8 s' in str(exc.value)   # 0.8 rad
    for text, reason in (
            ('{at: 2.0, set: {bearing_3.outer_race_defect_depth: -1.0e-6}}', 'outside'),
            ('{at: 2.0, set: {rub_outer.clearance: 0.0}}', r'\(0, 0.01\]'),
            ('{at: 2.0, set: {rub_shafts.friction: 1.5}}', r'\[0, 1\]'),
            ('{at: 2.0, set: {drive.outer_direction: 0}}', 'not allowed')):
        with pytest.raises(F.ScheduleError, match=reason):
            F.load_schedule(_write(tmp_path, f'faults:\n  - {text}'), params)
