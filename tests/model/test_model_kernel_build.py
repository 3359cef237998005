"""The C kernel's build and load checks (dualrotor_ros/model/kernel_build.py, kernels.py).

The library is built here from a copy of the sources with the flags setup.py uses, and loaded
through the same checks the package applies: a library built from other sources, or missing,
is refused with one line that says how to rebuild; the layout of layout.py is the library's.
"""
import ctypes
import os
import shutil

import numpy as np
import pytest

from dualrotor_ros.model import kernel_build, kernels
from dualrotor_ros.model import layout as L
from dualrotor_ros.model.parameters import load_parameters

MODEL = os.path.dirname(os.path.abspath(kernels.__file__))


@pytest.fixture(scope='module')
def built(tmp_path_factory):
    """A copy of the kernel's sources and the library built from them."""
    folder = tmp_path_factory.mktemp('model')
    shutil.copytree(os.path.join(MODEL, 'csrc'), folder / 'csrc')
    return str(folder), kernel_build.build_in_place(str(folder))


def test_a_library_built_from_the_sources_loads_and_matches_the_installed_one(built):
    folder, path = built
    lib = kernels.load_library(path, folder)
    assert lib.dr_source_hash().decode() == kernel_build.source_hash(folder)
    assert kernel_build.source_hash(folder) == kernel_build.source_hash()   # same sources
    # The same bearing force from both libraries (a loaded bearing 1 of S2).
    row = np.ascontiguousarray(load_parameters('S2').bearing_table()[0])
    outs = []
    for library in (lib, kernels._LIB):
        out = np.zeros(3)
        library.dr_bearing_force(0.0, -3e-6, 1.0, 0.0, row.ctypes.data, out.ctypes.data)
        outs.append(out)
    assert outs[0][1] > 0.0 and np.array_equal(outs[0], outs[1])


def test_a_library_older_than_its_sources_is_refused_in_one_line(built, tmp_path):
    folder, path = built
    stale = tmp_path / 'model'
    shutil.copytree(os.path.join(folder, 'csrc'), stale / 'csrc')
    with open(stale / 'csrc' / 'drive.h', 'a') as f:
        f.write('/* an edit after the build */\n')
    with pytest.raises(kernels.KernelLoadError) as err:
        kernels.load_library(path, str(stale))
    message = str(err.value)
    assert '\n' not in message and 'other sources' in message and 'scripts/setup.sh' in message


def test_a_missing_library_is_refused_in_one_line(tmp_path):
    with pytest.raises(kernels.KernelLoadError) as err:
        kernels.load_library(str(tmp_path / kernel_build.library_name()))
    assert '\n' not in str(err.value) and 'missing' in str(err.value)


def test_the_library_has_layout_py_s_indices():
    want = [L.N_DOF, L.N_STATE, L.N_P, L.N_B_COLS, L.N_BEARINGS, L.N_ANGLES, L.N_TRIG]
    got = np.zeros(len(want), dtype=np.int64)
    assert kernels._LIB.dr_layout(got.ctypes.data, len(want)) >= len(want)
    assert list(got) == want
    # dr_block's size as ctypes lays the structure out: the two agree on every field.
    size = np.zeros(24, dtype=np.int64)
    kernels._LIB.dr_layout(size.ctypes.data, 24)
    assert size[23] == ctypes.sizeof(kernels._Block)


def test_kernel_arrays_of_the_wrong_kind_are_refused():
    from dualrotor_ros.model.simulator import Simulator
    sim = Simulator(load_parameters('S2'))
    with pytest.raises(ValueError, match='kernel array z'):
        kernels.BlockKernel(**dict(sim._kernel_arrays(), z=np.zeros(L.N_STATE, dtype=np.float32)))
    with pytest.raises(ValueError, match='n_samples'):
        sim._kernel.advance(sim.max_block_samples + 1, False)


def test_a_copied_simulator_steps_its_own_arrays():
    import copy
    from dualrotor_ros.model.simulator import Simulator
    sim = Simulator(load_parameters('S2'))
    sim.advance(100)
    twin = copy.deepcopy(sim)
    assert np.array_equal(sim.advance(200).probe, twin.advance(200).probe)
    z = twin.z.copy()
    sim.advance(50)                    # the original moves on; the copy must not
    assert np.array_equal(twin.z, z) and not np.array_equal(sim.z, z)
    fresh = Simulator(sim.params)
    fresh.advance(300)
    assert np.array_equal(twin.advance(50).probe, fresh.advance(50).probe)   # samples 300-349
