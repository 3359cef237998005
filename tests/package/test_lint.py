"""Lint beside behaviour, as ament_flake8 does for ROS 2 packages (config: setup.cfg)."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_flake8():
    paths = [p for p in ('dualrotor_ros', 'tests', 'benchmarks', 'launch', 'setup.py')
             if os.path.exists(os.path.join(ROOT, p))]
    result = subprocess.run([sys.executable, '-m', 'flake8', *paths], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
