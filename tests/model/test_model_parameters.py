"""Parameter set: loading, scenarios and refusal of bad input (issue 2 section 4)."""
import math
import subprocess
import sys

import pytest

from dualrotor_ros.model import ParameterError, Simulator, load_parameters, scenario_names
from dualrotor_ros.model.parameters import config_dir, cubic_stiffness_from_beta


def test_default_set_is_docs_model_section_6():
    p = load_parameters('S2')
    assert p['rotor_inner.mass'] == 14.0 and p['rotor_outer.polar_inertia'] == 0.020
    assert p['bearing_3.n_balls'] == 10 and p['bearing_4.inner_race_radius'] == 0.045
    assert p['pedestal_4.mass'] == 2.5 and p['bearing_1.contact_stiffness'] == 1.06e10
    assert p['pedestal_1.cubic_stiffness'] == pytest.approx(1.0e15 * 0.1 / 0.9, rel=1e-12)
    assert p['drive.inner_speed'] == pytest.approx(10000 * 2 * math.pi / 60)
    assert p['drive.outer_speed'] == pytest.approx(12000 * 2 * math.pi / 60)
    assert p.steps_per_sample == 20


def test_scenarios_overlay_the_default():
    assert {'S0', 'S1', 'S2', 'paper_fit', 'S3-I', 'S3-O'} <= set(scenario_names())
    s0 = load_parameters('S0')
    assert s0['drive.inner_speed'] == 0 and s0['rotor_inner.eccentricity'] == 0
    s1 = load_parameters('S1')
    assert s1['drive.outer_speed'] == pytest.approx(120 * 2 * math.pi / 60)
    fit = load_parameters('paper_fit')
    assert fit['rotor_outer.eccentric_angle'] == pytest.approx(math.pi)
    assert fit['pedestal_2.damping'] == 620.0
    # paper_fit overlay (docs/model.md): support beta 0.06
    assert fit['pedestal_1.cubic_stiffness'] == pytest.approx(6.383e13, rel=1e-3)
    assert cubic_stiffness_from_beta(0.1, 2.5e6) == pytest.approx(1.111e14, rel=1e-3)


@pytest.mark.parametrize('key, value, words', [
    ('rotor_inner.mass', -1.0, ['rotor_inner.mass', 'outside the allowed range', 'kg']),
    ('rotor_outer.mass', float('nan'), ['rotor_outer.mass', 'finite']),
    ('pedestal_2.stiffness', -2.5e6, ['pedestal_2.stiffness', 'N/m']),
    ('bearing_3.clearance', float('nan'), ['bearing_3.clearance', 'finite']),
    ('bearing_1.clearance', -1e-6, ['bearing_1.clearance', 'range']),
    ('bearing_2.n_balls', 8.5, ['bearing_2.n_balls', 'integer']),
    ('bearing_4.contact_exponent', 1.3, ['bearing_4.contact_exponent', '1.5']),
    ('simulation.dt', 0.0, ['simulation.dt', 'allowed range']),
    ('simulation.dt', -5e-6, ['simulation.dt']),
    ('simulation.sample_rate', 30000.0, ['sample_rate', 'does not divide']),
    ('no_such.key', 1.0, ['unknown parameter', 'no_such.key']),
])
def test_bad_values_are_refused_with_key_and_range(key, value, words):
    with pytest.raises(ParameterError) as err:
        load_parameters('S2', {key: value})
    for w in words:
        assert w in str(err.value)


def test_unknown_yaml_key_and_unknown_scenario(tmp_path):
    text = open(f'{config_dir()}/model.yaml').read().replace('  clearance: 1.0e-6',
                                                             '  clearence: 1.0e-6', 1)
    bad = tmp_path / 'model.yaml'
    bad.write_text(text)
    with pytest.raises(ParameterError, match='unknown parameters bearing_1.clearence'):
        load_parameters('S2', model_file=str(bad))
    with pytest.raises(ParameterError, match="unknown scenario 'S9'"):
        load_parameters('S9')


def test_roller_exponent_accepted_and_used():
    p = load_parameters('S2', {'bearing_2.contact_exponent': 10 / 9})
    assert p['bearing_2.contact_exponent'] == pytest.approx(10 / 9)


def test_setpoints_refused_with_the_limit():
    sim = Simulator(load_parameters('S2'))
    before = sim.setpoints
    for bad in (float('nan'), float('inf'), -1.0, 1e9):
        with pytest.raises(ParameterError, match=r'\[0, 2000\] rad/s'):
            sim.set_speed_setpoint('inner', bad)
    assert (sim.setpoints == before).all()
    with pytest.raises(ParameterError, match='cannot change on a running model'):
        sim.update_parameters({'rotor_inner.mass': 10.0})
    with pytest.raises(ParameterError, match='bearing_3.clearance'):
        sim.update_parameters({'bearing_3.clearance': -1.0})


def test_model_core_imports_no_ros():
    code = ('import sys, dualrotor_ros.model, dualrotor_ros.model.linear, '
            'dualrotor_ros.model.reference, dualrotor_ros.tools.simulate; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py") '
            'or m.startswith("dualrotor_ros.nodes")]; print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_model_sources_import_no_ros_even_lazily():
    import pathlib
    import re

    import dualrotor_ros.model
    model = pathlib.Path(dualrotor_ros.model.__file__).parent
    bad = re.compile(r'^\s*(from|import)\s+(ament_index_python|rclpy|rosidl\w*|launch\w*)\b', re.M)
    for source in model.glob('*.py'):
        assert not bad.search(source.read_text()), source.name


def test_config_dir_of_an_install_prefix_without_ament(tmp_path):
    share = tmp_path / 'share' / 'dualrotor_ros' / 'config'
    share.mkdir(parents=True)
    (share / 'model.yaml').write_text('gravity: 9.81\n')
    code = 'from dualrotor_ros.model.parameters import config_dir; print(config_dir())'
    env = dict(__import__('os').environ, AMENT_PREFIX_PATH=str(tmp_path))
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, env=env)
    assert out.stdout.strip() == str(share), out.stderr
