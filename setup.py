import importlib.util
import os
from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = 'dualrotor_ros'
HERE = os.path.dirname(os.path.abspath(__file__))


def kernel_build():
    """dualrotor_ros/model/kernel_build.py, loaded by path (the package needs numpy)."""
    path = os.path.join(HERE, 'dualrotor_ros', 'model', 'kernel_build.py')
    spec = importlib.util.spec_from_file_location('kernel_build', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


KB = kernel_build()
# The model's C kernel: a plain shared library (no Python API) that kernels.py loads with
# ctypes, so it builds with any C compiler and no Python or NumPy headers.
KERNEL = Extension(
    KB.EXTENSION,
    sources=['dualrotor_ros/model/csrc/' + s for s in KB.SOURCES],
    depends=[os.path.relpath(p, HERE) for p in KB.source_files()],
    define_macros=KB.define_macros(),
    extra_compile_args=list(KB.COMPILE_FLAGS),
    libraries=['m'],
)

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['tests', 'benchmarks']),
    ext_modules=[KERNEL],
    package_data={'dualrotor_ros.studies': ['data/*.csv']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/faults', glob('config/faults/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='dualrotor_ros maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description='Virtual dual-rotor ball-bearing rig on ROS 2 with MCAP recording and analysis',
    license='Apache-2.0',
    python_requires='>=3.11',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'dualrotor = dualrotor_ros.tools.cli:main',
            'rig = dualrotor_ros.nodes.rig:main',
            'recorder = dualrotor_ros.nodes.recorder:main',
            'replay = dualrotor_ros.nodes.replay:main',
            'ramp = dualrotor_ros.nodes.ramp:main',
            'monitor = dualrotor_ros.nodes.monitor:main',
            'foxglove_server = dualrotor_ros.nodes.foxglove_server:main',
            'vibration = dualrotor_ros.nodes.vibration:main',
            'fault = dualrotor_ros.nodes.fault:main',
        ],
    },
)
