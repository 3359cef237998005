"""Type hints on the public functions: every public function and method (name not starting with
_) of a covered folder annotates its return and every parameter but self/cls, *args and
**kwargs included. Read with ast, so nothing is imported (the nodes need no ROS here).

Public: defined at module level, or in a public class at module level (nested classes too);
functions nested in functions and members of _private classes are implementation."""
import ast
import os

from support.package_files import modules

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, 'dualrotor_ros')
# Folders (and modules) whose public functions are annotated; add yours when it is done.
COVERED = ('model', 'contract', 'tools', 'nodes', 'bag', 'analysis', 'studies', 'compat.py')


def public_functions(tree):
    """(qualified name, FunctionDef, is a method) of the public functions of a module."""
    def walk(body, prefix, in_class):
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith('_'):
                yield from walk(node.body, f'{prefix}{node.name}.', True)
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if not node.name.startswith('_'):
                    yield prefix + node.name, node, in_class
            elif isinstance(node, (ast.If, ast.Try)):       # if TYPE_CHECKING, try/except
                blocks = [node.body, node.orelse, getattr(node, 'finalbody', [])]
                blocks += [h.body for h in getattr(node, 'handlers', [])]
                for block in blocks:
                    yield from walk(block, prefix, in_class)
    yield from walk(tree.body, '', False)


def missing_annotations(node, is_method):
    """Names of the parameters without an annotation ('return' for the return)."""
    args = node.args
    positional = args.posonlyargs + args.args
    out = []
    for i, arg in enumerate(positional):
        decorators = {getattr(d, 'id', None) for d in node.decorator_list}
        if i == 0 and is_method and 'staticmethod' not in decorators \
                and arg.arg in ('self', 'cls'):
            continue
        if arg.annotation is None:
            out.append(arg.arg)
    out += [a.arg for a in args.kwonlyargs if a.annotation is None]
    if args.vararg is not None and args.vararg.annotation is None:
        out.append('*' + args.vararg.arg)
    if args.kwarg is not None and args.kwarg.annotation is None:
        out.append('**' + args.kwarg.arg)
    if node.returns is None:
        out.append('return')
    return out


def unannotated(source):
    """['name (line): missing, ...'] of the public functions of a module's source."""
    found = []
    for name, node, is_method in public_functions(ast.parse(source)):
        missing = missing_annotations(node, is_method)
        if missing:
            found.append(f'{name} (line {node.lineno}): {", ".join(missing)}')
    return found


def _covered_modules():
    return modules(COVERED)


def test_the_check_finds_what_is_missing():
    source = '''
def f(a, b: int, *args: int, c=1, **kw) -> None: ...
def g(x: int) -> int: ...
def _private(x): ...
class C:
    def m(self, x: int): ...
    @classmethod
    def k(cls) -> None: ...
    @staticmethod
    def s(self) -> None: ...
    def _hidden(self, y): ...
    class Inner:
        def n(self) -> int: ...
class _P:
    def m(self, x): ...
if True:
    def h(y) -> None: ...
def outer() -> None:
    def inner(z): ...
'''
    assert unannotated(source) == [
        'f (line 2): a, c, **kw', 'C.m (line 6): return', 'C.s (line 10): self',
        'h (line 17): y']


def test_public_functions_of_the_covered_folders_are_annotated():
    modules = list(_covered_modules())
    assert len(modules) > 40                         # the covered folders were found
    report = []
    for rel in modules:
        with open(os.path.join(PACKAGE, rel), encoding='utf-8') as f:
            report += [f'{rel}: {item}' for item in unannotated(f.read())]
    assert not report, ('public functions without type hints (annotate every parameter but '
                        'self/cls, and the return):\n' + '\n'.join(report))
