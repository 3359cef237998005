"""No private API crosses a module boundary.

- Libraries: every use of a private or internal API of rclpy, mcap, mcap_ros2 or foxglove-sdk
  goes through dualrotor_ros/compat.py: no other module of the package, the tests or the
  benchmarks imports an underscore module or name of those libraries, reaches into rclpy.impl,
  reads an underscore attribute of their modules, or uses one of the private attributes
  compat.py wraps.
- The project: no module imports another project module's underscore name
  (``from dualrotor_ros.x import _y``, ``from .x import _y``, ``import dualrotor_ros.x._y``) or
  reads one through an imported name (``x._y``). A module may use its own private names, and a
  private submodule is open to the modules of its package. Tests that check internals on purpose
  are listed in WHITE_BOX with the names they may read.
- Underscore stdlib modules (C accelerators) only where PRIVATE_MODULES allows one, with why.

compat.py is the only module exempt from the scan.
"""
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
# Where the project's modules are imported from: folder -> module name prefix ('' = top level;
# the tests import tests/support as ``support``, the benchmarks each other by file name).
PROJECT_ROOTS = {'dualrotor_ros': 'dualrotor_ros', 'tests': '', 'benchmarks': '', 'scripts': ''}
# Underscore stdlib modules a file may import: (file, why).
PRIVATE_MODULES = {
    '_signal': ('dualrotor_ros/nodes/launch_guard.py',
                "the guard must be in before `signal`'s slow import (its enums) could finish"),
}
# File -> the other modules' private names it may use, each with why.
WHITE_BOX = {
    # Internals on purpose: the installed library and its ctypes structure against a freshly
    # built one.
    'tests/model/test_model_kernel_build.py': {'_LIB', '_Block'},
}


def _private(name):
    return name.startswith('_') and not (name.startswith('__') and name.endswith('__'))


def _bad_module(module):
    parts = module.split('.')
    if parts[0] not in LIBRARIES:
        return False
    return any(_private(p) for p in parts) or module.startswith(INTERNAL_MODULES)


def module_name(path):
    """The dotted name a project file is imported by ('' if none); a package by its folder."""
    rel = os.path.relpath(path, ROOT)
    top, _, rest = rel.partition(os.sep)
    if top not in PROJECT_ROOTS or not rest:
        return ''
    parts = [PROJECT_ROOTS[top]] if PROJECT_ROOTS[top] else []
    parts += os.path.splitext(rest)[0].split(os.sep)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _project_tops():
    """The first parts of the names the project's modules are imported by."""
    tops = {'dualrotor_ros'}
    for top, prefix in PROJECT_ROOTS.items():
        if prefix:
            continue
        folder = os.path.join(ROOT, top)
        for name in (os.listdir(folder) if os.path.isdir(folder) else ()):
            if name.endswith('.py'):
                tops.add(name[:-3])
            elif os.path.isfile(os.path.join(folder, name, '__init__.py')):
                tops.add(name)
    return tops


PROJECT_TOPS = _project_tops()


def _resolve(node, module, is_package):
    """The absolute module name of an ``ImportFrom`` made in ``module`` ('' if unknown)."""
    if node.level == 0:
        return node.module or ''
    base = module.split('.') if module else []
    if not is_package:
        base = base[:-1]
    if node.level > 1:
        base = base[:-(node.level - 1)] if len(base) >= node.level - 1 else []
    if not base:
        return ''
    return '.'.join(base + ([node.module] if node.module else []))


def _crosses(target, module):
    """True if ``module`` may not use the private parts of the project module ``target``."""
    if target.split('.')[0] not in PROJECT_TOPS or target == module:
        return False
    parts = target.split('.')
    for i, part in enumerate(parts):
        if _private(part):      # a private submodule is open to its package
            owner = '.'.join(parts[:i])
            return not (module == owner or module.startswith(owner + '.'))
    return True


def project_violations(source, module='', filename='<source>', allowed=frozenset()):
    """(line, text) of every use of another project module's private name in the source, but
    for the names in ``allowed``.

    ``module`` is the dotted name of the scanned file (``<package>.__init__`` for a package's
    __init__.py)."""
    is_package = module.endswith('.__init__')
    if is_package:
        module = module[:-len('.__init__')]
    tree = ast.parse(source, filename=filename)
    found = []
    bound = {}                  # local name -> the project module it came from
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split('.')[0] in PROJECT_TOPS:
                    if any(map(_private, alias.name.split('.'))) and _crosses(alias.name, module):
                        found.append((node.lineno, f'import {alias.name}'))
                    local = alias.asname or alias.name.split('.')[0]
                    bound[local] = alias.name if alias.asname else local
                elif _private(alias.name.split('.')[0]):
                    allowed = PRIVATE_MODULES.get(alias.name.split('.')[0], ('',))[0]
                    if allowed != filename:
                        found.append((node.lineno, f'import {alias.name} (private stdlib)'))
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node, module, is_package)
            if not target or target.split('.')[0] not in PROJECT_TOPS:
                continue
            for alias in node.names:
                if ((_private(alias.name) or any(map(_private, target.split('.'))))
                        and _crosses(target, module) and alias.name not in allowed):
                    found.append((node.lineno, f'from {target} import {alias.name}'))
                bound[alias.asname or alias.name] = f'{target}.{alias.name}'
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        base = node.value
        while isinstance(base, ast.Attribute):
            base = base.value
        if (isinstance(base, ast.Name) and base.id in bound and node.attr not in allowed
                and _crosses(bound[base.id], module)):
            found.append((node.lineno, f'{base.id}....{node.attr}'))
    return found


