"""Every use of a private or internal API of rclpy, mcap, mcap_ros2 or foxglove-sdk goes through
dualrotor_ros/compat.py: no other module of the package, the tests or the benchmarks imports an
underscore module or name of those libraries, reaches into rclpy.impl, reads an underscore
attribute of their modules, or uses one of the private attributes compat.py wraps."""
import ast
import os

from dualrotor_ros import compat

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCANNED = ('dualrotor_ros', 'tests', 'benchmarks', 'scripts')
SHIM = os.path.join(ROOT, 'dualrotor_ros', 'compat.py')
LIBRARIES = {'rclpy', 'mcap', 'mcap_ros2', 'foxglove'}
INTERNAL_MODULES = ('rclpy.impl',)
# Attributes of library objects (not modules) that compat.py wraps.
WRAPPED_ATTRIBUTES = {'take_message', '_futures', 'rclpy_implementation'}
IMPORTERS = {'import_module', 'importorskip', '__import__'}


def _private(name):
    return name.startswith('_') and not (name.startswith('__') and name.endswith('__'))


def _bad_module(module):
    parts = module.split('.')
    if parts[0] not in LIBRARIES:
        return False
    return any(_private(p) for p in parts) or module.startswith(INTERNAL_MODULES)


def violations(source, filename='<source>'):
    """(line, text) of every private-API use in the source code."""
    tree = ast.parse(source, filename=filename)
    found = []
    library_names = set()      # local names bound to a library module
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _bad_module(alias.name):
                    found.append((node.lineno, f'import {alias.name}'))
                if alias.name.split('.')[0] in LIBRARIES:
                    library_names.add((alias.asname or alias.name).split('.')[0])
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split('.')[0] not in LIBRARIES:
                continue
            for alias in node.names:
                if _private(alias.name) or _bad_module(f'{node.module}.{alias.name}'):
                    found.append((node.lineno, f'from {node.module} import {alias.name}'))
                library_names.add(alias.asname or alias.name)
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and (getattr(node.func, 'attr', None) or getattr(node.func, 'id', None))
              in IMPORTERS and _bad_module(node.args[0].value)):
            found.append((node.lineno, f'dynamic import of {node.args[0].value}'))
        elif isinstance(node, ast.Constant) and node.value == compat.FOXGLOVE_DROP_LOGGER:
            found.append((node.lineno, 'foxglove-sdk internal logger name'))
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        if node.attr in WRAPPED_ATTRIBUTES:
            found.append((node.lineno, f'.{node.attr}'))
        elif _private(node.attr):
            base = node.value
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name) and base.id in library_names:
                found.append((node.lineno, f'{base.id}....{node.attr}'))
    return found


def python_files():
    for top in SCANNED:
        for folder, dirs, files in os.walk(os.path.join(ROOT, top)):
            dirs[:] = [d for d in dirs if d not in ('__pycache__', 'build')]
            for name in files:
                path = os.path.join(folder, name)
                if name.endswith('.py') and path != SHIM:
                    yield path


def test_no_private_api_use_outside_compat():
    bad = []
    for path in python_files():
        with open(path, encoding='utf-8') as f:
            source = f.read()
        bad += [f'{os.path.relpath(path, ROOT)}:{line}: {what}'
                for line, what in violations(source, path)]
    assert not bad, 'private API outside dualrotor_ros/compat.py:\n' + '\n'.join(bad)


def test_the_scan_finds_each_kind_of_private_use():
    cases = {
        'from mcap_ros2._dynamic import generate_dynamic': 1,
        'from mcap_ros2 import _dynamic': 1,
        'import mcap_ros2._dynamic as d': 1,
        'from rclpy.impl.implementation_singleton import rclpy_implementation': 1,
        'import rclpy\nrclpy._rclpy_pybind11': 1,
        'import foxglove\nfoxglove._foxglove_py.start_server': 1,
        'sub.handle.take_message(String, True)': 1,
        'executor._futures': 1,
        'importlib.import_module("mcap_ros2._dynamic")': 1,
        f'logging.getLogger({compat.FOXGLOVE_DROP_LOGGER!r})': 1,
        # Public API and private names of other modules pass.
        'from rclpy.node import Node\nfrom mcap.reader import make_reader': 0,
        'import numpy\nnumpy._core': 0,
        'self._lock = None\nfrom dualrotor_ros import compat\ncompat._missing': 0,
    }
    for source, count in cases.items():
        assert len(violations(source)) == count, source


def test_the_scan_covers_the_package_the_tests_and_the_benchmarks():
    files = {os.path.relpath(p, ROOT) for p in python_files()}
    for expected in ('dualrotor_ros/nodes/intake.py', 'dualrotor_ros/nodes/lifecycle.py',
                     'dualrotor_ros/nodes/foxglove_server.py', 'tests/bag/test_bag_cdr.py',
                     'benchmarks/bench_foxglove.py'):
        assert expected in files
    assert 'dualrotor_ros/compat.py' not in files
