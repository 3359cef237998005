"""Layering: studies drive the model and use analysis; analysis never imports studies or nodes;
neither pulls in ROS. Reference tables load from the installed package, not from a path."""
import subprocess
import sys


def _modules_after(imports):
    code = (f'import sys, {imports}; '
            'print(" ".join(m for m in sys.modules if m.startswith(("rclpy", "dualrotor_ros"))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True,
                         cwd='/')
    return set(out.stdout.split())


def test_analysis_imports_neither_studies_nor_nodes_nor_ros():
    mods = _modules_after('dualrotor_ros.analysis, dualrotor_ros.analysis.plots')
    assert not [m for m in mods if m.startswith(('rclpy', 'dualrotor_ros.studies',
                                                 'dualrotor_ros.nodes'))]


def test_studies_import_no_ros_and_no_nodes():
    mods = _modules_after('dualrotor_ros.studies.reproduce, dualrotor_ros.studies.sweep')
    assert 'dualrotor_ros.model' in mods and 'dualrotor_ros.analysis' in mods
    assert not [m for m in mods if m.startswith(('rclpy', 'dualrotor_ros.nodes'))]


def test_reference_tables_are_package_data_read_without_the_source_tree():
    from dualrotor_ros.studies import reproduce
    assert len(reproduce.s1_expected('default')) == 7
    assert reproduce.critical_reference()[('default', 'inner')][0] == 4644
    assert set(reproduce.claim_texts()) == {'a', 'f', 'b', 'c', 'd3', 'd4', 'r', 'e17', 'e18'}
    assert len(reproduce.paper_fit_reference()) > 100
    import glob
    import os
    sources = glob.glob(os.path.join(os.path.dirname(reproduce.__file__), '*.py'))
    assert len(sources) > 1                                    # the whole package is read
    for path in sources:                                       # no output path from the source
        assert '__file__' not in open(path).read().replace("'__file__'", ''), path
