"""The package installs as an ament_python package: metadata, resources, entry points."""
import configparser
import importlib
import os
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_package_xml_is_format_3_ament_python_with_runtime_deps():
    root = ET.parse(os.path.join(ROOT, 'package.xml')).getroot()
    assert root.get('format') == '3' and root.findtext('name') == 'dualrotor_ros'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'std_msgs', 'sensor_msgs', 'rosgraph_msgs', 'diagnostic_msgs',
            'std_srvs'} <= deps


def test_resources_and_script_dirs_for_ros2_run():
    assert os.path.isfile(os.path.join(ROOT, 'resource', 'dualrotor_ros'))
    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(ROOT, 'setup.cfg'))
    assert cfg['develop']['script_dir'] == '$base/lib/dualrotor_ros'
    assert cfg['install']['install_scripts'] == '$base/lib/dualrotor_ros'
    for name in ('model.yaml', 'scenarios.yaml', 'rig.yaml'):
        assert os.path.isfile(os.path.join(ROOT, 'config', name))


def test_console_scripts_resolve():
    from importlib.metadata import entry_points
    scripts = {e.name: e.value for e in entry_points(group='console_scripts')
               if e.value.startswith('dualrotor_ros.')}
    assert {'dualrotor', 'rig', 'recorder', 'replay', 'ramp', 'monitor'} <= set(scripts)
    for target in scripts.values():
        module, func = target.split(':')
        assert callable(getattr(importlib.import_module(module), func)), target
