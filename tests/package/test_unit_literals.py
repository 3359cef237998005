"""Unit conversions only through dualrotor_ros/contract/units.py: no module of a covered folder
writes a conversion factor as a literal (1e6 for µm, 2 pi / 60 for r/min, 1e9 for ns, ...).

The scan reads the syntax tree (so strings and comments never count; f-string expressions do).
It flags
- a factor of CONVERSION_FACTORS as the right operand of *, / or // (``x * 1e9``,
  ``rpm / 60``) or as a dividend (``1e9 / rate``, ``60 / (2 * pi)``); a factor written first
  and multiplied (``1e-9 * x``) is how the code writes a relative tolerance, and passes;
- the integer 1_000_000_000 anywhere (ns per s in stamp arithmetic: ``units.NS_PER_S``);
- a division by one turn, ``/ (2 * pi)`` (rad/s -> Hz, rad -> turns: ``units.RAD_PER_TURN``).
Physical constants and bounds (a 0.1 µm point deflection, ``high=1e6`` s) are no operand of a
conversion and pass.
"""
import ast
import os

from support.package_files import modules

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, 'dualrotor_ros')
UNITS = os.path.join('contract', 'units.py')
# Folders (and modules) whose owners have moved their conversions to units.py; add yours.
COVERED = ('model', 'contract', 'tools', 'nodes', 'bag', 'analysis', 'studies', 'compat.py')
CONVERSION_FACTORS = {1e-9, 1e9, 1e-6, 1e6, 1e-3, 1e3, 60.0, 30.0}
NS_PER_S = 1_000_000_000
# (module, flagged expression): why that literal is not a unit conversion.
ALLOWED = {
    (os.path.join('tools', 'bench.py'), "r['steps_per_second'] / 1e6"):
        'a count in millions (M steps/s), not a unit',
    (os.path.join('tools', 'bench.py'), "r['steps_per_second_min'] / 1e6"):
        'a count in millions (M steps/s), not a unit',
    (os.path.join('tools', 'bench.py'), "r['steps_per_second_max'] / 1e6"):
        'a count in millions (M steps/s), not a unit',
    (os.path.join('tools', 'bench.py'), "r['steps_per_cpu_second'] / 1e6"):
        'a count in millions (M steps/s), not a unit',
}


def _factor(node):
    return (isinstance(node, ast.Constant) and type(node.value) in (int, float)
            and float(node.value) in CONVERSION_FACTORS
            and not (type(node.value) is int and node.value == NS_PER_S))


def _is_turn(node):
    """2 * pi (math.pi, np.pi or a bare pi), 2 or 2.0."""
    return (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult)
            and isinstance(node.left, ast.Constant) and node.left.value == 2
            and (getattr(node.right, 'attr', None) == 'pi'
                 or getattr(node.right, 'id', None) == 'pi'))


def conversions(source):
    """(line, expression, reason) of every literal unit conversion in the source code."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Constant) and type(node.value) is int and node.value == NS_PER_S:
            found.append((node, 'ns per s: use units.NS_PER_S'))
        elif isinstance(node, ast.BinOp):
            divides = isinstance(node.op, (ast.Div, ast.FloorDiv))
            if (isinstance(node.op, ast.Mult) or divides) and _factor(node.right):
                found.append((node, 'a literal conversion factor'))
            elif isinstance(node.op, ast.Div) and _factor(node.left):
                found.append((node, 'a literal conversion factor'))
            elif divides and _is_turn(node.right):
                found.append((node, 'a division by one turn: use units.RAD_PER_TURN'))
    return [(n.lineno, ast.get_source_segment(source, n), why) for n, why in found]


def _covered_modules():
    return modules(COVERED)


def _findings():
    out = []
    for rel in _covered_modules():
        if rel == UNITS:
            continue
        with open(os.path.join(PACKAGE, rel), encoding='utf-8') as f:
            source = f.read()
        for line, code, reason in conversions(source):
            if (rel, code) not in ALLOWED:
                out.append(f'{rel}:{line}: {code}: {reason}')
    return out


def test_the_scan_flags_conversions_and_passes_tolerances():
    flagged = [
        'stamp = ns * 1e-9', 'ns = int(t * 1e9)', 'sec, nsec = divmod(ns, 1_000_000_000)',
        'period_ns = 1e9 / rate', 'w = rpm * 2 * math.pi / 60', 'rpm = w * 60 / (2 * math.pi)',
        'f = w / (2 * np.pi)', 'um = m * 1e6', 'm = um * 1e-6', 'ms = s * 1e3',
        "text = f'{x / 1e9:g} s'"]
    for code in flagged:
        assert conversions(code + '\n'), code
    passed = [
        'ok = abs(r - k) > 1e-9 * r', 'd0 = 0.1e-6', "p.add_argument('--t', default=60)",
        'n = int(math.ceil(a / b - 1e-9))', 'spacing = 2 * math.pi / nb', 'lim = 1e6',
        "text = 'x * 1e9'  # x * 1e9", 'count = 1_000_000', 'tol = 1e-9', 'k = 1e9 * 2']
    for code in passed:
        assert not conversions(code + '\n'), code


def test_no_literal_unit_conversion_outside_units_py():
    modules = list(_covered_modules())
    assert len(modules) > 40                     # the covered folders were found
    found = _findings()
    assert not found, ('literal unit conversions (use dualrotor_ros/contract/units.py):\n'
                       + '\n'.join(found))


def test_every_allowed_expression_is_still_there():
    """An allow-list entry whose expression is gone is stale: remove it."""
    for rel, code in ALLOWED:
        with open(os.path.join(PACKAGE, rel), encoding='utf-8') as f:
            assert code in {c for _, c, _ in conversions(f.read())}, (rel, code)
