"""Modules by responsibility: none of the package's Python modules is over 500 lines (the C
kernel's files are counted apart: they are the hot path, kept whole for the compiler)."""
import glob
import os

PACKAGE = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                       'dualrotor_ros')
LIMIT = 500


def test_no_python_module_of_the_package_is_over_the_limit():
    sizes = {}
    for path in glob.glob(os.path.join(PACKAGE, '**', '*.py'), recursive=True):
        with open(path, encoding='utf-8') as f:
            sizes[os.path.relpath(path, PACKAGE)] = sum(1 for _ in f)
    assert len(sizes) > 50                       # the whole package was found
    over = {p: n for p, n in sizes.items() if n > LIMIT}
    assert not over, f'modules over {LIMIT} lines (split them by responsibility): {over}'
