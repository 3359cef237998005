"""How the C kernel (``csrc/``) is built: sources, compiler flags, the source hash.

Imports nothing but the standard library, so that ``setup.py`` can load it by path inside
pip's isolated build environment. ``python -m dualrotor_ros.model.kernel_build DIR`` builds
the library of a model folder in place (benchmarks/bench_kernel_ab.py uses it for other
revisions; a developer who edits csrc/ reinstalls with ``bash scripts/setup.sh``).
"""
from __future__ import annotations

import hashlib
import os
import shlex
import subprocess
import sys
import sysconfig

HERE = os.path.dirname(os.path.abspath(__file__))
EXTENSION = 'dualrotor_ros.model._kernel'     # the library sits beside kernels.py
SOURCES = ('kernel.c',)
# Safe value-changing optimisations only: no 'finite math' (the divergence check must see
# NaN and inf), no flush-to-zero. Contraction to FMA where the target has it.
COMPILE_FLAGS = ('-O3', '-fno-math-errno', '-fno-trapping-math', '-fno-signed-zeros',
                 '-freciprocal-math', '-fassociative-math', '-ffp-contract=fast',
                 '-fvisibility=hidden', '-std=c11')


def source_files(model_dir: str = HERE) -> list[str]:
    folder = os.path.join(model_dir, 'csrc')
    return sorted(os.path.join(folder, n) for n in os.listdir(folder)
                  if n.endswith(('.c', '.h')))


def source_hash(model_dir: str = HERE) -> str:
    """sha256 over the kernel's sources (names and bytes) and the compile flags."""
    h = hashlib.sha256(' '.join(COMPILE_FLAGS).encode())
    for path in source_files(model_dir):
        h.update(os.path.basename(path).encode() + b'\0')
        with open(path, 'rb') as f:
            h.update(f.read())
    return h.hexdigest()


def define_macros(model_dir: str = HERE) -> list[tuple[str, str]]:
    return [('DR_SOURCE_HASH', '"%s"' % source_hash(model_dir))]


def library_name() -> str:
    return '_kernel' + sysconfig.get_config_var('EXT_SUFFIX')


def build_in_place(model_dir: str = HERE, compiler: str | None = None) -> str:
    """Compile csrc/ of ``model_dir`` into ``model_dir/_kernel<EXT_SUFFIX>`` with the C compiler
    Python was built with (CC); returns the library's path."""
    cc = shlex.split(compiler or os.environ.get('CC') or sysconfig.get_config_var('CC') or 'cc')
    out = os.path.join(model_dir, library_name())
    macros = ['-D%s=%s' % m for m in define_macros(model_dir)]
    cmd = (cc + list(COMPILE_FLAGS) + ['-shared', '-fPIC'] + macros
           + [os.path.join(model_dir, 'csrc', s) for s in SOURCES] + ['-lm', '-o', out])
    subprocess.run(cmd, check=True)
    return out


if __name__ == '__main__':
    print(build_in_place(os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else HERE))