def violations(source, filename='<source>'):
    """(line, text) of every private-API use of the libraries in the source code."""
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


def test_no_module_uses_another_project_module_s_private_names():
    bad = []
    for path in python_files():
        rel = os.path.relpath(path, ROOT)
        with open(path, encoding='utf-8') as f:
            source = f.read()
        name = module_name(path)
        if os.path.basename(path) == '__init__.py':
            name += '.__init__'
        bad += [f'{rel}:{line}: {what}' for line, what in
                project_violations(source, name, rel, WHITE_BOX.get(rel, frozenset()))]
    assert not bad, ("another module's private name (make it public, or list a white-box test "
                     'in WHITE_BOX):\n' + '\n'.join(bad))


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


def test_the_scan_finds_a_private_name_taken_from_another_project_module():
    here = 'dualrotor_ros.analysis.waterfall'
    cases = {
        # Flagged: a sibling's, another package's or a test's use of a private name.
        'from .spectra import _ENBW_BINS, segment_length': 1,
        'from dualrotor_ros.model.linear import _bearing_kinematics': 1,
        'from ..model import _kernel': 1,
        'import dualrotor_ros.model._kernel': 1,
        'from dualrotor_ros.model import kernels\nkernels._LIB.dr_layout': 1,
        'import dualrotor_ros.analysis.spectra as S\nS._segment(1)': 1,
        'from support.rig import _wait': 1,
        'import _thread': 1,
        # Not flagged: public names, the module's own private names, dunders, self's
        # attributes, other libraries' names (the library scan's business).
        'from .spectra import enbw_hz, segment_length\nfrom . import spectra\nspectra.Spectrum':
            0,
        'from dualrotor_ros.analysis.waterfall import _private_helper': 0,
        'from .waterfall import _private_helper': 0,
        'from dualrotor_ros import __version__\nself._cache = {}': 0,
        'import numpy\nnumpy._core\nfrom scipy.signal import _arraytools': 0,
    }
    for source, count in cases.items():
        assert len(project_violations(source, here)) == count, source
    listed = 'from dualrotor_ros.model import kernels\nkernels._LIB\nkernels._other'
    assert len(project_violations(listed, here, allowed={'_LIB'})) == 1
    # A package's __init__ imports from its submodules like any sibling; a private submodule
    # is open to its own package only.
    init = 'dualrotor_ros.studies.campaign.__init__'
    assert len(project_violations('from .index import _same_run', init)) == 1
    assert not project_violations('from .index import same_run', init)
    assert not project_violations('from ._impl import x', 'dualrotor_ros.studies.campaign.runs')
    assert len(project_violations('from dualrotor_ros.studies.campaign._impl import x',
                                  'dualrotor_ros.studies.sweep')) == 1
    # An underscore stdlib module only where PRIVATE_MODULES allows it.
    guard = 'dualrotor_ros/nodes/launch_guard.py'
    assert not project_violations('import _signal as signal', 'x', guard)
    assert len(project_violations('import _signal as signal', 'x', 'dualrotor_ros/other.py')) == 1


def test_module_names_are_the_names_the_project_imports():
    assert module_name(os.path.join(ROOT, 'dualrotor_ros', 'analysis', 'spectra.py')) == \
        'dualrotor_ros.analysis.spectra'
    assert module_name(os.path.join(ROOT, 'dualrotor_ros', 'studies', 'campaign',
                                    '__init__.py')) == 'dualrotor_ros.studies.campaign'
    assert module_name(os.path.join(ROOT, 'tests', 'support', 'rig.py')) == 'support.rig'
    assert {'dualrotor_ros', 'support', 'conftest', 'bench_rig'} <= PROJECT_TOPS


def test_the_scan_covers_the_package_the_tests_and_the_benchmarks():
    files = {os.path.relpath(p, ROOT) for p in python_files()}
    for expected in ('dualrotor_ros/nodes/intake.py', 'dualrotor_ros/nodes/lifecycle.py',
                     'dualrotor_ros/nodes/foxglove_server.py', 'tests/bag/test_bag_cdr.py',
                     'benchmarks/bench_foxglove.py'):
        assert expected in files
    assert 'dualrotor_ros/compat.py' not in files
