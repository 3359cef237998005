"""The package's Python modules, for the tests that scan its source."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, 'dualrotor_ros')


def modules(covered):
    """Paths, relative to the package, of the modules in `covered` (folders and files)."""
    for entry in covered:
        path = os.path.join(PACKAGE, entry)
        if path.endswith('.py'):
            yield entry
            continue
        for folder, _, files in os.walk(path):
            for name in sorted(files):
                if name.endswith('.py'):
                    yield os.path.relpath(os.path.join(folder, name), PACKAGE)
